#include "pipeline/view_layer_loader.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>

#include "core/error.h"
#include "cycles/header_note.h"
#include "pipeline/camera_motion.h"

namespace lf {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<int> pass_indices(const ViewLayerPasses& lp, Pass p, int channels) {
    std::vector<int> idx(size_t(channels), -1);
    auto it = lp.passes.find(p);
    if (it != lp.passes.end())
        for (int c = 0; c < channels && c < int(it->second.size()); ++c) idx[c] = it->second[c];
    return idx;
}

// Every pass the plan touches: its source, the guides (the Denoising passes, else the plain
// Normal and Depth), and each term's light and colour passes, once each.
std::vector<Pass> passes_to_read(const Plan& plan, const ViewLayerPasses& lp) {
    std::vector<Pass> wanted = {plan.source};
    for (Pass p : {Pass::DenoisingAlbedo, Pass::DenoisingNormal, Pass::DenoisingDepth})
        if (lp.has(p)) wanted.push_back(p);
    if (!lp.has(Pass::DenoisingNormal) && lp.has(Pass::Normal)) wanted.push_back(Pass::Normal);
    if (!lp.has(Pass::DenoisingDepth) && lp.has(Pass::Depth)) wanted.push_back(Pass::Depth);
    for (const Term& t : plan.terms)
        for (Pass p : {t.light, t.color})
            if (p != Pass::None && std::find(wanted.begin(), wanted.end(), p) == wanted.end()) wanted.push_back(p);
    return wanted;
}

// The planes that receive the halves' differences, in the order of the planes read (null
// where no difference is kept): those of the light passes of the terms to filter.
std::vector<float*> half_diff_planes(LoadedViewLayer& res, const std::vector<Pass>& wanted) {
    std::vector<float*> out;
    for (Pass p : wanted) {
        const Image& im = res.px.at(p);
        const bool light = std::any_of(res.plan.terms.begin(), res.plan.terms.end(),
                                       [&](const Term& t) { return t.filter && t.light == p; });
        Image* d = light ? &(res.half_diff[p] = Image::zeros(im.width, im.height, im.channels)) : nullptr;
        for (int c = 0; c < im.channels; ++c) out.push_back(d ? d->plane(c) : nullptr);
    }
    return out;
}

// Two halves that do not differ in any light pass are one render given twice (the same
// sample offset): their "variance" would be 0 everywhere.
void refuse_equal_halves(const ExrFile& file, const LoadedViewLayer& res) {
    for (const auto& [p, d] : res.half_diff)
        if (std::any_of(d.data.begin(), d.data.end(), [](float v) { return v != 0.0f; })) return;
    if (res.half_diff.empty()) return;
    throw Error(Error::Kind::Io, file.path + " and " + file.second_half->path +
                                     ": the halves hold the same samples (render the second with Cycles' "
                                     "sample_offset at half the samples)");
}

// The render's samples per pixel, as LoadedViewLayer::samples.
int render_samples(const ExrFile& file, const std::string& layer) {
    auto of = [&](const ExrFile& f) { return std::max(0, std::atoi(f.attribute("cycles." + layer + ".samples").c_str())); };
    const int n = of(file);
    if (!file.second_half) return n;
    const int m = of(*file.second_half);
    return n > 0 && m > 0 ? n + m : 0;
}

}  // namespace

Image load_pass(const ExrFile& file, const ViewLayerPasses& layer, Pass p, int channels) {
    return read_channels(file, pass_indices(layer, p, channels));
}

LoadedViewLayer load_view_layer(const ExrFile& file, const ViewLayerPasses& lp, bool vector) {
    LoadedViewLayer res;
    res.passes = lp;
    res.width = file.width;
    res.height = file.height;
    res.samples = render_samples(file, lp.layer);
    if (!lp.has(Pass::Combined) && !lp.has(Pass::NoisyImage))
        throw Error(Error::Kind::Io, file.path + ": no Combined pass in layer '" +
                                         lp.display_name() + "'");
    auto t0 = std::chrono::steady_clock::now();
    res.plan = plan_decomposition(lp);

    // Every pass the plan touches, in one read of the file, straight into each pass's own
    // planes: no second copy of the decoded channels.
    std::vector<Pass> wanted = passes_to_read(res.plan, lp);
    if (vector && lp.has(Pass::Vector)) wanted.push_back(Pass::Vector);
    std::vector<int> idx;
    std::vector<float*> planes;
    PassImages& px = res.px;
    for (Pass p : wanted) {
        const int n = p == res.plan.source || p == Pass::Vector ? 4 : int(std::string(pass_channels(p)).size() >= 3 ? 3 : 1);
        auto i = pass_indices(lp, p, n);
        idx.insert(idx.end(), i.begin(), i.end());
        Image& im = px[p] = Image::zeros(file.width, file.height, n);
        for (int c = 0; c < n; ++c) planes.push_back(im.plane(c));
        res.passes_used.push_back(lp.written_name(p));
    }
    std::vector<ValueScan> scans;
    if (file.second_half) {
        read_halves(file, idx, planes, half_diff_planes(res, wanted), &scans);
        refuse_equal_halves(file, res);
    } else {
        read_channels(file, idx, planes, &scans);
    }
    size_t at = 0;
    for (Pass p : wanted) {
        const size_t n = size_t(px.at(p).channels);
        res.scans[p].assign(scans.begin() + long(at), scans.begin() + long(at + n));
        at += n;
    }
    if (auto v = px.find(Pass::Vector); v != px.end()) cycles_vector_motion(v->second, camera_of(file));
    res.load_ms = ms_since(t0);
    return res;
}

LoadedViewLayer view_layer_from_images(Image combined, Image albedo, Image normal, Image depth) {
    LoadedViewLayer res;
    res.width = combined.width;
    res.height = combined.height;
    auto add = [&](Pass p, Image im) {
        if (im.empty()) return;
        std::vector<int>& idx = res.passes.passes[p];
        for (int c = 0; c < im.channels; ++c) idx.push_back(c);  // present; no file to index
        res.passes_used.push_back(pass_name(p));
        res.px[p] = std::move(im);
    };
    add(Pass::Combined, std::move(combined));
    add(Pass::DenoisingAlbedo, std::move(albedo));
    add(Pass::DenoisingNormal, std::move(normal));
    add(Pass::DenoisingDepth, std::move(depth));
    res.plan = plan_decomposition(res.passes);
    return res;
}

}  // namespace lf
