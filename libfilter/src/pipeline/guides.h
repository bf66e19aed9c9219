// The noise-free features that guide every filter: Cycles' Denoising Albedo, Normal and
// Depth, made safe to compute with (sanitize_guides), the albedo prefiltered, depth as a log.
#pragma once

#include "core/image.h"

namespace lf {

struct Guides {
    Image albedo;  // 3 channels, or empty
    Image normal;  // 3 channels, or empty; zero length where nothing was hit
    Image depth;   // 1 channel, or empty; 0 (or >= 1e9) where nothing was hit
    /// The depth is the Denoising Depth, along each pixel's ray (camera_motion.h); false: the
    /// Depth (Z) pass, along the camera's axis.
    bool depth_along_ray = true;
};

/// Replaces NaN/Inf by 0 and maps "no hit" depths (1e10 of the Depth pass) to 0. The albedo
/// or normal is left as it is where the decoder's scan found it finite already.
void sanitize_guides(Guides& g, bool albedo_finite = false, bool normal_finite = false);

/// The albedo the albedo guide planes are made from: a 3x3 binomial blur over the neighbours
/// on the same surface (by normal and depth).
Image prefilter_albedo(const Guides& g);

/// Log depth for the depth terms; misses (depth 0) get kMissLogDepth, far from every hit and
/// equal to each other, so background and foreground never mix. Empty without depth.
constexpr float kMissLogDepth = -1e3f;
Buffer log_depth_plane(const Image& depth);

/// prefilter_albedo into three planes of the image's size, times `scale` (the guide planes of
/// make_guide_features, prefiltered and scaled in one pass).
void prefilter_albedo_into(const Guides& g, float* const* out, float scale);

}  // namespace lf
