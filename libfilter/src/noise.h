// Per-layer noise estimation: how noisy is this light layer, relative to its signal?
#pragma once

#include "image.h"

namespace lf {

/// Robust relative noise level of an illumination image: the standard deviation of the
/// luminance residual against the mean of the 8 neighbours (1.4826 * median |r|, scaled by
/// sqrt(8/9) for an i.i.d. pixel noise), over the mean luminance. Median-based, so edges and
/// texture (a minority of pixels) barely move it. 0 for an empty or constant image.
double relative_noise(const Image& illum);

}  // namespace lf
