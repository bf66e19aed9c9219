#include "denoise.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <set>

#include "auto.h"
#include "manifold.h"
#include "noise.h"
#include "separable.h"

namespace lf {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

std::vector<int> pass_indices(const LayerPasses& lp, Pass p, int channels) {
    std::vector<int> idx(size_t(channels), -1);
    auto it = lp.passes.find(p);
    if (it != lp.passes.end())
        for (int c = 0; c < channels && c < int(it->second.size()); ++c) idx[c] = it->second[c];
    return idx;
}

std::string written(const LayerPasses& lp, Pass p) {
    auto it = lp.written_names.find(p);
    return it != lp.written_names.end() ? it->second : pass_name(p);
}

}  // namespace

long long repair_nonfinite(Image& im) {
    const int W = im.width, H = im.height;
    std::atomic<long long> n{0};
    for (int c = 0; c < im.channels; ++c) {
        float* p = im.plane(c);
        tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
            long long bad = 0;
            for (int y = rg.begin(); y < rg.end(); ++y) {
                float* row = p + size_t(y) * W;
                for (int x = 0; x < W; ++x) {
                    // Denormals carry no visible light and make every later multiply slow.
                    if (std::abs(row[x]) < std::numeric_limits<float>::min()) row[x] = 0.0f;
                    bad += !std::isfinite(row[x]);
                }
            }
            n += bad;
        });
    }
    if (n == 0) return 0;
    // Rare: repair from the finite neighbours, serially (a repaired value is never a source).
    Image src = im;
    for (int c = 0; c < im.channels; ++c) {
        const float* q = src.plane(c);
        float* p = im.plane(c);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                if (std::isfinite(q[size_t(y) * W + x])) continue;
                double sum = 0;
                int cnt = 0;
                for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
                    for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
                        const float u = q[size_t(yy) * W + xx];
                        if (std::isfinite(u)) {
                            sum += u;
                            ++cnt;
                        }
                    }
                p[size_t(y) * W + x] = cnt ? float(sum / cnt) : 0.0f;
            }
    }
    return n;
}

Image load_pass(const ExrFile& file, const LayerPasses& layer, Pass p, int channels) {
    return read_channels(file, pass_indices(layer, p, channels));
}

SharedGuides make_shared_guides(const Guides& g, const FilterSettings& s, int W, int H) {
    SharedGuides sg;
    const std::string& t = s.type;
    if (t == "bilateral" || t == "separable" || t == "manifold")
        sg.full = make_guide_features(g, s.bilateral.sigmas, W, H);
    // Albedo/normal planes and log depth: atrous and auto filter with them, and every filter's
    // noise estimate (the flat-pixel mask) reads them, so they are made once, for all.
    const FeatureSigmas a{s.atrous.sigma_albedo, s.atrous.sigma_normal, 0.0f, 0.0f};
    sg.surface = make_guide_features(g, a, W, H);
    sg.log_depth = log_depth_plane(g.depth);
    sg.flat = flat_pixels(sg.surface, sg.log_depth, W, H);
    if (t == "manifold") sg.depth = g.depth;
    return sg;
}

Image run_filter(const FilterSettings& s, Pass light, const Image& illum, const SharedGuides& g,
                 const ProgressSink& progress, std::string* choice, double noise) {
    Image out;
    const std::string& t = s.type;
    if (t == "bilateral") {
        bilateral(illum, add_color_feature(g.full, illum, s.bilateral.sigmas.color), s.bilateral, out, progress);
    } else if (t == "separable") {
        separable_bilateral(illum, add_color_feature(g.full, illum, s.bilateral.sigmas.color), s.bilateral, out);
    } else if (t == "atrous") {
        atrous(illum, g.surface, g.log_depth, s.atrous, out, progress);
    } else if (t == "manifold") {
        ManifoldParams mp{s.manifold_layers, s.bilateral};
        // The per-layer weights keep the depth term too: a layer still spans a range of depths.
        manifold(illum, add_color_feature(g.full, illum, s.bilateral.sigmas.color), g.depth, mp, out, progress);
    } else if (t == "auto") {
        const AutoChoice c = choose_auto(light, noise >= 0 ? noise : relative_noise(illum, g.flat), s.strength);
        if (choice) *choice = c.why;
        if (!c.filter) return Image();
        AtrousParams ap = s.atrous;
        ap.levels = c.levels;
        atrous(illum, g.surface, g.log_depth, ap, out, progress);
    } else {
        throw Error(Error::Kind::InvalidArgument, "unknown filter '" + t + "'");
    }
    return out;
}

LoadedLayer load_layer(const ExrFile& file, const LayerPasses& lp) {
    LoadedLayer res;
    res.passes = lp;
    res.path = file.path;
    res.width = file.width;
    res.height = file.height;
    if (!lp.has(Pass::Combined) && !lp.has(Pass::NoisyImage))
        throw Error(Error::Kind::Io, file.path + ": no Combined pass in layer '" +
                                         lp.display_name() + "'");
    auto t0 = std::chrono::steady_clock::now();
    res.plan = plan_decomposition(lp);

    // Every pass the plan touches, in one read of the file.
    std::vector<Pass> wanted = {res.plan.source};
    for (Pass p : {Pass::DenoisingAlbedo, Pass::DenoisingNormal, Pass::DenoisingDepth})
        if (lp.has(p)) wanted.push_back(p);
    if (!lp.has(Pass::DenoisingNormal) && lp.has(Pass::Normal)) wanted.push_back(Pass::Normal);
    if (!lp.has(Pass::DenoisingDepth) && lp.has(Pass::Depth)) wanted.push_back(Pass::Depth);
    for (const Term& t : res.plan.terms)
        for (Pass p : {t.light, t.color})
            if (p != Pass::None && std::find(wanted.begin(), wanted.end(), p) == wanted.end())
                wanted.push_back(p);
    std::vector<int> idx;
    std::vector<int> nch;
    for (Pass p : wanted) {
        const int n = p == res.plan.source ? 4 : int(std::string(pass_channels(p)).size() >= 3 ? 3 : 1);
        auto i = pass_indices(lp, p, n);
        idx.insert(idx.end(), i.begin(), i.end());
        nch.push_back(n);
    }
    Image all = read_channels(file, idx);
    PassImages& px = res.px;
    for (size_t k = 0, c0 = 0; k < wanted.size(); c0 += nch[k], ++k) {
        Image im(file.width, file.height, nch[k]);
        std::copy(all.plane(int(c0)), all.plane(int(c0)) + im.data.size(), im.data.begin());
        px[wanted[k]] = std::move(im);
        res.passes_used.push_back(written(lp, wanted[k]));
    }
    res.load_ms = ms_since(t0);
    return res;
}

LayerResult process_layer(LoadedLayer in, const FilterSettings& s, bool keep_estimates,
                          const ProgressSink& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    LayerResult res;
    res.passes = std::move(in.passes);
    res.plan = std::move(in.plan);
    res.passes_used = std::move(in.passes_used);
    res.load_ms = in.load_ms;
    PassImages& px = in.px;
    const LayerPasses& lp = res.passes;
    const int W = in.width, H = in.height;
    res.noisy = px.at(res.plan.source);

    // Guides: the Denoising passes, else the plain Normal and Depth passes.
    Guides g;
    if (px.count(Pass::DenoisingAlbedo)) g.albedo = px[Pass::DenoisingAlbedo];
    if (px.count(Pass::DenoisingNormal)) g.normal = px[Pass::DenoisingNormal];
    else if (px.count(Pass::Normal)) g.normal = px[Pass::Normal];
    if (px.count(Pass::DenoisingDepth)) g.depth = px[Pass::DenoisingDepth];
    else if (px.count(Pass::Depth)) g.depth = px[Pass::Depth];
    sanitize_guides(g);

    for (auto& [p, im] : px)
        if (p != Pass::DenoisingAlbedo && p != Pass::DenoisingNormal && p != Pass::DenoisingDepth)
            res.nonfinite_repaired += repair_nonfinite(im);
    if (px.count(Pass::DenoisingAlbedo)) px[Pass::DenoisingAlbedo] = g.albedo;
    Image source_rgb(W, H, 3);
    std::copy(px.at(res.plan.source).data.begin(),
              px.at(res.plan.source).data.begin() + long(source_rgb.data.size()), source_rgb.data.begin());

    if (res.plan.path == Path::LightPasses) {
        res.recombination_error = recombination_error(res.plan.terms, px, source_rgb);
        if (res.recombination_error > kRecombinationTolerance) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.2g", res.recombination_error);
            res.plan = fallback_plan(lp, std::string("light passes do not add up to Combined "
                                                     "(relative error ") + buf +
                                             "; a pass such as Volume may be missing): using "
                                             "albedo demodulation");
        }
    }
    if (res.plan.path != Path::LightPasses) px[res.plan.source] = source_rgb;

    // Filter each term that carries signal; the guide planes are computed once for all.
    const SharedGuides guides = make_shared_guides(g, s, W, H);
    std::vector<Image> estimates;
    std::vector<Term> used_terms;
    const size_t nterms = res.plan.terms.size();
    for (size_t k = 0; k < nterms; ++k) {
        const Term& t = res.plan.terms[k];
        TermResult tr;
        tr.term = t;
        tr.name = written(lp, t.light);
        const bool color_empty = t.color != Pass::None && !t.demodulate && !carries_signal(px.at(t.color));
        if (color_empty || !carries_signal(px.at(t.light))) {
            tr.note = color_empty ? "skipped: its colour pass is empty" : "skipped: empty pass";
            res.terms.push_back(std::move(tr));
            continue;
        }
        Image illum = term_illumination(t, px);
        Image est;
        if (t.filter) {
            tr.fireflies = suppress_fireflies(illum, s.fireflies);
            tr.noise = relative_noise(illum, guides.flat);
            est = run_filter(s, t.light, illum, guides, progress.sub(double(k) / nterms, double(k + 1) / nterms),
                             &tr.note, tr.noise);
            tr.filtered = !est.empty();
            if (est.empty()) est = std::move(illum);  // auto: noise-free, left as is
        } else {
            est = std::move(illum);
            tr.note = "noise-free: left as is";
        }
        repair_nonfinite(est);
        if (keep_estimates) tr.estimate = est;
        res.terms.push_back(std::move(tr));
        used_terms.push_back(t);
        estimates.push_back(std::move(est));
    }
    if (estimates.empty()) {
        res.denoised = source_rgb;  // nothing carries signal: a black (or empty) render
    } else {
        res.denoised = recombine(used_terms, estimates, px);
    }
    repair_nonfinite(res.denoised);
    progress.report(1.0);
    res.filter_ms = ms_since(t0);
    return res;
}

LayerResult denoise_layer(const ExrFile& file, const LayerPasses& lp, const FilterSettings& s,
                          bool keep_estimates, const ProgressSink& progress) {
    return process_layer(load_layer(file, lp), s, keep_estimates, progress);
}

}  // namespace lf
