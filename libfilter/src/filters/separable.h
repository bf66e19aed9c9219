// Separable cross-bilateral filter: the weights of bilateral.h applied as a horizontal then a
// vertical 1-D pass, O(r) instead of O(r^2) per pixel. An approximation: a weight across an
// edge that only a diagonal path avoids is not the full filter's (docs/performance.md compares them).
#pragma once

#include "filters/bilateral.h"

namespace lf {

/// Horizontal then vertical pass over a stack of terms (guides.h): the weight of a tap is
/// exp(-spatial - features) from the shared `features`, times exp(-((c_ki - c_kj) s_ki)^2) from
/// term k's colour feature in `lum` (color_features; empty: no colour term, one weight for all).
/// `mask`, if not null, multiplies every tap's weight (normalised convolution: the manifold
/// filter passes its soft slice assignment here); `mask_out` then receives the filtered mask,
/// one plane per term.
void separable_bilateral(const Image& color, const FeatureStack& features, const ColourFeatures& lum,
                         const BilateralParams& p, Image& dst, const float* mask = nullptr,
                         Image* mask_out = nullptr);

/// The same with `mask`, composited: where the filtered mask of term k is not 0, adds
/// mask * result to `out` (C planes) and mask to `norm` (one plane per term), in place of
/// writing the result (manifold.h composites its depth slices so).
void separable_composite(const Image& color, const FeatureStack& features, const ColourFeatures& lum,
                         const BilateralParams& p, const float* mask, Image& out, Image& norm);

}  // namespace lf
