#include "denoise.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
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

// Whether term t adds less than kNegligibleTerm of the source's mean at every pixel, judged
// from the peaks of its light and colour passes (their product bounds its largest value).
bool negligible(const Term& t, const std::map<Pass, std::vector<float>>& peak, const std::vector<double>& source_mean) {
    if (source_mean.size() < 3 || !peak.count(t.light)) return false;
    const double mean = (std::abs(source_mean[0]) + std::abs(source_mean[1]) + std::abs(source_mean[2])) / 3.0;
    const auto& pl = peak.at(t.light);
    double light = 0.0, color = 1.0;
    for (float v : pl) light = std::max(light, double(v));
    if (t.color != Pass::None) {
        if (!peak.count(t.color)) return false;
        color = 0.0;
        for (float v : peak.at(t.color)) color = std::max(color, double(v));
    }
    return mean > 0.0 && light * color < kNegligibleTerm * mean;
}

}  // namespace

long long repair_nonfinite(Image& im) {
    const std::vector<ValueScan> scan = scan_planes(im);
    long long n = 0;
    for (const ValueScan& v : scan) n += v.nonfinite;
    return repair_scanned(im, n);
}

std::vector<ValueScan> scan_planes(Image& im) {
    const int C = im.channels;
    const size_t np = im.pixels();
    std::vector<ValueScan> scan(size_t(std::max(C, 0)));
    std::mutex mutex;
    // Read first, write only where needed: almost every plane is clean.
    parallel_chunks(im.data.size(), size_t(std::max(1, im.width)), [&](size_t b, size_t e) {
        for (size_t s = b; s < e;) {  // the chunk's part of each plane
            const size_t c = s / np, t = std::min(e, (c + 1) * np);
            const ValueScan v = scan_values(im.data.data() + s, t - s);
            std::lock_guard<std::mutex> lock(mutex);  // max and sum: in any order
            scan[c].add(v);
            s = t;
        }
    });
    return scan;
}

long long repair_scanned(Image& im, long long n) {
    const int W = im.width, H = im.height;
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

float albedo_sigma(float set, bool diffuse_light) { return set >= 0 ? set : diffuse_light ? 0.0f : kAlbedoSigma; }

bool is_diffuse_light(Pass p) { return p == Pass::DiffDir || p == Pass::DiffInd; }

namespace {
// Whether a layer of light pass p leaves the albedo planes out of its weights, for a filter
// whose sigma_albedo is `set`: kAlbedoByPass, on the diffuse light passes.
bool leaves_albedo_out(float set, const SharedGuides& g, Pass p) {
    return set == kAlbedoByPass && g.light_passes && is_diffuse_light(p);
}
}  // namespace

SharedGuides make_shared_guides(const Guides& g, const FilterSettings& s, int W, int H) {
    SharedGuides sg;
    const std::string& t = s.type;
    // Albedo/normal planes and log depth: atrous and auto filter with them, and every filter's
    // noise estimate (the flat-pixel mask) reads them, so they are made once, for all.
    const FeatureSigmas a{albedo_sigma(s.atrous.sigma_albedo, false), s.atrous.sigma_normal, 0.0f, 0.0f};
    sg.surface = make_guide_features(g, a, W, H);
    sg.log_depth = log_depth_plane(g.depth);
    if (t == "bilateral" || t == "separable" || t == "manifold") {
        FeatureSigmas b = s.bilateral.sigmas;
        b.albedo = albedo_sigma(b.albedo, false);
        if (t == "manifold") b.depth = s.manifold_sigma_depth;
        if (b.albedo == a.albedo && b.normal == a.normal) {  // the same planes (the defaults)
            sg.full = make_guide_features(g, FeatureSigmas{0.0f, 0.0f, b.depth, 0.0f}, W, H, &sg.log_depth);
            sg.full.planes.insert(sg.full.planes.begin(), sg.surface.planes.begin(), sg.surface.planes.end());
            sg.full.albedo_planes = sg.surface.albedo_planes;
        } else {
            sg.full = make_guide_features(g, b, W, H, &sg.log_depth);
        }
    }
    sg.flat = flat_pixels(sg.surface, sg.log_depth, W, H);
    if (t != "atrous" && t != "auto") sg.surface = FeatureStack();  // only the mask needed them
    return sg;
}

namespace {
// The colour bandwidth of each layer scales with the noise measured in it (relative noise, as
// relative as the log-luminance feature): a noisy layer needs a wide colour term not to take
// its own noise for edges, a clean one a narrow term to keep the detail it has. A fixed
// bandwidth over-blurs the high-sample renders (dof at 16 spp: 0.64x the input's relMSE).
// Each layer's relative noise: as measured, or measured now.
std::vector<float> layer_noise(const std::vector<StackLayer>& layers, const Image& stack, const SharedGuides& g) {
    std::vector<float> noise;
    for (size_t k = 0; k < layers.size(); ++k)
        noise.push_back(float(layers[k].noise >= 0 ? layers[k].noise : relative_noise(stack, g.flat, int(3 * k))));
    return noise;
}

std::vector<float> color_sigmas(const FilterSettings& s, const std::vector<StackLayer>& layers, const Image& stack,
                                const SharedGuides& g) {
    std::vector<float> sigma;
    for (float noise : layer_noise(layers, stack, g))
        sigma.push_back(s.bilateral.sigmas.color * std::max(noise, float(kMinColorNoise)));
    return sigma;
}
}  // namespace

namespace {
// m[i] = whether any of the three planes is not 0 at i, for [0, n); returns how many are.
LF_ROW_KERNEL
size_t any_nonzero(const float* p0, const float* p1, const float* p2, size_t n, unsigned char* m) {
    size_t c = 0;
    for (size_t i = 0; i < n; ++i) {
        const unsigned char any = (p0[i] != 0.0f) | (p1[i] != 0.0f) | (p2[i] != 0.0f);
        m[i] = any;
        c += any;
    }
    return c;
}
}  // namespace

std::vector<unsigned char> term_mask(const Term& t, const PassImages& px) {
    if (t.color == Pass::None || t.demodulate || !px.count(t.color)) return {};
    const Image& col = px.at(t.color);
    const size_t n = col.pixels();
    const int nc = std::min(3, col.channels);
    std::vector<unsigned char> m(n);
    std::atomic<size_t> covered{0};
    parallel_chunks(n, size_t(std::max(1, col.width)), [&](size_t b, size_t e) {
        const float* p0 = col.plane(0);
        const float* p1 = col.plane(std::min(1, nc - 1));
        const float* p2 = col.plane(std::min(2, nc - 1));
        covered += any_nonzero(p0 + b, p1 + b, p2 + b, e - b, m.data() + b);
    });
    if (covered == n) m.clear();
    return m;
}

namespace {
// run_filter; `consumed`, where given, is `stack`, for atrous to take.
StackResult filter_stack(const FilterSettings& s, const std::vector<StackLayer>& layers, const Image& stack,
                         Image* consumed, const SharedGuides& g, const ProgressSink& progress) {
    // The guide planes, and which layers leave their albedo planes out (kAlbedoByPass: the
    // diffuse light passes).
    FeatureStack full = g.full, surface = g.surface;
    for (const StackLayer& l : layers) {
        full.without_albedo.push_back(leaves_albedo_out(s.bilateral.sigmas.albedo, g, l.light));
        surface.without_albedo.push_back(leaves_albedo_out(s.atrous.sigma_albedo, g, l.light));
    }
    std::vector<const unsigned char*> masks;
    for (const StackLayer& l : layers) masks.push_back(l.mask);
    StackResult r;
    const size_t L = layers.size();
    r.filtered.assign(L, 1);
    r.notes.assign(L, "");
    const std::string& t = s.type;
    auto run_atrous = [&](const std::vector<int>& levels) {
        const std::vector<float> noise = layer_noise(layers, stack, g);
        if (consumed) atrous(std::move(*consumed), surface, g.log_depth, s.atrous, r.out, progress, levels, noise, masks);
        else atrous(stack, surface, g.log_depth, s.atrous, r.out, progress, levels, noise, masks);
    };
    if (t == "bilateral") {
        bilateral(stack, full, color_features(stack, color_sigmas(s, layers, stack, g)), s.bilateral, r.out, progress);
    } else if (t == "separable") {
        separable_bilateral(stack, full, color_features(stack, color_sigmas(s, layers, stack, g)), s.bilateral, r.out);
    } else if (t == "atrous") {
        run_atrous({});
    } else if (t == "manifold") {
        ManifoldParams mp{s.manifold_layers, s.bilateral};
        // The guide planes (full) hold a depth term only if manifold_sigma_depth is set: by
        // default the soft layers alone keep depths apart.
        manifold(stack, full, color_features(stack, color_sigmas(s, layers, stack, g)), g.log_depth, mp, r.out, progress);
    } else if (t == "auto") {
        // Levels per layer from its own noise; a layer left as is gets 0 levels (its planes
        // pass through).
        std::vector<int> levels(L, 0);
        bool any = false;
        for (size_t k = 0; k < L; ++k) {
            const double noise = layers[k].noise >= 0 ? layers[k].noise : relative_noise(stack, g.flat, int(3 * k));
            const AutoChoice c = choose_auto(layers[k].light, noise, s.strength);
            r.notes[k] = c.why;
            r.filtered[k] = c.filter;
            levels[k] = c.filter ? c.levels : 0;
            any = any || c.filter;
        }
        if (any) run_atrous(levels);
    } else {
        throw Error(Error::Kind::InvalidArgument, "unknown filter '" + t + "'");
    }
    return r;
}
}  // namespace

StackResult run_filter(const FilterSettings& s, const std::vector<StackLayer>& layers, const Image& stack,
                       const SharedGuides& g, const ProgressSink& progress) {
    return filter_stack(s, layers, stack, nullptr, g, progress);
}

StackResult run_filter(const FilterSettings& s, const std::vector<StackLayer>& layers, Image&& stack,
                       const SharedGuides& g, const ProgressSink& progress) {
    StackResult r = filter_stack(s, layers, stack, &stack, g, progress);
    if (r.out.empty()) r.out = std::move(stack);  // auto: every layer left as is
    return r;
}

Image run_filter(const FilterSettings& s, Pass light, const Image& illum, const SharedGuides& g,
                 const ProgressSink& progress, std::string* choice, double noise) {
    StackResult r = run_filter(s, {StackLayer{light, noise}}, illum, g, progress);
    if (choice) *choice = r.notes[0];
    return r.filtered[0] ? std::move(r.out) : Image();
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
    // Straight into each pass's own planes: no second copy of the decoded channels.
    std::vector<int> idx;
    std::vector<float*> planes;
    PassImages& px = res.px;
    for (Pass p : wanted) {
        const int n = p == res.plan.source ? 4 : int(std::string(pass_channels(p)).size() >= 3 ? 3 : 1);
        auto i = pass_indices(lp, p, n);
        idx.insert(idx.end(), i.begin(), i.end());
        Image& im = px[p] = Image(file.width, file.height, n);
        for (int c = 0; c < n; ++c) planes.push_back(im.plane(c));
        res.passes_used.push_back(written(lp, p));
    }
    std::vector<ValueScan> scans;
    read_channels(file, idx, planes, &scans);
    size_t at = 0;
    for (Pass p : wanted) {
        const size_t n = size_t(px.at(p).channels);
        res.scans[p].assign(scans.begin() + long(at), scans.begin() + long(at + n));
        at += n;
    }
    res.load_ms = ms_since(t0);
    return res;
}

LayerResult process_layer(LoadedLayer in, const FilterSettings& s, bool keep_estimates,
                          const ProgressSink& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    LayerResult res;
    auto mark = t0;
    auto stage = [&](const char* name) {
        const auto now = std::chrono::steady_clock::now();
        res.stage_ms.emplace_back(name, std::chrono::duration<double, std::milli>(now - mark).count());
        mark = now;
    };
    res.passes = std::move(in.passes);
    res.plan = std::move(in.plan);
    res.passes_used = std::move(in.passes_used);
    res.load_ms = in.load_ms;
    PassImages& px = in.px;
    const LayerPasses& lp = res.passes;
    const int W = in.width, H = in.height;

    // Guides: the Denoising passes, else the plain Normal and Depth passes. What the decoder's
    // scan found finite is not scanned again.
    auto finite = [&](Pass p) {
        auto it = in.scans.find(p);
        return it != in.scans.end() && std::all_of(it->second.begin(), it->second.end(),
                                                   [](const ValueScan& v) { return v.nonfinite == 0; });
    };
    Guides g;
    const bool albedo_finite = finite(Pass::DenoisingAlbedo);
    const bool has_albedo = px.count(Pass::DenoisingAlbedo) > 0;
    if (has_albedo) g.albedo = std::move(px[Pass::DenoisingAlbedo]);  // back below, as repaired
    const Pass normal = px.count(Pass::DenoisingNormal) ? Pass::DenoisingNormal : Pass::Normal;
    if (px.count(normal)) g.normal = std::move(px[normal]);
    if (px.count(Pass::DenoisingDepth)) g.depth = std::move(px[Pass::DenoisingDepth]);
    else if (px.count(Pass::Depth)) g.depth = std::move(px[Pass::Depth]);
    for (Pass p : {Pass::DenoisingNormal, Pass::Normal, Pass::DenoisingDepth, Pass::Depth}) px.erase(p);
    sanitize_guides(g, albedo_finite, finite(normal));
    // The shared guides hold all that the filters read of the guides; the albedo goes back to
    // the passes (a colour to demodulate by), where a copy of it cost a serial 25 MB at 1080p.
    SharedGuides guides = make_shared_guides(g, s, W, H);
    if (has_albedo) px[Pass::DenoisingAlbedo] = std::move(g.albedo);
    g = Guides();

    // Repair what the decoder's scan found; keep each pass's peak, and the source's mean, to
    // find the terms too faint to filter.
    std::map<Pass, std::vector<float>> peak;
    for (auto& [p, im] : px) {
        if (p == Pass::DenoisingAlbedo) continue;
        auto sc = in.scans.find(p);
        const std::vector<ValueScan> scan = sc != in.scans.end() ? sc->second : scan_planes(im);
        long long bad = 0;
        for (const ValueScan& v : scan) bad += v.nonfinite, peak[p].push_back(v.peak);
        res.nonfinite_repaired += repair_scanned(im, bad);
    }
    std::vector<double> source_mean;
    for (int c = 0; c < 3 && c < px.at(res.plan.source).channels; ++c)
        source_mean.push_back(mean_abs(px.at(res.plan.source).plane(c), size_t(W) * H));
    const Image& source = px.at(res.plan.source);  // RGBA; the terms read its RGB

    if (res.plan.path == Path::LightPasses) {
        res.recombination_error = recombination_error(res.plan.terms, px, source);
        if (res.recombination_error > kRecombinationTolerance) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%.2g", res.recombination_error);
            res.plan = fallback_plan(lp, std::string("light passes do not add up to Combined "
                                                     "(relative error ") + buf +
                                             "; a pass such as Volume may be missing): using "
                                             "albedo demodulation");
        }
    }

    // A pass carries signal where its scan found a value other than 0 in its RGB.
    auto has_signal = [&](Pass p) {
        auto it = peak.find(p);
        if (it == peak.end()) return carries_signal(px.at(p));
        for (size_t c = 0; c < std::min<size_t>(3, it->second.size()); ++c)
            if (it->second[c] > 0.0f) return true;
        return false;
    };
    // The terms that carry signal; those to filter go into one stack of RGB triples.
    const size_t nterms = res.plan.terms.size();
    std::vector<size_t> to_filter, as_is;
    res.terms.resize(nterms);
    for (size_t k = 0; k < nterms; ++k) {
        const Term& t = res.plan.terms[k];
        TermResult& tr = res.terms[k];
        tr.term = t;
        tr.name = written(lp, t.light);
        const bool color_empty = t.color != Pass::None && !t.demodulate && !has_signal(t.color);
        if (color_empty || !has_signal(t.light)) {
            tr.note = color_empty ? "skipped: its colour pass is empty" : "skipped: empty pass";
            continue;
        }
        if (t.filter && !t.demodulate && negligible(t, peak, source_mean)) {
            tr.note = "left as is: it adds less than 1e-4 of the image's mean anywhere";
            as_is.push_back(k);
            continue;
        }
        (t.filter ? to_filter : as_is).push_back(k);
    }
    guides.light_passes = res.plan.path == Path::LightPasses;
    const bool atrous_like = s.type == "atrous" || s.type == "auto";
    res.sigma_albedo = albedo_sigma(atrous_like ? s.atrous.sigma_albedo : s.bilateral.sigmas.albedo, false);
    res.diffuse_without_albedo = std::any_of(to_filter.begin(), to_filter.end(), [&](size_t k) {
        return leaves_albedo_out(atrous_like ? s.atrous.sigma_albedo : s.bilateral.sigmas.albedo, guides,
                                 res.plan.terms[k].light);
    });
    progress.report(0.05);
    stage("prepare");
    Image stack = Image::uninitialized(W, H, int(3 * to_filter.size()));
    // The terms one at a time each, in parallel (their helpers run in parallel inside, but
    // the noise and firefly statistics end in serial steps): each writes its own planes.
    tbb::parallel_for(size_t(0), to_filter.size(), [&](size_t j) {
        TermResult& tr = res.terms[to_filter[j]];
        term_illumination(tr.term, px, {stack.plane(int(3 * j)), stack.plane(int(3 * j + 1)), stack.plane(int(3 * j + 2))});
        tr.fireflies = suppress_fireflies(stack, s.fireflies, int(3 * j));
        tr.noise = relative_noise(stack, guides.flat, int(3 * j));
    });
    // Where each term reaches (atrous and auto filter it there only), one mask per colour
    // pass (Direct and Indirect share theirs).
    std::map<Pass, std::vector<unsigned char>> masks;
    std::vector<StackLayer> layers;
    for (size_t j = 0; j < to_filter.size(); ++j) {
        const TermResult& tr = res.terms[to_filter[j]];
        const unsigned char* m = nullptr;
        if (s.type == "atrous" || s.type == "auto") {
            if (!masks.count(tr.term.color)) masks[tr.term.color] = term_mask(tr.term, px);
            if (!masks[tr.term.color].empty()) m = masks[tr.term.color].data();
        }
        layers.push_back({tr.term.light, tr.noise, m});
    }
    // Only the colour passes (and the source, for the output) are read from here on.
    for (size_t k : to_filter) {
        const Pass light = res.plan.terms[k].light;
        if (light != res.plan.source) px.erase(light);
    }

    stage("stack");
    StackResult filtered;
    if (!to_filter.empty()) {
        filtered = run_filter(s, layers, std::move(stack), guides, progress.sub(0.1, 0.95));
        stack = Image();
        repair_nonfinite(filtered.out);
    }
    stage("filter");
    // Terms left as is (noise-free: Emit, Env) keep their own illumination.
    std::vector<Image> kept(nterms);
    for (size_t k : as_is) {
        kept[k] = term_illumination(res.plan.terms[k], px);
        if (res.terms[k].note.empty()) res.terms[k].note = "noise-free: left as is";
    }
    std::vector<Term> used_terms;
    std::vector<ConstPlanes3> estimates;
    for (size_t k = 0; k < nterms; ++k) {
        TermResult& tr = res.terms[k];
        const auto j = std::find(to_filter.begin(), to_filter.end(), k);
        if (j != to_filter.end()) {
            const int c0 = int(3 * (j - to_filter.begin()));
            tr.filtered = filtered.filtered[size_t(c0 / 3)];
            tr.note = filtered.notes[size_t(c0 / 3)];
            estimates.push_back({filtered.out.plane(c0), filtered.out.plane(c0 + 1), filtered.out.plane(c0 + 2)});
            if (keep_estimates) {
                tr.estimate = Image(W, H, 3);
                for (int c = 0; c < 3; ++c)
                    std::copy(filtered.out.plane(c0 + c), filtered.out.plane(c0 + c) + tr.estimate.pixels(),
                              tr.estimate.plane(c));
            }
        } else if (!kept[k].empty()) {
            estimates.push_back({kept[k].plane(0), kept[k].plane(1), kept[k].plane(2)});
            if (keep_estimates) tr.estimate = kept[k];
        } else {
            continue;
        }
        used_terms.push_back(tr.term);
    }
    if (estimates.empty()) {
        // Nothing carries signal: a black (or empty) render.
        res.denoised = Image(W, H, 3);
        std::copy(source.data.begin(), source.data.begin() + long(res.denoised.data.size()), res.denoised.data.begin());
    } else {
        res.denoised = recombine(used_terms, estimates, px, W, H);
    }
    repair_nonfinite(res.denoised);
    res.noisy = std::move(px.at(res.plan.source));
    stage("recombine");
    progress.report(1.0);
    res.filter_ms = ms_since(t0);
    return res;
}

LayerResult denoise_layer(const ExrFile& file, const LayerPasses& lp, const FilterSettings& s,
                          bool keep_estimates, const ProgressSink& progress) {
    return process_layer(load_layer(file, lp), s, keep_estimates, progress);
}

}  // namespace lf
