#include "cycles/output_layout.h"

namespace lf {
namespace {

constexpr const char* kRGBA = "RGBA";

// <layer>.Combined.R, G, B: the file's own Combined channels where they exist (their
// spelling kept), else new ones beside the Noisy Image.
void add_denoised(const ExrFile& file, const DenoisedViewLayer& l, OIIO::TypeDesc fmt, std::vector<OutChannel>& out) {
    const ViewLayerPasses& lp = *l.passes;
    const bool has_combined = lp.passes.count(Pass::Combined) > 0;
    const std::vector<int>& comb = has_combined ? lp.passes.at(Pass::Combined) : lp.passes.at(Pass::NoisyImage);
    const std::string comb_name = lp.written_names.count(Pass::Combined) ? lp.written_names.at(Pass::Combined) : "Combined";
    for (int c = 0; c < 3; ++c) {
        std::string name = channel_full_name(lp.layer, comb_name, lp.view, std::string(1, kRGBA[c]));
        if (c < int(comb.size()) && comb[c] >= 0 && has_combined) name = file.channels.at(size_t(comb[c])).name;
        out.push_back({name, l.denoised->plane(c), fmt});
    }
}

// <layer>.Noisy Image: the source as it was, where the source is Combined (a render Cycles
// denoised already keeps its own Noisy Image).
void add_noisy(const DenoisedViewLayer& l, OIIO::TypeDesc fmt, std::vector<OutChannel>& out) {
    if (l.source != Pass::Combined) return;
    const ViewLayerPasses& lp = *l.passes;
    const std::vector<int>& comb = lp.passes.at(Pass::Combined);
    for (int c = 0; c < 4; ++c) {
        if (c == 3 && (comb.size() < 4 || comb[3] < 0)) break;
        out.push_back({channel_full_name(lp.layer, "Noisy Image", lp.view, std::string(1, kRGBA[c])), l.noisy->plane(c), fmt});
    }
}

}  // namespace

std::vector<OutChannel> output_channels(const ExrFile& file, const std::vector<DenoisedViewLayer>& layers) {
    std::vector<OutChannel> out;
    for (const DenoisedViewLayer& l : layers) {
        const ViewLayerPasses& lp = *l.passes;
        const std::vector<int>& comb = lp.passes.count(Pass::Combined) ? lp.passes.at(Pass::Combined)
                                                                       : lp.passes.at(Pass::NoisyImage);
        const OIIO::TypeDesc fmt = file.channels.at(size_t(comb[0])).format;
        add_denoised(file, l, fmt, out);
        add_noisy(l, fmt, out);
        for (const auto& [name, estimate] : l.terms)
            for (int c = 0; c < 3; ++c)
                out.push_back({channel_full_name(lp.layer, "Denoised " + name, lp.view, std::string(1, kRGBA[c])),
                               estimate->plane(c), fmt});
        for (const auto& [name, radius] : l.radii)
            out.push_back({channel_full_name(lp.layer, "Denoised " + name + " Radius", lp.view, "X"), radius->plane(0), fmt});
    }
    return out;
}

}  // namespace lf
