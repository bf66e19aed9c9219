#include "noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "guides.h"

namespace lf {

std::vector<unsigned char> flat_pixels(const FeatureStack& fs, const Buffer& ld, int W, int H) {
    std::vector<unsigned char> flat(size_t(W) * H, 0);
    for (int y = 1; y < H - 1; y += 2)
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
    return flat;
}

double relative_noise(const Image& im, const std::vector<unsigned char>& flat) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3) return 0.0;
    auto lum = [&](size_t i) {
        return 0.2126f * im.plane(0)[i] + 0.7152f * im.plane(1)[i] + 0.0722f * im.plane(2)[i];
    };
    std::vector<float> r;
    double mean = 0;
    for (int y = 1; y < H - 1; y += 2)
        for (int x = 1; x < W - 1; x += 2) {
            const size_t i = size_t(y) * W + x;
            if (!flat.empty() && !flat[i]) continue;
            float s = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (dx || dy) s += lum(size_t(long(i) + dy * W + dx));
            const float c = lum(i);
            r.push_back(std::abs(c - s / 8.0f));
            mean += std::abs(c);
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
