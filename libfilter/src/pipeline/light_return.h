// The denoised image keeps the render's light at large scales: what the filters took from the
// input in a neighbourhood (the fireflies' clipped energy, a bright sample's light spread thin
// into its neighbours' normalisers) goes back there.
#pragma once

#include "core/image.h"

namespace lf {

/// What light_return did: the light it returned, the input's total, and what was left of the
/// difference between the output's total and the input's (rounding), all over RGB.
struct LightReturn {
    double returned = 0.0;
    double held_back = 0.0;  // residual not returned: a broken sample's, or more than a neighbourhood's light can take
    double input_total = 0.0;
    double balance = 0.0;  // (output total - input total) / input total, after the return
};

/// Adds to `denoised` the low frequencies of the residual input - denoised: the residual
/// blurred by three boxes of `radius` pixels (about a Gaussian of sigma = radius), in its
/// normalised-scatter form, so that the light returned is the residual's total exactly and the
/// output's total is the input's. Scales under the radius (noise, detail) stay the filter's,
/// but where the filters' error there stands out of the input's noise: first, at radius / 4
/// and radius / 2, each pixel returns the share of its residual that a Wiener estimate over
/// its neighbourhood gives the filters' error (the mean residual's square against the
/// input's noise in it, from the differences of neighbouring pixels' residuals, which a
/// smooth error hardly reaches), where the input's noise is at most half the output's light
/// (a few bright samples are noise that stands out too).
/// The light goes back in proportion to the output's light around it (raised, where the
/// filters left a lit pixel far darker than its input around it, to 0.2 of the input's 3x3
/// mean; at the fine scales, which return the filters' error where it was taken, to the
/// light's mean over the scale, so that a dim pixel beside a bright one gets its own light
/// back), and no pixel's return at one scale may change another pixel by more than twice its
/// light; what a neighbourhood cannot take at the radius goes back at twice, four and eight
/// times it, and what is left then is held back (and counted), as a broken sample's residual
/// is whole: a broken sample is not light to give back.
/// Without `fine`, the fine scales are left out: for an input that is a mean over frames, each
/// of them fetched bilinearly at this frame's pixels, so that its noise is shared between
/// neighbouring pixels and the fine scales' estimate of it (which takes the pixels to be
/// independent) is too low: they would give back noise as the filters' error.
/// radius 0 returns nothing. RGB only; the same result for any thread count.
LightReturn return_light(Image& denoised, const Image& input, int radius, bool fine = true);

}  // namespace lf
