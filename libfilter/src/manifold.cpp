#include "manifold.h"

#include <algorithm>
#include <cmath>

#include "separable.h"

namespace lf {

std::vector<Buffer> manifold_assignment(const Image& depth, int layers) {
    const size_t n = depth.pixels();
    const float* d = depth.plane(0);
    // Quantiles of the log depth of the hits, from a histogram (exact enough for centres
    // that merge when closer than 0.05).
    float lo = 1e30f, hi = -1e30f;
    size_t hits = 0;
    for (size_t i = 0; i < n; ++i)
        if (d[i] > 0.0f) {
            const float l = std::log(d[i]);
            lo = std::min(lo, l), hi = std::max(hi, l);
            ++hits;
        }
    std::vector<Buffer> a;
    const bool any_miss = hits < n;
    if (hits) {
        constexpr int kBins = 4096;
        const float bin = std::max(hi - lo, 1e-6f) / kBins;
        std::vector<size_t> hist(kBins + 1, 0);
        for (size_t i = 0; i < n; ++i)
            if (d[i] > 0.0f) ++hist[size_t(std::clamp(int((std::log(d[i]) - lo) / bin), 0, kBins))];
        Buffer centres;
        size_t cum = 0;
        int b = 0;
        for (int k = 0; k < std::max(1, layers); ++k) {
            const size_t target = size_t((k + 0.5) / std::max(1, layers) * double(hits));
            while (b < kBins && cum + hist[size_t(b)] <= target) cum += hist[size_t(b++)];
            const float c = std::min(hi, lo + (float(b) + 0.5f) * bin);
            if (centres.empty() || c - centres.back() > 0.05f) centres.push_back(c);
        }
        const float spread = centres.size() > 1 ? (centres.back() - centres.front()) / float(centres.size() - 1) : 1.0f;
        const float inv2s2 = 1.0f / (2.0f * 0.5f * spread * 0.5f * spread);
        const size_t K = centres.size();
        a.assign(K, Buffer(n, 0.0f));
        parallel_chunks(n, size_t(depth.width), [&](size_t b0, size_t b1) {
            float w[64];
            for (size_t i = b0; i < b1; ++i) {
                if (!(d[i] > 0.0f)) continue;
                const float ld = std::log(d[i]);
                float sum = 0;
                for (size_t k = 0; k < K; ++k) {
                    const float t = ld - centres[k];
                    w[k] = fast_exp_neg(-t * t * inv2s2);
                    sum += w[k];
                }
                if (sum < 1e-30f) {  // beyond the outer centres: the nearest layer takes it
                    const size_t k = ld < centres.front() ? 0 : K - 1;
                    a[k][i] = 1.0f;
                    continue;
                }
                // Shares under 1e-3 are dropped, so that each layer covers only part of the
                // image and the filter skips the rest.
                float kept = 0;
                for (size_t k = 0; k < K; ++k) {
                    w[k] = w[k] < 1e-3f * sum ? 0.0f : w[k];
                    kept += w[k];
                }
                for (size_t k = 0; k < K; ++k) a[k][i] = w[k] / kept;
            }
        });
    }
    if (any_miss) {
        Buffer miss(n, 0.0f);
        for (size_t i = 0; i < n; ++i) miss[i] = d[i] > 0.0f ? 0.0f : 1.0f;
        a.push_back(std::move(miss));
    }
    return a;
}

void manifold(const Image& color, const FeatureStack& fs, const std::vector<Buffer>& lum, const Image& depth,
              const ManifoldParams& p, Image& dst, const ProgressSink& progress) {
    const size_t n = color.pixels();
    const int C = color.channels;
    if (depth.empty()) {  // no depth: one layer, the separable filter
        separable_bilateral(color, fs, lum, p.filter, dst);
        return;
    }
    const auto a = manifold_assignment(depth, p.layers);
    Image out(color.width, color.height, C), norm(color.width, color.height, stack_layers(color));
    for (size_t k = 0; k < a.size(); ++k) {
        separable_composite(color, fs, lum, p.filter, a[k].data(), out, norm);
        progress.report(double(k + 1) / a.size());
    }
    parallel_chunks(n, size_t(color.width), [&](size_t b, size_t e) {
        for (int c = 0; c < C; ++c) {
            const float* w = norm.plane(c / 3);
            for (size_t i = b; i < e; ++i) out.plane(c)[i] = w[i] > 0.0f ? out.plane(c)[i] / w[i] : color.plane(c)[i];
        }
    });
    dst = std::move(out);
}

}  // namespace lf
