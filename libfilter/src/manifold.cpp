#include "manifold.h"

#include <algorithm>
#include <cmath>

#include "separable.h"

namespace lf {

std::vector<Buffer> manifold_assignment(const Image& depth, int layers) {
    const size_t n = depth.pixels();
    Buffer hits;
    hits.reserve(n);
    for (size_t i = 0; i < n; ++i)
        if (depth.plane(0)[i] > 0.0f) hits.push_back(std::log(depth.plane(0)[i]));
    std::vector<Buffer> a;
    bool any_miss = hits.size() < n;
    if (!hits.empty()) {
        std::sort(hits.begin(), hits.end());
        // Centres at quantiles; close centres merge (a flat scene needs one layer).
        Buffer centres;
        for (int k = 0; k < std::max(1, layers); ++k) {
            const float c = hits[std::min(hits.size() - 1, size_t((k + 0.5) / layers * hits.size()))];
            if (centres.empty() || c - centres.back() > 0.05f) centres.push_back(c);
        }
        const float spread = centres.size() > 1 ? (centres.back() - centres.front()) / float(centres.size() - 1) : 1.0f;
        const float inv2s2 = 1.0f / (2.0f * 0.5f * spread * 0.5f * spread);
        a.assign(centres.size(), Buffer(n, 0.0f));
        for (size_t i = 0; i < n; ++i) {
            const float d = depth.plane(0)[i];
            if (!(d > 0.0f)) continue;
            const float ld = std::log(d);
            float sum = 0;
            for (size_t k = 0; k < centres.size(); ++k) {
                const float t = ld - centres[k];
                a[k][i] = fast_exp_neg(-t * t * inv2s2);
                sum += a[k][i];
            }
            if (sum < 1e-30f) {  // beyond the outer centres: the nearest layer takes it
                const size_t k = ld < centres.front() ? 0 : centres.size() - 1;
                a[k][i] = 1.0f, sum = 1.0f;
            }
            for (auto& plane : a) plane[i] /= sum;
        }
    }
    if (any_miss) {
        Buffer miss(n, 0.0f);
        for (size_t i = 0; i < n; ++i) miss[i] = depth.plane(0)[i] > 0.0f ? 0.0f : 1.0f;
        a.push_back(std::move(miss));
    }
    return a;
}

void manifold(const Image& color, const FeatureStack& fs, const Image& depth, const ManifoldParams& p,
              Image& dst, const ProgressSink& progress) {
    const size_t n = color.pixels();
    if (depth.empty()) {  // no depth: one layer, the separable filter
        separable_bilateral(color, fs, p.filter, dst);
        return;
    }
    const auto a = manifold_assignment(depth, p.layers);
    Image out(color.width, color.height, color.channels);
    Buffer norm(n, 0.0f), mask_out;
    for (size_t k = 0; k < a.size(); ++k) {
        Image layer;
        separable_bilateral(color, fs, p.filter, layer, a[k].data(), &mask_out);
        for (size_t i = 0; i < n; ++i) {
            if (a[k][i] <= 0.0f || mask_out[i] <= 1e-20f) continue;
            for (int c = 0; c < color.channels; ++c) out.plane(c)[i] += a[k][i] * layer.plane(c)[i];
            norm[i] += a[k][i];
        }
        progress.report(double(k + 1) / a.size());
    }
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < color.channels; ++c)
            out.plane(c)[i] = norm[i] > 0.0f ? out.plane(c)[i] / norm[i] : color.plane(c)[i];
    dst = std::move(out);
}

}  // namespace lf
