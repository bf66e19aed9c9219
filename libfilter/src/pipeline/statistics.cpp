#include "pipeline/statistics.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "core/parallel.h"
#include "simd/dispatch.h"

namespace lf {

namespace {
// term_luminance over pixels [b, e), into out[0, e - b).
void luminance_range(const Image& im, int k, const unsigned char* mask, float outside, float* out, size_t b, size_t e) {
    const float* planes[3] = {};
    for (int c = 3 * k; c < std::min(3 * k + 3, im.channels); ++c) planes[c - 3 * k] = im.plane(c) + b;
    term_luminance_row(planes, std::min(3, std::max(0, im.channels - 3 * k)), e - b, out);
    if (mask)
        for (size_t i = 0; i < e - b; ++i) out[i] = mask[b + i] ? out[i] : outside;
}
}  // namespace

void term_luminance_row(const float* const* planes, int channels, size_t n, float* out) {
    if (channels < 3) {
        if (channels > 0) std::copy(planes[0], planes[0] + n, out);
        else std::fill(out, out + n, 0.0f);
    } else {
        const float *r = planes[0], *g = planes[1], *bl = planes[2];
        for (size_t i = 0; i < n; ++i) out[i] = rec709(r[i], g[i], bl[i]);
    }
    for (size_t i = 0; i < n; ++i) out[i] = std::isfinite(out[i]) ? out[i] : 0.0f;
}

void term_luminance_row(const Image& im, int k, int y, float* row) {
    const size_t b = size_t(y) * im.width;
    luminance_range(im, k, nullptr, 0.0f, row, b, b + size_t(im.width));
}

Buffer term_luminance(const Image& im, int k, const unsigned char* mask, float outside) {
    Buffer l(im.pixels());  // written in full below, by all threads
    parallel_chunks(l.size(), size_t(im.width), [&](size_t b, size_t e) { luminance_range(im, k, mask, outside, l.data() + b, b, e); });
    return l;
}

float kth_smallest(const std::vector<float>& v, size_t k) {
    std::vector<unsigned> hist(size_t(1) << 16, 0);
    for (float x : v) ++hist[std::bit_cast<unsigned>(x) >> 16];
    unsigned bin = 0;
    size_t before = 0;
    while (before + hist[bin] <= k) before += hist[bin++];
    std::vector<float> in_bin;
    in_bin.reserve(hist[bin]);
    for (float x : v)
        if (std::bit_cast<unsigned>(x) >> 16 == bin) in_bin.push_back(x);
    std::nth_element(in_bin.begin(), in_bin.begin() + long(k - before), in_bin.end());
    return in_bin[k - before];
}

double mean_abs(const Buffer& l) { return mean_abs(l.data(), l.size()); }

namespace {
// Sum of |p[0, n)| where m is set (everywhere if m is null), and how many that is: 16 float
// lanes over runs of 1024 values (so that the loop vectorises and a lane adds at most 64
// values), each run's lanes added in double.
LF_ROW_KERNEL
void sum_abs(const float* p, const unsigned char* m, size_t n, double& sum, double& count) {
    for (size_t r = 0; r < n; r += 1024) {
        const size_t e = std::min(n, r + 1024);
        float s[16] = {}, c[16] = {};
        size_t i = r;
        if (m) {
            for (; i + 16 <= e; i += 16)
                for (int j = 0; j < 16; ++j) {
                    const bool on = m[i + size_t(j)] != 0;
                    s[j] += on ? std::abs(p[i + size_t(j)]) : 0.0f;
                    c[j] += on ? 1.0f : 0.0f;
                }
            for (; i < e; ++i) s[0] += m[i] ? std::abs(p[i]) : 0.0f, c[0] += m[i] ? 1.0f : 0.0f;
        } else {
            for (; i + 16 <= e; i += 16)
                for (int j = 0; j < 16; ++j) s[j] += std::abs(p[i + size_t(j)]);
            for (; i < e; ++i) s[0] += std::abs(p[i]);
            c[0] = float(e - r);
        }
        for (int j = 0; j < 16; ++j) sum += s[j], count += c[j];
    }
}
}  // namespace

namespace {
// The mean of |l| over [0, n) where mask is set, from partial sums per fixed block, added in
// order (the same result for any thread count); fill(b, e) writes l[b, e) first.
template <class Fill>
double block_mean_abs(const float* l, size_t n, const unsigned char* mask, const Fill& fill) {
    const size_t block = size_t(1) << 14, nb = (n + block - 1) / block;
    std::vector<double> sum(nb, 0.0), count(nb, 0.0);
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        const size_t i0 = k * block, i1 = std::min(n, i0 + block);
        fill(i0, i1);
        sum_abs(l + i0, mask ? mask + i0 : nullptr, i1 - i0, sum[k], count[k]);
    });
    double s = 0.0, c = 0.0;
    for (size_t k = 0; k < nb; ++k) s += sum[k], c += count[k];
    return c > 0 ? s / c : 0.0;
}
}  // namespace

double mean_abs(const float* l, size_t n, const unsigned char* mask) {
    return block_mean_abs(l, n, mask, [](size_t, size_t) {});
}

Buffer term_luminance(const Image& im, int k, const unsigned char* mask, float outside, double& mean_abs_on_mask) {
    Buffer l(im.pixels());  // written in full below, by all threads
    mean_abs_on_mask = block_mean_abs(l.data(), l.size(), mask,
                                      [&](size_t b, size_t e) { luminance_range(im, k, mask, outside, l.data() + b, b, e); });
    return l;
}

// column_sums of a window of 5 rows, each sum in the same order in one pass.
LF_ROW_KERNEL void column_sums_of_5(double* __restrict col, const float* r0, const float* r1, const float* r2,
                                    const float* r3, const float* r4, size_t n) {
    for (size_t i = 0; i < n; ++i) col[i] = (((double(r0[i]) + r1[i]) + r2[i]) + r3[i]) + r4[i];
}

LF_ROW_KERNEL void column_sums(double* col, const float* const* rows, int count, size_t n) {
    if (count == 5) return column_sums_of_5(col, rows[0], rows[1], rows[2], rows[3], rows[4], n);
    std::fill(col, col + n, 0.0);
    for (int k = 0; k < count; ++k) {
        const float* row = rows[k];
        for (size_t i = 0; i < n; ++i) col[i] += double(row[i]);
    }
}

LF_ROW_KERNEL void slide_column_sums(double* col, const float* add, const float* remove, size_t n) {
    if (remove)
        for (size_t i = 0; i < n; ++i) col[i] -= double(remove[i]);
    if (add)
        for (size_t i = 0; i < n; ++i) col[i] += double(add[i]);
}

// box_row_sums at r = 2 over x in [2, W - 2), each sum in the same order in one pass.
LF_ROW_KERNEL void box_row_sums_of_5(const double* c, double* __restrict out, int W) {
    for (int x = 2; x < W - 2; ++x) out[x] = (((c[x - 2] + c[x - 1]) + c[x]) + c[x + 1]) + c[x + 2];
}

LF_ROW_KERNEL void box_row_sums(const double* c, double* out, int W, int r) {
    if (r == 2 && W > 4) {  // the border columns tap by tap, the others in one pass
        for (int x : {0, 1, W - 2, W - 1}) {
            double s = 0.0;
            for (int k = std::max(0, x - 2); k <= std::min(W - 1, x + 2); ++k) s += c[k];
            out[x] = s;
        }
        return box_row_sums_of_5(c, out, W);
    }
    if (2 * r + 1 <= kDirectTaps) {
        std::fill(out, out + W, 0.0);
        for (int k = -r; k <= r; ++k)
            for (int x = std::max(0, -k); x < std::min(W, W - k); ++x) out[x] += c[x + k];
        return;
    }
    double run = 0.0;
    for (int x = 0; x < std::min(W, r); ++x) run += c[x];
    for (int x = 0; x < W; ++x) {
        if (x + r < W) run += c[x + r];
        if (x - r - 1 >= 0) run -= c[x - r - 1];
        out[x] = run;
    }
}

Buffer box_mean(const Buffer& v, int W, int H, int r) {
    Buffer rows(v.size()), out(v.size());
    auto span = [r](int at, int size) { return float(std::min(size - 1, at + r) - std::max(0, at - r) + 1); };
    parallel_chunks(size_t(H), 1, [&](size_t b, size_t e) {
        for (size_t y = b; y < e; ++y) {
            const float* in = v.data() + y * W;
            float* o = rows.data() + y * W;
            std::fill(o, o + W, 0.0f);
            for (int k = -r; k <= r; ++k)
                for (int x = std::max(0, -k); x < std::min(W, W - k); ++x) o[x] += in[x + k];
            for (int x = 0; x < W; ++x) o[x] /= span(x, W);
        }
    });
    parallel_chunks(size_t(H), 1, [&](size_t b, size_t e) {
        for (size_t y = b; y < e; ++y) {
            float* o = out.data() + y * W;
            std::fill(o, o + W, 0.0f);
            const int y0 = std::max(0, int(y) - r), y1 = std::min(H - 1, int(y) + r);
            for (int k = y0; k <= y1; ++k) {
                const float* in = rows.data() + size_t(k) * W;
                for (int x = 0; x < W; ++x) o[x] += in[x];
            }
            const float n = float(y1 - y0 + 1);
            for (int x = 0; x < W; ++x) o[x] /= n;
        }
    });
    return out;
}

Buffer box_variance(const Buffer& v, const Buffer& mean, int W, int H, int r) {
    Buffer sq(v.size());
    parallel_chunks(v.size(), size_t(W), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) sq[i] = v[i] * v[i];
    });
    Buffer var = box_mean(sq, W, H, r);
    parallel_chunks(v.size(), size_t(W), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) var[i] = std::max(0.0f, var[i] - mean[i] * mean[i]);
    });
    return var;
}

}  // namespace lf
