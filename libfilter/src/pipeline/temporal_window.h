// The offline window of frames (issue 20's "window"): this frame's planes and its neighbours'
// reprojected ones (reprojection.h), averaged per pixel over the samples each pixel has. A
// pixel whose history was rejected (a disocclusion, another surface) keeps its own value
// alone, so nothing of another surface is left on it (no ghost).
#pragma once

#include <vector>

#include "core/image.h"
#include "pipeline/reprojection.h"

namespace lf {

struct WindowMean {
    Image planes;                        // per pixel, the mean over its samples
    std::vector<unsigned char> samples;  // per pixel, how many frames it holds (1: its own only)
};

/// The mean of `here` and, where valid, each of `neighbours` (each this frame's size and
/// channel count), every sample weighing 1. Non-finite neighbour values are not counted.
WindowMean window_mean(const Image& here, const std::vector<const Reprojected*>& neighbours);

}  // namespace lf
