// Statistics of planes that the pipeline and the filters share: luminance, means that are
// the same for any thread count, and a fast order statistic.
#pragma once

#include <vector>

#include "core/image.h"
#include "simd/dispatch.h"

// rec709 also takes the vectors of vec.h, which never cross a call (dispatch.h).
#pragma GCC diagnostic ignored "-Wpsabi"

namespace lf {

/// Rec. 709 luminance of one pixel, or of a vector of them (simd/vec.h; always inlined, so
/// that it is compiled for the kernel's target): the one place for its weights.
template <class T>
LF_INLINE T rec709(const T& r, const T& g, const T& b) {
    return 0.2126f * r + 0.7152f * g + 0.0722f * b;
}

/// The variance of v over each pixel's (2r+1)^2 neighbourhood, box_mean(v^2) - mean^2 (at
/// least 0), `mean` being box_mean(v, W, H, r).
Buffer box_variance(const Buffer& v, const Buffer& mean, int W, int H, int r);

/// Luminance (Rec. 709) of term k of a stack (a term of fewer than 3 channels: its first
/// plane); non-finite values give 0. Where a mask is given and not set: outside.
Buffer term_luminance(const Image& stack, int k, const unsigned char* mask = nullptr, float outside = 0.0f);

/// The k-th smallest of values >= 0 (not NaN), as std::nth_element would put at v[k], found
/// by a histogram of the top 16 bits of each float (floats >= 0 order as their bits do) and a
/// selection within one bin: two passes, where nth_element over 500k values costs ~5 ms.
float kth_smallest(const std::vector<float>& v, size_t k);

/// Mean of |v| over the plane (where `mask` is set, if given), the same for any thread count.
double mean_abs(const Buffer& v);
double mean_abs(const float* v, size_t n, const unsigned char* mask = nullptr);
/// The mean of v (W x H) over each pixel's (2r+1)^2 neighbourhood, clipped at the borders:
/// rows, then columns, each sum over its taps in order (vectorised along the rows); the same
/// for any thread count.
Buffer box_mean(const Buffer& v, int W, int H, int r);
/// term_luminance, and its mean_abs where the mask is set, in one pass (the same values).
Buffer term_luminance(const Image& stack, int k, const unsigned char* mask, float outside, double& mean_abs_on_mask);

}  // namespace lf
