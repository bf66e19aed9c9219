// The per-pixel variance of a light term, measured from two half renders (half_renders.h):
// the halves' difference D = (A - B) / 2 of its light pass, demodulated as the term is, gives
// the variance of the whole render's luminance as lum(D)^2 (Rousselle et al. 2012, "Adaptive
// Rendering with Non-Local Means Filtering"). One pixel's lum(D)^2 has one degree of freedom,
// so it is averaged over a small window, as Rousselle et al. do, before a filter uses it; the
// a-trous filter then smooths it further (SVGF's 3x3 prefilter).
#pragma once

#include "core/image.h"
#include "cycles/plan.h"
#include "cycles/recombine.h"

namespace lf {

/// The half-window of the box that averages the per-pixel estimates: 3x3 pixels for the
/// a-trous luminance term and regression's weights (wider boxes blur the variance across
/// edges; docs/halves.md).
constexpr int kHalfVarianceRadius = 1;
/// 9x9 for the bilateral family's colour bandwidth (color_features): that bandwidth is the
/// centre pixel's alone, and one from fewer samples moves with its noise and leaves blotches.
constexpr int kColourVarianceRadius = 4;

/// The luminance of term t's halves' difference, demodulated as the term is: from
/// `light_diff` (the difference of its light pass) and the whole render's passes `px` (its
/// colour). Non-finite values count as 0. A sample of the render's noise at each pixel.
Buffer half_difference_luminance(const Term& t, const Image& light_diff, const PassImages& px);

/// The luminance variance per pixel as the a-trous luminance term uses it, from
/// half_difference_luminance: twice a pixel's variance (the term tests the difference of two
/// pixels), averaged over the (2 radius + 1)^2 box.
Buffer half_variance(const Buffer& lum_diff, int width, int height, int radius = kHalfVarianceRadius);

}  // namespace lf
