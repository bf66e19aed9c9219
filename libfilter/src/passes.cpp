#include "passes.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "guides.h"

namespace lf {
namespace {

struct PassInfo {
    Pass id;
    const char* name;       // Blender 3.x
    const char* long_name;  // Blender 4.x (nullptr where unchanged)
    const char* channels;
};

// One table for every version: 2.79/2.8x-3.x short names and 4.x long names.
constexpr PassInfo kPasses[] = {
    {Pass::Combined, "Combined", nullptr, "RGBA"},
    {Pass::NoisyImage, "Noisy Image", nullptr, "RGBA"},
    {Pass::Depth, "Depth", nullptr, "Z"},
    {Pass::Normal, "Normal", nullptr, "XYZ"},
    {Pass::Vector, "Vector", nullptr, "XYZW"},
    {Pass::DiffDir, "DiffDir", "Diffuse Direct", "RGB"},
    {Pass::DiffInd, "DiffInd", "Diffuse Indirect", "RGB"},
    {Pass::DiffCol, "DiffCol", "Diffuse Color", "RGB"},
    {Pass::GlossDir, "GlossDir", "Glossy Direct", "RGB"},
    {Pass::GlossInd, "GlossInd", "Glossy Indirect", "RGB"},
    {Pass::GlossCol, "GlossCol", "Glossy Color", "RGB"},
    {Pass::TransDir, "TransDir", "Transmission Direct", "RGB"},
    {Pass::TransInd, "TransInd", "Transmission Indirect", "RGB"},
    {Pass::TransCol, "TransCol", "Transmission Color", "RGB"},
    {Pass::SubsurfaceDir, "SubsurfaceDir", "Subsurface Direct", "RGB"},
    {Pass::SubsurfaceInd, "SubsurfaceInd", "Subsurface Indirect", "RGB"},
    {Pass::SubsurfaceCol, "SubsurfaceCol", "Subsurface Color", "RGB"},
    {Pass::VolumeDir, "VolumeDir", "Volume Direct", "RGB"},
    {Pass::VolumeInd, "VolumeInd", "Volume Indirect", "RGB"},
    {Pass::Emit, "Emit", "Emission", "RGB"},
    {Pass::Env, "Env", "Environment", "RGB"},
    {Pass::AO, "AO", "Ambient Occlusion", "RGB"},
    {Pass::Shadow, "Shadow", nullptr, "RGB"},
    {Pass::DenoisingAlbedo, "Denoising Albedo", nullptr, "RGB"},
    {Pass::DenoisingNormal, "Denoising Normal", nullptr, "XYZ"},
    {Pass::DenoisingDepth, "Denoising Depth", nullptr, "Z"},
    {Pass::DenoisingShadowing, "Denoising Shadowing", nullptr, "X"},
    {Pass::DenoisingVariance, "Denoising Variance", nullptr, "RGB"},
    {Pass::DenoisingIntensity, "Denoising Intensity", nullptr, "X"},
};

const PassInfo* info(Pass p) {
    for (const auto& i : kPasses)
        if (i.id == p) return &i;
    return nullptr;
}

std::vector<std::string_view> split_dots(std::string_view s) {
    std::vector<std::string_view> out;
    size_t start = 0;
    for (size_t i = 0; i <= s.size(); ++i)
        if (i == s.size() || s[i] == '.') {
            out.push_back(s.substr(start, i - start));
            start = i + 1;
        }
    return out;
}

std::string join(const std::vector<std::string_view>& t, size_t n) {
    std::string s;
    for (size_t i = 0; i < n; ++i) {
        if (i) s += '.';
        s += t[i];
    }
    return s;
}

}  // namespace

const char* pass_name(Pass p) {
    const PassInfo* i = info(p);
    return i ? i->name : "";
}

Pass pass_from_name(std::string_view name) {
    for (const auto& i : kPasses)
        if (name == i.name || (i.long_name && name == i.long_name)) return i.id;
    // Blender 2.79 wrote "<Pass> Variance" passes; 4.x writes "Denoising Albedo" unchanged.
    return Pass::None;
}

const char* pass_channels(Pass p) {
    const PassInfo* i = info(p);
    return i ? i->channels : "";
}

ChannelName parse_channel(std::string_view full) {
    ChannelName c;
    auto t = split_dots(full);
    const size_t n = t.size();
    if (n == 1) {  // plain RGB(A) image
        c.pass = "Combined";
        c.id = Pass::Combined;
        c.channel = std::string(t[0]);
        return c;
    }
    c.channel = std::string(t[n - 1]);
    if (Pass p = pass_from_name(t[n - 2]); p != Pass::None || n == 2) {
        c.id = p;
        c.pass = std::string(t[n - 2]);
        c.layer = join(t, n - 2);
    } else if (Pass q = pass_from_name(t[n - 3]); q != Pass::None) {  // multi-view
        c.id = q;
        c.pass = std::string(t[n - 3]);
        c.view = std::string(t[n - 2]);
        c.layer = join(t, n - 3);
    } else {  // an AOV, Cryptomatte or other pass we pass through untouched
        c.pass = std::string(t[n - 2]);
        c.layer = join(t, n - 2);
    }
    return c;
}

std::string channel_full_name(const std::string& layer, const std::string& pass,
                              const std::string& view, const std::string& channel) {
    std::string s;
    if (!layer.empty()) s += layer + ".";
    s += pass + ".";
    if (!view.empty()) s += view + ".";
    return s + channel;
}

bool LayerPasses::has(Pass p) const {
    auto it = passes.find(p);
    if (it == passes.end()) return false;
    // Colours need R, G and B; vectors X, Y, Z; depth its one channel.
    const size_t need = std::string_view(pass_channels(p)) == "Z" ? 1 : 3;
    for (size_t i = 0; i < need; ++i)
        if (i >= it->second.size() || it->second[i] < 0) return false;
    return true;
}

std::string LayerPasses::display_name() const {
    return view.empty() ? layer : layer + " (" + view + ")";
}

const char* path_name(Path p) {
    switch (p) {
        case Path::LightPasses: return "light_passes";
        case Path::Albedo: return "albedo_demodulation";
        case Path::ColorOnly: return "color_only";
    }
    return "";
}

Plan fallback_plan(const LayerPasses& lp, std::string why) {
    Plan plan;
    plan.source = lp.has(Pass::NoisyImage) ? Pass::NoisyImage : Pass::Combined;
    if (!why.empty()) plan.warnings.push_back(std::move(why));
    if (lp.has(Pass::DenoisingAlbedo)) {
        plan.path = Path::Albedo;
        plan.terms.push_back({plan.source, Pass::DenoisingAlbedo, true, true});
    } else {
        plan.path = Path::ColorOnly;
        plan.terms.push_back({plan.source, Pass::None, false, true});
        plan.warnings.push_back(
            "no Denoising Albedo pass: filtering Combined on colour alone, which blurs texture; "
            "turn on View Layer > Passes > Data > Denoising Data");
    }
    return plan;
}

Plan plan_decomposition(const LayerPasses& lp) {
    // Diffuse light is required; the other groups are used where all three of their passes are
    // there (the Blender add-on turns on only those a scene can produce). A group with some of
    // its passes missing cannot be recombined; the recombination check against Combined then
    // catches any light the passes do not carry.
    struct Group { Pass color, direct, indirect; };
    const Group groups[] = {
        {Pass::DiffCol, Pass::DiffDir, Pass::DiffInd},
        {Pass::GlossCol, Pass::GlossDir, Pass::GlossInd},
        {Pass::TransCol, Pass::TransDir, Pass::TransInd},
        {Pass::SubsurfaceCol, Pass::SubsurfaceDir, Pass::SubsurfaceInd},
    };
    std::vector<std::string> missing;
    Plan plan;
    plan.path = Path::LightPasses;
    plan.source = lp.has(Pass::NoisyImage) ? Pass::NoisyImage : Pass::Combined;
    int present = 0;
    for (const Group& g : groups) {
        const int n = lp.has(g.color) + lp.has(g.direct) + lp.has(g.indirect);
        if (n == 3) {
            plan.terms.push_back({g.direct, g.color, false, true});
            plan.terms.push_back({g.indirect, g.color, false, true});
            ++present;
        } else if (n > 0 || g.color == Pass::DiffCol) {
            for (Pass p : {g.color, g.direct, g.indirect})
                if (!lp.has(p)) missing.push_back(pass_name(p));
        }
    }
    for (Pass p : {Pass::VolumeDir, Pass::VolumeInd})
        if (lp.has(p)) plan.terms.push_back({p, Pass::None, false, true});
    for (Pass p : {Pass::Emit, Pass::Env})
        if (lp.has(p)) plan.terms.push_back({p, Pass::None, false, false});
    if (missing.empty()) return plan;
    std::string why;
    if (present > 0 || missing.size() < 3) {  // some light passes on: say which are missing
        why = "light passes incomplete (missing";
        for (auto& m : missing) why += " " + m;
        why += "): using albedo demodulation";
    }
    return fallback_plan(lp, why);
}

void term_illumination(const Term& t, const PassImages& px, const Planes3& out) {
    const Image& light = px.at(t.light);
    const size_t n = light.pixels();
    parallel_chunks(n, size_t(light.width), [&](size_t b, size_t e) {
        for (int c = 0; c < 3; ++c) {
            const float* l = light.plane(c);
            float* o = out[size_t(c)];
            if (t.demodulate) {
                const float* a = px.at(t.color).plane(c);
                for (size_t i = b; i < e; ++i) o[i] = a[i] > kAlbedoEpsilon ? l[i] / a[i] : l[i];
            } else {
                std::copy(l + b, l + e, o + b);
            }
        }
    });
}

Image term_illumination(const Term& t, const PassImages& px) {
    const Image& light = px.at(t.light);
    Image out = Image::uninitialized(light.width, light.height, 3);
    term_illumination(t, px, {out.plane(0), out.plane(1), out.plane(2)});
    return out;
}

Image recombine(const std::vector<Term>& terms, const std::vector<ConstPlanes3>& illumination,
                const PassImages& px, int width, int height) {
    Image out = Image::uninitialized(width, height, 3);
    parallel_chunks(out.pixels(), size_t(width), [&](size_t b, size_t e) {
        for (int c = 0; c < 3; ++c) std::fill(out.plane(c) + b, out.plane(c) + e, 0.0f);
        for (size_t k = 0; k < terms.size(); ++k) {
            const Term& t = terms[k];
            for (int c = 0; c < 3; ++c) {
                const float* l = illumination[k][size_t(c)];
                float* o = out.plane(c);
                if (t.color == Pass::None) {
                    for (size_t i = b; i < e; ++i) o[i] += l[i];
                } else {
                    const float* a = px.at(t.color).plane(c);
                    if (t.demodulate)  // undo exactly what term_illumination divided
                        for (size_t i = b; i < e; ++i) o[i] += a[i] > kAlbedoEpsilon ? l[i] * a[i] : l[i];
                    else
                        for (size_t i = b; i < e; ++i) o[i] += l[i] * a[i];
                }
            }
        }
    });
    return out;
}

Image recombine(const std::vector<Term>& terms, const std::vector<Image>& illumination,
                const PassImages& px) {
    std::vector<ConstPlanes3> planes;
    for (const Image& im : illumination) planes.push_back({im.plane(0), im.plane(1), im.plane(2)});
    const Image& first = illumination.at(0);
    return recombine(terms, planes, px, first.width, first.height);
}

namespace {
// One row [b, b + W) of recombination_error: its |difference| and |reference| sums. Per row
// in 16 float lanes (a lane adds at most W / 16 values), then in double.
LF_ROW_KERNEL
void recombination_row_error(const std::vector<Term>& terms, const std::vector<std::array<const float*, 3>>& light,
                             const std::vector<std::array<const float*, 3>>& color, const Image& reference, size_t b,
                             size_t W, float* sum, double& diff, double& norm) {
    for (int c = 0; c < 3; ++c) {
        std::fill(sum, sum + W, 0.0f);
        for (size_t t = 0; t < terms.size(); ++t) {
            const float* l = light[t][size_t(c)] + b;
            const float* a = color[t][size_t(c)] ? color[t][size_t(c)] + b : nullptr;
            if (a && terms[t].demodulate)
                for (size_t i = 0; i < W; ++i) sum[i] += a[i] > kAlbedoEpsilon ? (l[i] / a[i]) * a[i] : l[i];
            else if (a)
                for (size_t i = 0; i < W; ++i) sum[i] += l[i] * a[i];
            else
                for (size_t i = 0; i < W; ++i) sum[i] += l[i];
        }
        const float* r = reference.plane(c) + b;
        float dl[16] = {}, nl[16] = {};
        size_t i = 0;
        auto add = [&](size_t i, int j) {
            const bool ok = std::abs(r[i]) <= std::numeric_limits<float>::max() &&
                            std::abs(sum[i]) <= std::numeric_limits<float>::max();
            dl[j] += ok ? std::abs(sum[i] - r[i]) : 0.0f;
            nl[j] += ok ? std::abs(r[i]) : 0.0f;
        };
        for (; i + 16 <= W; i += 16)
            for (int j = 0; j < 16; ++j) add(i + size_t(j), j);
        for (; i < W; ++i) add(i, 0);
        for (int j = 0; j < 16; ++j) diff += dl[j], norm += nl[j];
    }
}
}  // namespace

double recombination_error(const std::vector<Term>& terms, const PassImages& px,
                           const Image& reference) {
    // The noisy terms recombined, row by row: colour * light (a demodulated term gives its
    // light back), against the reference; sums per row, added in order. Every 8th row: a
    // missing pass shows in any of them (one 8 rows high is always seen), at an eighth of the
    // memory traffic.
    constexpr size_t kRowStep = 8;
    const size_t W = size_t(reference.width), nb = (size_t(reference.height) + kRowStep - 1) / kRowStep;
    std::vector<double> diff(nb, 0.0), norm(nb, 0.0);
    std::vector<std::array<const float*, 3>> light(terms.size()), color(terms.size());
    for (size_t t = 0; t < terms.size(); ++t)
        for (int c = 0; c < 3; ++c) {
            light[t][size_t(c)] = px.at(terms[t].light).plane(c);
            color[t][size_t(c)] = terms[t].color == Pass::None ? nullptr : px.at(terms[t].color).plane(c);
        }
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        std::vector<float> sum(W);
        recombination_row_error(terms, light, color, reference, kRowStep * k * W, W, sum.data(), diff[k], norm[k]);
    });
    double d = 0.0, m = 0.0;
    for (size_t k = 0; k < nb; ++k) d += diff[k], m += norm[k];
    return m > 0.0 ? d / m : d;
}

bool carries_signal(const Image& im) {
    const int nc = im.channels < 3 ? im.channels : 3;
    for (int c = 0; c < nc; ++c)
        for (size_t i = 0; i < im.pixels(); ++i)
            if (im.plane(c)[i] != 0.0f) return true;
    return false;
}

}  // namespace lf
