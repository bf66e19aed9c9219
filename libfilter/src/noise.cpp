#include "noise.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "guides.h"

namespace lf {

std::vector<unsigned char> flat_pixels(const FeatureStack& fs, const Buffer& ld, int W, int H) {
    std::vector<unsigned char> flat(size_t(W) * H, 0);
    tbb::parallel_for(0, std::max(0, (H - 1) / 2), [&](int row) {
        const int y = 1 + 2 * row;
        for (int x = 1; x < W - 1; x += 2) {
            const size_t i = size_t(y) * W + x;
            bool ok = true;
            for (int dy = -1; dy <= 1 && ok; ++dy)
                for (int dx = -1; dx <= 1 && ok; ++dx) {
                    const size_t j = size_t(long(i) + dy * W + dx);
                    float e = 0;
                    for (const auto& p : fs.planes) {
                        const float d = (*p)[i] - (*p)[j];
                        e += d * d;
                    }
                    ok = e <= 1.0f && (ld.empty() || std::abs(ld[i] - ld[j]) <= 0.02f);
                }
            flat[i] = ok;
        }
    });
    return flat;
}

double relative_noise(const Image& im, const std::vector<unsigned char>& flat, int c0) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3 || im.channels < c0 + 3) return 0.0;
    const float *pr = im.plane(c0), *pg = im.plane(c0 + 1), *pb = im.plane(c0 + 2);
    auto lum = [&](size_t i) { return 0.2126f * pr[i] + 0.7152f * pg[i] + 0.0722f * pb[i]; };
    // Residuals row by row (every second row), joined in row order: thread-count independent.
    const int rows = (H - 1) / 2;
    std::vector<std::vector<float>> row_r(static_cast<size_t>(rows));
    std::vector<double> row_mean(size_t(rows), 0.0);
    tbb::parallel_for(0, rows, [&](int k) {
        const int y = 1 + 2 * k;
        for (int x = 1; x < W - 1; x += 2) {
            const size_t i = size_t(y) * W + x;
            if (!flat.empty() && !flat[i]) continue;
            float s = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (dx || dy) s += lum(size_t(long(i) + dy * W + dx));
            const float c = lum(i);
            row_r[size_t(k)].push_back(std::abs(c - s / 8.0f));
            row_mean[size_t(k)] += std::abs(c);
        }
    });
    std::vector<float> r;
    double mean = 0;
    for (int k = 0; k < rows; ++k) {
        r.insert(r.end(), row_r[size_t(k)].begin(), row_r[size_t(k)].end());
        mean += row_mean[size_t(k)];
    }
    if (r.size() < 16) return 0.0;
    double mean_r = 0;
    for (float v : r) mean_r += v;
    mean_r /= double(r.size());
    mean /= double(r.size());
    if (mean <= 0) return 0.0;
    std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
    // Sparse, heavy-tailed noise (1-4 spp indirect light: most pixels 0) has a median residual
    // of 0; half the mean-based estimate (mean |r| = 0.798 sigma for Gaussian noise) keeps it
    // from reading as noise-free.
    const double robust = 1.4826 * r[r.size() / 2];
    const double sigma = std::max(robust, 0.5 * mean_r / 0.798) * std::sqrt(8.0 / 9.0);
    return sigma / mean;
}

}  // namespace lf
