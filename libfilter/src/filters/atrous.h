// Edge-avoiding a-trous wavelet filter (Dammertz et al. 2010) with variance-guided luminance
// edge-stopping (Schied et al. 2017, SVGF, eqs. 3-5).
#pragma once

#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "filters/parameters.h"
#include "pipeline/features.h"

namespace lf {

/// Defaults from the parameter table.
struct AtrousParams {
    static constexpr FilterKind kKind = FilterKind::Atrous;
    int levels = int(param_default(ParamId::Levels, kKind));  // level i uses the 5x5 B3 kernel dilated by 2^i
    /// SVGF s_l: luminance term |l_p-l_q| / (s_l sqrt(g3x3(Var l_p)))
    float sigma_luminance = float(param_default(ParamId::SigmaLuminance, kKind));
    float sigma_normal = float(param_default(ParamId::SigmaNormal, kKind));  // Gaussian on |n_p - n_q|
    /// SVGF s_z: |z_p-z_q| / (s_z |grad z_p . (p-q)|), z = log depth
    float sigma_depth = float(param_default(ParamId::SigmaDepth, kKind));
    float sigma_albedo = float(param_default(ParamId::SigmaAlbedo, kKind));  // Gaussian on albedo differences
    /// The variance estimate is capped at (variance_cap * relative noise of the term * local
    /// mean)^2, so that a clean render's real detail is not taken for noise; for a term whose
    /// noise is at least half its light it is held to at least a quarter of that, so that the
    /// noise is not taken for detail (0: neither).
    float variance_cap = float(param_default(ParamId::VarianceCap, kKind));
};

/// Filters `color` through `levels` a-trous iterations. Weight of tap q for pixel p at level i:
///   w = h(dx) h(dy) * exp(-sum_k (f_kp - f_kq)^2 - |z_p - z_q| / (s_z |grad z_p| |p-q| + e)
///                         - |l_p - l_q| / (s_l sqrt(g(Var_p)) + e)),
/// h = (1, 4, 6, 4, 1)/16. The variance is carried through the levels with the squared
/// weights (SVGF eq. 4). `guides` holds the albedo and normal planes (pre-scaled), `log_depth`
/// the log depth (or empty).
/// `color` may be a stack of light terms (guides.h): the feature and depth part of a tap's
/// exponent is computed once for all, and each term adds its own luminance term and keeps its
/// own variance. `term_levels[k]`, if given, is term k's number of levels (0: left as is).
/// `masks[k]`, if given and not null (width x height, 0 or 1), is where term k is filtered
/// and where its taps count: a light term is filtered where its colour pass is not 0, and its
/// values elsewhere (multiplied by 0 in the recombination) pass through. This skips the
/// pixels a term does not reach (glass covers a small part of an image), and keeps the term's zeros
/// beyond its surface from darkening its edges.
/// `variances[k]`, if given and not null, is term k's luminance variance per pixel, measured
/// (two halves): it replaces the estimate from the 3x3 neighbourhood, and is not capped.
void atrous(const Image& color, const FeatureStack& guides, const Buffer& log_depth,
            const AtrousParams& p, Image& dst, const ProgressSink& progress = {},
            const std::vector<int>& term_levels = {}, const std::vector<float>& term_noise = {},
            const std::vector<const unsigned char*>& masks = {}, const std::vector<const float*>& variances = {});
/// The same, consuming `color`: its planes become the second of the two stacks that the levels
/// write in turn, so that no second stack is allocated and what passes through a mask (the
/// input) is copied at level 0 only, not again at level 1.
void atrous(Image&& color, const FeatureStack& guides, const Buffer& log_depth, const AtrousParams& p, Image& dst,
            const ProgressSink& progress = {}, const std::vector<int>& term_levels = {},
            const std::vector<float>& term_noise = {}, const std::vector<const unsigned char*>& masks = {},
            const std::vector<const float*>& variances = {});

}  // namespace lf
