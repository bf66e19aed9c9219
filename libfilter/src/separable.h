// Separable cross-bilateral filter: the weights of bilateral.h applied as a horizontal then a
// vertical 1-D pass, O(r) instead of O(r^2) per pixel. An approximation: a weight across an
// edge that only a diagonal path avoids is not the full filter's (measured in the README).
#pragma once

#include "bilateral.h"

namespace lf {

/// Horizontal then vertical pass over `features` (which include the colour plane).
/// `mask`, if not null, multiplies every tap's weight (normalised convolution: the manifold
/// filter passes its soft layer assignment here); `mask_out` then receives the filtered mask.
void separable_bilateral(const Image& color, const FeatureStack& features, const BilateralParams& p,
                         Image& dst, const float* mask = nullptr, Buffer* mask_out = nullptr);

}  // namespace lf
