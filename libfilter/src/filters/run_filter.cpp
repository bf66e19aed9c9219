#include "filters/run_filter.h"

#include <algorithm>
#include <cstdio>

#include "filters/atrous.h"
#include "filters/auto.h"
#include "filters/bilateral.h"
#include "filters/manifold.h"
#include "filters/regression.h"
#include "filters/separable.h"
#include "pipeline/noise.h"

namespace lf {
namespace {

// What one filter call takes: the stack (and, where it may be consumed, the same stack to
// take), the guide planes with each term's albedo choice, and where the result goes.
struct StackJob {
    const FilterSettings& s;
    const std::vector<StackTerm>& terms;
    const Image& stack;
    Image* consumed;  // `stack` itself, for atrous to write its levels over; or null
    const SharedGuides& guides;
    FeatureStack full, surface;  // the guides' planes, with which terms leave the albedo out
    std::vector<const unsigned char*> masks;
    std::vector<const float*> variances;
    const ProgressSink& progress;
};

// Term k's relative noise: as measured, or measured now.
double noise_of(const StackJob& j, size_t k) {
    const StackTerm& t = j.terms[k];
    return t.noise >= 0 ? t.noise : relative_noise(j.stack, j.guides.flat, int(3 * k), is_volume_light(t.light));
}

// Each term's relative noise.
std::vector<float> term_noise(const StackJob& j) {
    std::vector<float> noise;
    for (size_t k = 0; k < j.terms.size(); ++k) noise.push_back(float(noise_of(j, k)));
    return noise;
}

// The colour bandwidth of each term scales with the noise measured in it (relative noise, as
// relative as the log-luminance feature): a noisy term needs a wide colour term not to take
// its own noise for edges, a clean one a narrow term to keep the detail it has. Where the
// halves measured a term's variance per pixel, each pixel's own noise sets it.
ColourFeatures color_planes(const StackJob& j) {
    return color_features(j.stack, j.s.bilateral.sigmas.color, term_noise(j), j.variances);
}

// atrous with `levels` per term; `bound_noise`, where given, is each term's noise for its
// variance bound (auto's), else the noise measured.
void run_atrous(const StackJob& j, const std::vector<int>& levels, StackResult& r,
                const std::vector<float>& bound_noise = {}) {
    const std::vector<float> noise = bound_noise.empty() ? term_noise(j) : bound_noise;
    if (j.consumed)
        atrous(std::move(*j.consumed), j.surface, j.guides.log_depth, j.s.atrous, r.out, j.progress, levels, noise, j.masks,
               j.variances);
    else
        atrous(j.stack, j.surface, j.guides.log_depth, j.s.atrous, r.out, j.progress, levels, noise, j.masks, j.variances);
}

// auto: levels per term from its own noise; a term left as is gets 0 levels (its planes pass
// through).
void run_auto(const StackJob& j, StackResult& r) {
    bool any = false;
    std::vector<float> bound_noise;
    for (size_t k = 0; k < j.terms.size(); ++k) {
        const AutoChoice c = choose_auto(j.terms[k].light, noise_of(j, k), j.s.strength);
        r.notes[k] = c.why;
        r.filtered[k] = c.filter;
        r.levels[k] = c.filter ? c.levels : 0;
        bound_noise.push_back(float(c.bound_noise));
        any = any || c.filter;
    }
    if (any) run_atrous(j, r.levels, r, bound_noise);
}

// regression: each term's widest window from its own noise; a term left as is passes through.
// A volume's light goes to auto's a-trous instead: its guides are the surfaces behind it, and a
// linear model of them fits nothing in the volume (a box mean of the window, which blurs a beam).
void run_regression(const StackJob& j, StackResult& r) {
    const std::vector<float> noise = term_noise(j);
    std::vector<RegressionTerm> terms;
    std::vector<int> volume_levels(j.terms.size(), 0);
    std::vector<float> bound_noise = noise;
    bool volume = false;
    for (size_t k = 0; k < j.terms.size(); ++k) {
        terms.push_back({regression_radius(noise[k], j.s.regression.radius), j.masks[k], j.variances[k],
                         j.terms[k].half_difference});
        if (!is_volume_light(j.terms[k].light)) continue;
        const AutoChoice c = choose_auto(j.terms[k].light, noise[k], j.s.strength);
        volume_levels[k] = c.filter ? c.levels : 0;
        bound_noise[k] = float(c.bound_noise);
        volume = volume || c.filter;
        terms.back().radius = 0;
        r.notes[k] = c.why + (c.filter ? ", as auto does (a volume has no guides of its own to regress on)" : "");
        r.filtered[k] = c.filter;
        r.levels[k] = volume_levels[k];
    }
    std::vector<RegressionChoice> chosen;
    if (volume) {
        StackResult a;
        run_atrous(j, volume_levels, a, bound_noise);
        chosen = regression(a.out, j.surface, j.guides.log_depth, terms, r.out, j.progress);
    } else {
        chosen = regression(j.stack, j.surface, j.guides.log_depth, terms, r.out, j.progress);
    }
    r.radius.resize(j.terms.size());
    for (size_t k = 0; k < j.terms.size(); ++k) {
        if (is_volume_light(j.terms[k].light)) continue;
        r.radius[k] = std::move(chosen[k].radius);
        r.filtered[k] = terms[k].radius > 0;
        char why[200];
        if (!r.filtered[k]) {
            std::snprintf(why, sizeof why, "relative noise %.3g below %.3g: left as is", noise[k], kNoiseFreeLevel);
        } else {
            int at = std::snprintf(why, sizeof why, "relative noise %.3g: regression, radius", noise[k]);
            const RegressionChoice& c = chosen[k];
            for (size_t i = 0; i < c.radii.size() && at < int(sizeof why); ++i)
                at += std::snprintf(why + at, sizeof why - size_t(at), "%s %d at %.0f%%", i ? "," : "", c.radii[i],
                                    100.0 * c.share[i]);
        }
        r.notes[k] = why;
    }
}

// run_filter; `consumed`, where given, is `stack`, for atrous to take.
StackResult filter_stack(const FilterSettings& s, const std::vector<StackTerm>& terms, const Image& stack,
                         Image* consumed, const SharedGuides& g, const ProgressSink& progress) {
    StackJob j{s, terms, stack, consumed, g, g.full, g.surface, {}, {}, progress};
    for (const StackTerm& t : terms) {  // which terms leave their albedo planes out (kAlbedoByPass)
        j.full.without_albedo.push_back(leaves_albedo_out(s.bilateral.sigmas.albedo, g, t.light));
        j.surface.without_albedo.push_back(leaves_albedo_out(s.atrous.sigma_albedo, g, t.light));
        j.masks.push_back(t.mask);
        j.variances.push_back(t.variance);
    }
    StackResult r;
    r.filtered.assign(terms.size(), 1);
    r.levels.assign(terms.size(), 0);
    r.notes.assign(terms.size(), "");
    switch (s.kind()) {
        case FilterKind::Bilateral: bilateral(stack, j.full, color_planes(j), s.bilateral, r.out, progress); break;
        case FilterKind::Separable: separable_bilateral(stack, j.full, color_planes(j), s.bilateral, r.out); break;
        case FilterKind::Atrous:
            r.levels.assign(terms.size(), s.atrous.levels);
            run_atrous(j, {}, r);
            break;
        case FilterKind::Manifold: {
            // The guide planes (full) hold a depth term only if manifold_sigma_depth is set: by
            // default the soft slices alone keep depths apart.
            const ManifoldParams mp{s.manifold_slices, s.bilateral};
            manifold(stack, j.full, color_planes(j), g.log_depth, mp, r.out, progress);
            break;
        }
        case FilterKind::Auto: run_auto(j, r); break;
        case FilterKind::Regression: run_regression(j, r); break;
    }
    return r;
}

}  // namespace

StackResult run_filter(const FilterSettings& s, const std::vector<StackTerm>& terms, const Image& stack,
                       const SharedGuides& g, const ProgressSink& progress) {
    return filter_stack(s, terms, stack, nullptr, g, progress);
}

StackResult run_filter(const FilterSettings& s, const std::vector<StackTerm>& terms, Image&& stack,
                       const SharedGuides& g, const ProgressSink& progress) {
    StackResult r = filter_stack(s, terms, stack, &stack, g, progress);
    if (r.out.empty()) r.out = std::move(stack);  // auto: every term left as is
    return r;
}

}  // namespace lf
