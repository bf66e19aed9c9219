#include "noise.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "guides.h"

namespace lf {

double relative_noise(const Image& im, const FeatureStack& fs, const Buffer& ld) {
    const int W = im.width, H = im.height;
    if (W < 3 || H < 3) return 0.0;
    Buffer l(im.pixels());
    for (size_t i = 0; i < l.size(); ++i)
        l[i] = 0.2126f * im.plane(0)[i] + 0.7152f * im.plane(1)[i] + 0.0722f * im.plane(2)[i];
    Buffer r;
    r.reserve(l.size());
    double mean = 0;
    auto flat = [&](size_t i) {  // every neighbour within one bandwidth of the centre
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const size_t j = size_t(long(i) + dy * W + dx);
                float e = 0;
                for (const auto& p : fs.planes) {
                    const float d = (*p)[i] - (*p)[j];
                    e += d * d;
                }
                if (e > 1.0f || (!ld.empty() && std::abs(ld[i] - ld[j]) > 0.02f)) return false;
            }
        return true;
    };
    for (int y = 1; y < H - 1; ++y)
        for (int x = 1; x < W - 1; ++x) {
            if ((!fs.planes.empty() || !ld.empty()) && !flat(size_t(y) * W + x)) continue;
            float s = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if (dx || dy) s += l[size_t(y + dy) * W + x + dx];
            const float c = l[size_t(y) * W + x];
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
