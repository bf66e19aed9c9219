#include "pipeline/noise.h"

#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/features.h"

namespace lf {

namespace {
// One sampled row y of flat_pixels: ok[x] for every x of the row (the caller keeps the odd
// ones), neighbour by neighbour, each a branch-free loop over the row.
template <int N>
LF_INLINE void flat_row(const FeatureStack& fs, const Buffer& ld, int W, int y, unsigned char* ok, float* e) {
    std::fill(ok, ok + W, 1);
    const size_t ri = size_t(y) * W;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            const size_t rj = size_t(y + dy) * W;
            for (int x = 1; x < W - 1; ++x) e[x] = 0.0f;
            add_feature_distances<N>(e, fs, ri, rj, dx, 1, W - 1);
            if (!ld.empty()) {
                const float* zi = ld.data() + ri;
                const float* zj = ld.data() + rj + dx;
                for (int x = 1; x < W - 1; ++x) ok[x] &= e[x] <= 1.0f && std::abs(zi[x] - zj[x]) <= 0.02f;
            } else {
                for (int x = 1; x < W - 1; ++x) ok[x] &= e[x] <= 1.0f;
            }
        }
}
}  // namespace

int noise_sample_step(int W, int H) {
    int step = 2;
    while (size_t(W / step) * size_t(H / step) > 150000) step *= 2;
    return step;
}

namespace {
int sampled_rows(int H, int step) { return H < 3 ? 0 : (H - 3) / step + 1; }  // y = 1 + step k <= H - 2

// The standard deviation of noise from |samples| of it (mean_abs their mean): 1.4826 times
// their median. Sparse, heavy-tailed noise (1-4 spp indirect light: most pixels 0) has a
// median of 0; half the mean-based estimate (mean |r| = 0.798 sigma for Gaussian noise)
// keeps it from reading as noise-free.
double robust_sigma(const std::vector<float>& abs_samples, double mean_abs) {
    return std::max(1.4826 * kth_smallest(abs_samples, abs_samples.size() / 2), 0.5 * mean_abs / 0.798);
}
}  // namespace

std::vector<unsigned char> flat_pixels(const FeatureStack& fs, const Buffer& ld, int W, int H) {
    std::vector<unsigned char> flat(size_t(W) * H, 0);
    if (W < 3) return flat;
    const int step = noise_sample_step(W, H);
    tbb::parallel_for(tbb::blocked_range<int>(0, sampled_rows(H, step)), [&](const tbb::blocked_range<int>& rg) {
        std::vector<unsigned char> ok(static_cast<size_t>(W));
        std::vector<float> e(static_cast<size_t>(W));
        for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
            for (int row = rg.begin(); row < rg.end(); ++row) {
                const int y = 1 + step * row;
                flat_row<decltype(lanes)::value>(fs, ld, W, y, ok.data(), e.data());
                for (int x = 1; x < W - 1; x += step) flat[size_t(y) * W + x] = ok[size_t(x)];
            }
        });
    });
    return flat;
}

namespace {
// One sampled row y of relative_noise: the residual |l - mean of its 8 neighbours| and |l| at
// every pixel of the row (the caller keeps the odd, flat ones). Whole rows of luminance
// first, so that both loops vectorise.
LF_ROW_KERNEL
void residual_row(const float* const* rgb, int W, int y, float* lum3, float* res, float* absl) {
    for (int r = 0; r < 3; ++r) {
        const size_t o = size_t(y - 1 + r) * W;
        float* l = lum3 + size_t(r) * W;
        for (int x = 0; x < W; ++x) l[x] = rec709(rgb[0][o + x], rgb[1][o + x], rgb[2][o + x]);
    }
    const float *u = lum3, *m = lum3 + W, *d = lum3 + 2 * size_t(W);
    for (int x = 1; x < W - 1; ++x) {
        const float s = u[x - 1] + u[x] + u[x + 1] + m[x - 1] + m[x + 1] + d[x - 1] + d[x] + d[x + 1];
        res[x] = std::abs(m[x] - s / 8.0f);
        absl[x] = std::abs(m[x]);
    }
}
}  // namespace

namespace {
// relative_noise over the sampled pixels `keep(i, |l_i|)` takes (i the pixel's index).
template <class Keep>
double sampled_relative_noise(const Image& im, int c0, const Keep& keep) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3 || im.channels < c0 + 3) return 0.0;
    const float* rgb[3] = {im.plane(c0), im.plane(c0 + 1), im.plane(c0 + 2)};
    // Residuals row by row (every step-th row), joined in row order: thread-count independent.
    const int step = noise_sample_step(W, H), rows = sampled_rows(H, step);
    std::vector<std::vector<float>> row_r(static_cast<size_t>(rows));
    std::vector<double> row_mean(size_t(rows), 0.0);
    tbb::parallel_for(tbb::blocked_range<int>(0, rows), [&](const tbb::blocked_range<int>& rg) {
        std::vector<float> lum3(size_t(W) * 3), res(static_cast<size_t>(W)), absl(static_cast<size_t>(W));
        for (int k = rg.begin(); k < rg.end(); ++k) {
            const int y = 1 + step * k;
            residual_row(rgb, W, y, lum3.data(), res.data(), absl.data());
            std::vector<float>& out = row_r[size_t(k)];
            out.reserve(size_t(W / step + 1));
            for (int x = 1; x < W - 1; x += step) {
                if (!keep(size_t(y) * W + x, absl[size_t(x)])) continue;
                out.push_back(res[size_t(x)]);
                row_mean[size_t(k)] += absl[size_t(x)];
            }
        }
    });
    std::vector<float> r;
    double mean = 0;
    for (int k = 0; k < rows; ++k) {
        r.insert(r.end(), row_r[size_t(k)].begin(), row_r[size_t(k)].end());
        mean += row_mean[size_t(k)];
    }
    if (r.size() < kMinNoiseSamples) return 0.0;
    double mean_r = 0;
    for (float v : r) mean_r += v;
    mean_r /= double(r.size());
    mean /= double(r.size());
    if (mean <= 0) return 0.0;
    return robust_sigma(r, mean_r) * std::sqrt(8.0 / 9.0) / mean;
}
}  // namespace

namespace {
// The mean luminance of term c0 over the sampled pixels that hold some of its light, summed
// row by row in row order (thread-count independent); 0 where none does.
double lit_mean(const Image& im, int c0) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3 || im.channels < c0 + 3) return 0.0;
    const float *r = im.plane(c0), *g = im.plane(c0 + 1), *b = im.plane(c0 + 2);
    const int step = noise_sample_step(W, H), rows = sampled_rows(H, step);
    std::vector<double> row_sum(size_t(rows), 0.0);
    std::vector<long long> row_n(size_t(rows), 0);
    tbb::parallel_for(0, rows, [&](int k) {
        for (int x = 1, y = 1 + step * k; x < W - 1; x += step) {
            const size_t i = size_t(y) * W + x;
            const float l = std::abs(rec709(r[i], g[i], b[i]));
            if (l > 0.0f && std::isfinite(l)) row_sum[size_t(k)] += l, ++row_n[size_t(k)];
        }
    });
    double sum = 0;
    long long n = 0;
    for (int k = 0; k < rows; ++k) sum += row_sum[size_t(k)], n += row_n[size_t(k)];
    return n ? sum / double(n) : 0.0;
}
}  // namespace

double relative_noise(const Image& im, const std::vector<unsigned char>& flat, int c0, bool volume) {
    if (flat.empty()) return sampled_relative_noise(im, c0, [](size_t, float) { return true; });
    const double on_flat = sampled_relative_noise(im, c0, [&](size_t i, float) { return flat[i] != 0; });
    if (on_flat != 0.0) return on_flat;
    // A volume's guides are the surfaces behind it, so the pixels flat in them need not hold
    // its light (at 2 spp those of the fog lay outside its beam): where they give no figure,
    // the pixels that hold its light do.
    if (volume) return sampled_relative_noise(im, c0, [](size_t, float l) { return l > 0.0f; });
    // A surface seen through a volume, or through glass, has guides as noisy as its light
    // (each sample scatters in front of it, or not, and Cycles averages their depths,
    // normals and albedos), so none of its pixels is flat. Its light is then measured where it
    // is at least half its mean: the dimmest pixels, lit by a stray sample or two, read as
    // noisier than the term is; the brightest hold a surface's light.
    const float bright = float(kLitShare * lit_mean(im, c0));
    return sampled_relative_noise(im, c0, [bright](size_t, float l) { return l > 0.0f && l >= bright; });
}

double relative_noise_from_halves(const Buffer& lum_diff, const Image& im, int c0) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3 || im.channels < c0 + 3) return 0.0;
    const float *r = im.plane(c0), *g = im.plane(c0 + 1), *b = im.plane(c0 + 2);
    const int step = noise_sample_step(W, H), rows = sampled_rows(H, step);
    std::vector<float> d;
    double mean = 0, mean_d = 0;
    for (int k = 0; k < rows; ++k)
        for (int x = 1, y = 1 + step * k; x < W - 1; x += step) {
            const size_t i = size_t(y) * W + x;
            const float v = std::abs(lum_diff[i]), l = rec709(r[i], g[i], b[i]);
            if (!std::isfinite(v) || !std::isfinite(l)) continue;
            d.push_back(v);
            mean_d += v;
            mean += std::abs(l);
        }
    if (d.size() < kMinNoiseSamples || mean <= 0) return 0.0;
    mean /= double(d.size());
    mean_d /= double(d.size());
    return robust_sigma(d, mean_d) / mean;
}

}  // namespace lf
