// Statistics of planes that the pipeline and the filters share: luminance, means that are
// the same for any thread count, and a fast order statistic.
#pragma once

#include <tbb/parallel_for.h>

#include <algorithm>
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
/// Row y of term_luminance (no mask), into `row` (stack.width floats).
void term_luminance_row(const Image& stack, int k, int y, float* row);
/// The same of n pixels of one term's planes (`channels` of them, at most 3 read), into `row`.
void term_luminance_row(const float* const* planes, int channels, size_t n, float* row);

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

/// A window of at most this many taps is summed tap by tap, in order: its sums are as exact
/// where the values before it were large as where they were not (a running sum that has added
/// and taken away values of many orders of magnitude keeps their rounding, and a window of
/// zeros sums to a little more or less than 0). Wider windows slide a running sum.
constexpr int kDirectTaps = 9;
/// sliding_box_sums' column sums: col[i] = the sum of rows[k][i] over k < count, in order.
void column_sums(double* col, const float* const* rows, int count, size_t n);
/// The same sliding: col[i] += add[i] and col[i] -= remove[i] (either may be null).
void slide_column_sums(double* col, const float* add, const float* remove, size_t n);
/// sliding_box_sums' row sums: out[x] = the sum of col over [x - r, x + r] inside [0, W).
void box_row_sums(const double* col, double* out, int W, int r);

/// The rows of a band that sliding_box_sums runs as one task.
constexpr int kSlidingBand = 32;

/// The positions of the (2r+1)-wide window at `at` inside [0, size): the first and last.
struct WindowPositions {
    int lo, hi;
    int count() const { return hi - lo + 1; }
    double mean() const { return 0.5 * (lo + hi); }
    /// The variance of the positions (whole numbers lo..hi).
    double variance() const { return (double(count()) * count() - 1) / 12.0; }
};
inline WindowPositions window_positions(int at, int r, int size) { return {std::max(0, at - r), std::min(size - 1, at + r)}; }

/// The number of pixels of the (2r+1)-wide window at `at` inside [0, size).
inline int window_span(int at, int r, int size) { return window_positions(at, r, size).count(); }

/// Sums of M per-pixel values over each pixel's (2r+1)^2 neighbourhood, clipped at the
/// image's borders, without a plane of them: `values(y, rows)` writes row y's values (rows[m]
/// holds W floats of value m), and `use(y, sums)` takes row y's sums (sums[m][x], double).
/// Bands of kSlidingBand rows keep a ring of the 2r + 1 rows in the window; the column sums
/// add those rows, and the row sums the columns, in double (tap by tap up to kDirectTaps,
/// sliding beyond). Bands run in parallel, each computing its own first rows' values again:
/// values(y) may be called more than once for a row, and use(y) once, for any thread count
/// and with the same sums.
template <class Values, class Use>
void sliding_box_sums(int W, int H, int r, int M, const Values& values, const Use& use) {
    const int bands = (H + kSlidingBand - 1) / kSlidingBand, R = 2 * r + 1;
    const bool direct = R <= kDirectTaps;
    tbb::parallel_for(0, bands, [&](int band) {
        const int y0 = band * kSlidingBand, y1 = std::min(H, y0 + kSlidingBand);
        const size_t row_size = size_t(M) * size_t(W);
        std::vector<float> ring(size_t(R) * row_size);
        std::vector<double> col(row_size, 0.0), sums(row_size);
        std::vector<float*> rows(static_cast<size_t>(M));
        std::vector<const double*> sum_rows(static_cast<size_t>(M));
        std::vector<const float*> window(static_cast<size_t>(R));
        for (int m = 0; m < M; ++m) sum_rows[size_t(m)] = sums.data() + size_t(m) * W;
        auto slot = [&](int y) { return ring.data() + size_t(y % R) * row_size; };
        auto fill = [&](int y) {  // row y's values into its slot
            float* s = slot(y);
            for (int m = 0; m < M; ++m) rows[size_t(m)] = s + size_t(m) * W;
            values(y, rows.data());
        };
        // The window of y0 but its last row; sliding, its column sums too.
        for (int y = std::max(0, y0 - r); y < std::min(H, y0 + r); ++y) {
            fill(y);
            if (!direct) slide_column_sums(col.data(), slot(y), nullptr, row_size);
        }
        for (int y = y0; y < y1; ++y) {
            const int leaving = y > y0 && y - r - 1 >= 0 ? y - r - 1 : -1;  // its slot is the one row y + r takes
            if (!direct && leaving >= 0) slide_column_sums(col.data(), nullptr, slot(leaving), row_size);
            if (y + r < H) {
                fill(y + r);
                if (!direct) slide_column_sums(col.data(), slot(y + r), nullptr, row_size);
            }
            if (direct) {
                int count = 0;
                for (int k = std::max(0, y - r); k <= std::min(H - 1, y + r); ++k) window[size_t(count++)] = slot(k);
                column_sums(col.data(), window.data(), count, row_size);
            }
            for (int m = 0; m < M; ++m) box_row_sums(col.data() + size_t(m) * W, sums.data() + size_t(m) * W, W, r);
            use(y, sum_rows.data());
        }
    });
}

}  // namespace lf
