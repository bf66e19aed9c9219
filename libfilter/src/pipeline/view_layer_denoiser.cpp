#include "pipeline/view_layer_denoiser.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>

#include "filters/albedo_policy.h"
#include "filters/run_filter.h"
#include "pipeline/half_variance.h"
#include "pipeline/noise.h"
#include "pipeline/repair.h"
#include "pipeline/shared_guides.h"
#include "pipeline/statistics.h"
#include "pipeline/term_mask.h"

namespace lf {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

// Times the stages of one view layer into its result's stage_ms.
struct StageTimer {
    ViewLayerResult& res;
    Clock::time_point start = Clock::now(), mark = start;
    void stage(const char* name) {
        const auto now = Clock::now();
        res.stage_ms.emplace_back(name, ms_between(mark, now));
        mark = now;
    }
    void finish() { res.filter_ms = ms_between(start, Clock::now()); }
};

// What the repair stage found of each pass: its peak per channel, and the source's mean.
struct PassStats {
    std::map<Pass, std::vector<float>> peak;
    std::vector<double> source_mean;  // mean |value| of the source's RGB
};

// The terms of the plan by what is done with them (indices into plan.terms).
struct TermChoice {
    std::vector<size_t> to_filter, as_is;
};

// The stack of terms to filter: term j's illumination is RGB triple j.
struct Stack {
    Image planes;
    std::vector<StackTerm> terms;
    std::vector<Buffer> variances;  // per term, measured from two halves (empty: not measured)
    std::map<Pass, std::vector<unsigned char>> masks;  // one per colour pass (Direct and Indirect share it)
};

// Whether the decoder's scan found every channel of p finite.
bool scanned_finite(const LoadedViewLayer& in, Pass p) {
    auto it = in.scans.find(p);
    return it != in.scans.end() &&
           std::all_of(it->second.begin(), it->second.end(), [](const ValueScan& v) { return v.nonfinite == 0; });
}

// Guides: the Denoising passes, else the plain Normal and Depth passes, sanitised, into the
// shared guide planes. The guide passes leave px, but the albedo goes back (a colour to
// demodulate by): moved, not copied.
SharedGuides take_guides(LoadedViewLayer& in, const FilterSettings& s) {
    PassImages& px = in.px;
    Guides g;
    const bool has_albedo = px.count(Pass::DenoisingAlbedo) > 0;
    if (has_albedo) g.albedo = std::move(px[Pass::DenoisingAlbedo]);
    const Pass normal = px.count(Pass::DenoisingNormal) ? Pass::DenoisingNormal : Pass::Normal;
    if (px.count(normal)) g.normal = std::move(px[normal]);
    if (px.count(Pass::DenoisingDepth)) g.depth = std::move(px[Pass::DenoisingDepth]);
    else if (px.count(Pass::Depth)) g.depth = std::move(px[Pass::Depth]);
    for (Pass p : {Pass::DenoisingNormal, Pass::Normal, Pass::DenoisingDepth, Pass::Depth}) px.erase(p);
    sanitize_guides(g, scanned_finite(in, Pass::DenoisingAlbedo), scanned_finite(in, normal));
    SharedGuides guides = make_shared_guides(g, s, in.width, in.height);
    if (has_albedo) px[Pass::DenoisingAlbedo] = std::move(g.albedo);  // as sanitised
    return guides;
}

// Repairs what the decoder's scan found (a pass it did not scan is scanned now), and keeps
// each pass's peak and the source's mean, to find the terms too faint to filter.
PassStats repair_passes(LoadedViewLayer& in, ViewLayerResult& res) {
    PassStats st;
    for (auto& [p, im] : in.px) {
        if (p == Pass::DenoisingAlbedo) continue;  // sanitised with the guides
        auto sc = in.scans.find(p);
        const std::vector<ValueScan> scan = sc != in.scans.end() ? sc->second : scan_planes(im);
        long long bad = 0;
        for (const ValueScan& v : scan) bad += v.nonfinite, st.peak[p].push_back(v.peak);
        res.nonfinite_repaired += repair_scanned(im, bad);
    }
    const Image& source = in.px.at(res.plan.source);
    for (int c = 0; c < 3 && c < source.channels; ++c) st.source_mean.push_back(mean_abs(source.plane(c), source.pixels()));
    return st;
}

// Light passes that do not add up to Combined (a pass such as Volume missing) cannot be
// recombined: the albedo plan then, with a warning.
void check_recombination(const LoadedViewLayer& in, ViewLayerResult& res) {
    if (res.plan.decomposition != Decomposition::LightPasses) return;
    res.recombination_error = recombination_error(res.plan.terms, in.px, in.px.at(res.plan.source));
    if (res.recombination_error <= kRecombinationTolerance) return;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2g", res.recombination_error);
    res.plan = fallback_plan(res.passes, std::string("light passes do not add up to Combined (relative error ") + buf +
                                             "; a pass such as Volume may be missing): using albedo demodulation");
}

// Whether pass p carries signal: its scan found a value other than 0 in its RGB.
bool has_signal(const LoadedViewLayer& in, const PassStats& st, Pass p) {
    auto it = st.peak.find(p);
    if (it == st.peak.end()) return carries_signal(in.px.at(p));
    for (size_t c = 0; c < std::min<size_t>(3, it->second.size()); ++c)
        if (it->second[c] > 0.0f) return true;
    return false;
}

// Whether term t adds less than kNegligibleTerm of the source's mean at every pixel, judged
// from the peaks of its light and colour passes (their product bounds its largest value).
bool negligible(const Term& t, const PassStats& st) {
    if (st.source_mean.size() < 3 || !st.peak.count(t.light)) return false;
    const std::vector<double>& m = st.source_mean;
    const double mean = (std::abs(m[0]) + std::abs(m[1]) + std::abs(m[2])) / 3.0;
    auto peak_of = [&](Pass p) {
        double v = 0.0;
        for (float x : st.peak.at(p)) v = std::max(v, double(x));
        return v;
    };
    if (t.color != Pass::None && !st.peak.count(t.color)) return false;
    const double light = peak_of(t.light), color = t.color != Pass::None ? peak_of(t.color) : 1.0;
    return mean > 0.0 && light * color < kNegligibleTerm * mean;
}

// The terms that carry signal: those to filter, and those kept as they are (noise-free, or
// too faint for their noise to be seen). Empty ones are skipped, with a note why.
TermChoice choose_terms(const LoadedViewLayer& in, const PassStats& st, ViewLayerResult& res) {
    TermChoice choice;
    res.terms.resize(res.plan.terms.size());
    for (size_t k = 0; k < res.plan.terms.size(); ++k) {
        const Term& t = res.plan.terms[k];
        TermResult& tr = res.terms[k];
        tr.term = t;
        tr.name = res.passes.written_name(t.light);
        const bool color_empty = t.color != Pass::None && !t.demodulate && !has_signal(in, st, t.color);
        if (color_empty || !has_signal(in, st, t.light)) {
            tr.note = color_empty ? "skipped: its colour pass is empty" : "skipped: empty pass";
            continue;
        }
        if (t.filter && !t.demodulate && negligible(t, st)) {
            tr.note = "left as is: it adds less than 1e-4 of the image's mean anywhere";
            choice.as_is.push_back(k);
            continue;
        }
        (t.filter ? choice.to_filter : choice.as_is).push_back(k);
    }
    return choice;
}

// Lets go of the passes no chosen term reads (empty ones, and the colours of skipped terms):
// their planes are the largest part of the memory the later stages would otherwise hold.
void release_unused_passes(LoadedViewLayer& in, const TermChoice& choice, const ViewLayerResult& res) {
    std::vector<Pass> keep = {res.plan.source};  // the guides hold their own albedo
    for (const std::vector<size_t>* list : {&choice.to_filter, &choice.as_is})
        for (size_t k : *list) keep.insert(keep.end(), {res.plan.terms[k].light, res.plan.terms[k].color});
    for (auto it = in.px.begin(); it != in.px.end();)
        it = std::find(keep.begin(), keep.end(), it->first) == keep.end() ? in.px.erase(it) : std::next(it);
    for (auto it = in.half_diff.begin(); it != in.half_diff.end();)
        it = std::find(keep.begin(), keep.end(), it->first) == keep.end() ? in.half_diff.erase(it) : std::next(it);
}

// The albedo bandwidth the report names, and whether the diffuse passes went without it.
void note_albedo_term(const FilterSettings& s, const SharedGuides& guides, const TermChoice& choice,
                      ViewLayerResult& res) {
    const float set = s.sigma_albedo_set();
    res.sigma_albedo = albedo_sigma(set, false);
    res.diffuse_without_albedo = std::any_of(choice.to_filter.begin(), choice.to_filter.end(), [&](size_t k) {
        return leaves_albedo_out(set, guides, res.plan.terms[k].light);
    });
}

// Where two halves measured a term's noise: its noise figure, measured from them, and its
// luminance variance per pixel where the filter uses one (the atrous family). What the
// filter's variance came from goes into res.variance.
std::vector<Buffer> measure_with_halves(const LoadedViewLayer& in, const FilterSettings& s, const Image& stack,
                                        const std::vector<size_t>& todo, ViewLayerResult& res) {
    std::vector<Buffer> variances(todo.size());
    const bool halves = !in.half_diff.empty();
    res.variance = s.atrous_family() ? (halves ? "halves" : "estimated") : (halves ? "halves: per term" : "");
    if (!halves) return variances;
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t j) {
        TermResult& tr = res.terms[todo[j]];
        auto d = in.half_diff.find(tr.term.light);
        if (d == in.half_diff.end()) return;
        const Buffer lum_diff = half_difference_luminance(tr.term, d->second, in.px);
        tr.noise = relative_noise_from_halves(lum_diff, stack, int(3 * j));
        if (s.atrous_family()) variances[j] = half_variance(lum_diff, stack.width, stack.height);
    });
    return variances;
}

// Each term to filter into the stack: its illumination, fireflies suppressed, its noise
// measured; the terms in parallel (each writes its own planes). Then where each term reaches
// (atrous and auto filter it there only). The light passes filtered are not read again.
Stack build_stack(LoadedViewLayer& in, const FilterSettings& s, const SharedGuides& guides, const TermChoice& choice,
                  ViewLayerResult& res) {
    Stack st;
    const std::vector<size_t>& todo = choice.to_filter;
    st.planes = Image::uninitialized(in.width, in.height, int(3 * todo.size()));
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t j) {
        TermResult& tr = res.terms[todo[j]];
        const int c0 = int(3 * j);
        term_illumination(tr.term, in.px, {st.planes.plane(c0), st.planes.plane(c0 + 1), st.planes.plane(c0 + 2)});
        tr.fireflies = suppress_fireflies(st.planes, s.fireflies, c0);
        tr.noise = relative_noise(st.planes, guides.flat, c0);
    });
    st.variances = measure_with_halves(in, s, st.planes, todo, res);
    for (size_t j = 0; j < todo.size(); ++j) {
        const TermResult& tr = res.terms[todo[j]];
        const unsigned char* m = nullptr;
        if (s.atrous_family()) {
            if (!st.masks.count(tr.term.color)) st.masks[tr.term.color] = term_mask(tr.term, in.px);
            if (!st.masks[tr.term.color].empty()) m = st.masks[tr.term.color].data();
        }
        st.terms.push_back({tr.term.light, tr.noise, m, st.variances[j].empty() ? nullptr : st.variances[j].data()});
    }
    for (size_t k : todo)
        if (res.plan.terms[k].light != res.plan.source) in.px.erase(res.plan.terms[k].light);
    in.half_diff.clear();
    return st;
}

// The filter on the whole stack (consumed); non-finite results repaired.
StackResult filter_terms(const FilterSettings& s, Stack& st, const SharedGuides& guides, const ProgressSink& progress) {
    if (st.terms.empty()) return {};
    StackResult filtered = run_filter(s, st.terms, std::move(st.planes), guides, progress);
    st.planes = Image();
    repair_nonfinite(filtered.out);
    return filtered;
}

// Colour x illumination summed over the terms: the filtered estimate of each filtered term,
// the illumination as it is of each term kept. Each term's result is recorded, and its
// estimate kept where asked for.
void recombine_terms(const LoadedViewLayer& in, const TermChoice& choice, const StackResult& filtered,
                     bool keep_estimates, ViewLayerResult& res) {
    const int W = in.width, H = in.height;
    std::vector<Image> kept(res.plan.terms.size());
    for (size_t k : choice.as_is) {
        kept[k] = term_illumination(res.plan.terms[k], in.px);
        if (res.terms[k].note.empty()) res.terms[k].note = "noise-free: left as is";
    }
    std::vector<Term> used_terms;
    std::vector<ConstPlanes3> estimates;
    for (size_t k = 0; k < res.plan.terms.size(); ++k) {
        TermResult& tr = res.terms[k];
        const auto j = std::find(choice.to_filter.begin(), choice.to_filter.end(), k);
        if (j != choice.to_filter.end()) {
            const size_t jj = size_t(j - choice.to_filter.begin());
            const int c0 = int(3 * jj);
            tr.filtered = filtered.filtered[jj];
            tr.levels = filtered.levels[jj];
            tr.note = filtered.notes[jj];
            estimates.push_back({filtered.out.plane(c0), filtered.out.plane(c0 + 1), filtered.out.plane(c0 + 2)});
            if (keep_estimates) {
                tr.estimate = Image(W, H, 3);
                for (int c = 0; c < 3; ++c)
                    std::copy(filtered.out.plane(c0 + c), filtered.out.plane(c0 + c) + tr.estimate.pixels(), tr.estimate.plane(c));
            }
        } else if (!kept[k].empty()) {
            estimates.push_back({kept[k].plane(0), kept[k].plane(1), kept[k].plane(2)});
            if (keep_estimates) tr.estimate = kept[k];
        } else {
            continue;
        }
        used_terms.push_back(tr.term);
    }
    const Image& source = in.px.at(res.plan.source);
    if (estimates.empty()) {  // nothing carries signal: a black (or empty) render
        res.denoised = Image(W, H, 3);
        std::copy(source.data.begin(), source.data.begin() + long(res.denoised.data.size()), res.denoised.data.begin());
    } else {
        res.denoised = recombine(used_terms, estimates, in.px, W, H);
    }
    repair_nonfinite(res.denoised);
}

}  // namespace

ViewLayerResult process_view_layer(LoadedViewLayer in, const FilterSettings& s, bool keep_estimates,
                                   const ProgressSink& progress) {
    ViewLayerResult res;
    StageTimer timer{res};
    res.passes = std::move(in.passes);
    res.plan = std::move(in.plan);
    res.passes_used = std::move(in.passes_used);
    res.load_ms = in.load_ms;

    SharedGuides guides = take_guides(in, s);
    const PassStats stats = repair_passes(in, res);
    check_recombination(in, res);
    const TermChoice choice = choose_terms(in, stats, res);
    release_unused_passes(in, choice, res);
    guides.light_passes = res.plan.decomposition == Decomposition::LightPasses;
    note_albedo_term(s, guides, choice, res);
    progress.report(0.05);
    timer.stage("prepare");

    Stack stack = build_stack(in, s, guides, choice, res);
    timer.stage("stack");

    const StackResult filtered = filter_terms(s, stack, guides, progress.sub(0.1, 0.95));
    timer.stage("filter");

    recombine_terms(in, choice, filtered, keep_estimates, res);
    res.noisy = std::move(in.px.at(res.plan.source));
    timer.stage("recombine");

    res.light = return_light(res.denoised, res.noisy, s.light_radius);
    timer.stage("light");
    progress.report(1.0);
    timer.finish();
    return res;
}

ViewLayerResult denoise_view_layer(const ExrFile& file, const ViewLayerPasses& layer, const FilterSettings& s,
                                   bool keep_estimates, const ProgressSink& progress) {
    return process_view_layer(load_view_layer(file, layer), s, keep_estimates, progress);
}

}  // namespace lf
