// Manifold filtering (Bauszat, Eisemann, John and Magnor 2015, "Sample-Based Manifold
// Filtering for Interactive Global Illumination and Depth of Field"): split the image into
// depth slices, filter each slice on its own, composite. Slices are soft: every pixel belongs
// to each slice with a Gaussian weight of its log depth around the slice's centre, as Gastal
// and Oliveira 2012, "Adaptive Manifolds for Real-Time High-Dimensional Filtering" (sec. 4),
// assign pixels to their manifolds.
#pragma once

#include "filters/bilateral.h"

namespace lf {

struct ManifoldParams {
    int slices = int(param_default(ParamId::Slices, FilterKind::Manifold));  // at quantiles of the log depth
    BilateralParams filter;   // the separable cross-bilateral run inside each slice
};

/// out(p) = sum_k a_k(p) * [sum_q w(p,q) a_k(q) c(q) / sum_q w(p,q) a_k(q)], with a_k the
/// soft assignment to slice k (sum_k a_k = 1; misses form a slice of their own) and w the
/// separable cross-bilateral weight on albedo, normal and colour (and depth, if its bandwidth is
/// set: off by default, FilterSettings::manifold_sigma_depth). A pixel only gathers from its
/// own slices, so a foreground edge never bleeds into the background behind it; and unlike a
/// narrow per-pixel depth term, the soft slices do not stop at the noise of a depth that the
/// lens has mixed from foreground and background.
/// `color` is a stack of terms and `lum` their colour features, as in separable_bilateral;
/// `log_depth` is log_depth_plane of the depth (kMissLogDepth where nothing was hit).
void manifold(const Image& color, const FeatureStack& features, const ColourFeatures& lum,
              const Buffer& log_depth, const ManifoldParams& p, Image& dst, const ProgressSink& progress = {});

/// The soft assignment planes (one per slice, misses last), from the log depth of `width`-wide
/// rows; and from a depth image (its log_depth_plane), for tests.
std::vector<Buffer> manifold_assignment(const Buffer& log_depth, int width, int slices);
std::vector<Buffer> manifold_assignment(const Image& depth, int slices);

}  // namespace lf
