#include "filters/manifold.h"

#include "core/parallel.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "filters/separable.h"

namespace lf {

std::vector<Buffer> manifold_assignment(const Image& depth, int slices) {
    return manifold_assignment(log_depth_plane(depth), depth.width, slices);
}

namespace {

// The log depth's range and count over the hits, per block of rows then over the blocks (min,
// max and counts: the same for any order).
struct DepthRange {
    float lo, hi;
    size_t hits;
};
DepthRange hit_range(const Buffer& ld, size_t block) {
    const size_t n = ld.size(), nb = (n + block - 1) / block;
    std::vector<float> lo_b(nb, 1e30f), hi_b(nb, -1e30f);
    std::vector<size_t> hits_b(nb, 0);
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        for (size_t i = k * block; i < std::min(n, (k + 1) * block); ++i) {
            const bool h = ld[i] != kMissLogDepth;
            lo_b[k] = h ? std::min(lo_b[k], ld[i]) : lo_b[k];
            hi_b[k] = h ? std::max(hi_b[k], ld[i]) : hi_b[k];
            hits_b[k] += h;
        }
    });
    DepthRange r{*std::min_element(lo_b.begin(), lo_b.end()), *std::max_element(hi_b.begin(), hi_b.end()), 0};
    for (size_t h : hits_b) r.hits += h;
    return r;
}

// The slices' centres: quantiles of the log depth of the hits, from a histogram (exact
// enough for centres that merge when closer than 0.05); per block, then added (counts: any
// order).
Buffer slice_centres(const Buffer& ld, size_t block, const DepthRange& r, int slices) {
    const size_t n = ld.size(), nb = (n + block - 1) / block;
    constexpr int kBins = 4096;
    const float bin = std::max(r.hi - r.lo, 1e-6f) / kBins;
    tbb::enumerable_thread_specific<std::vector<size_t>> local(std::vector<size_t>(kBins + 1, 0));
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        std::vector<size_t>& h = local.local();
        for (size_t i = k * block; i < std::min(n, (k + 1) * block); ++i)
            if (ld[i] != kMissLogDepth) ++h[size_t(std::clamp(int((ld[i] - r.lo) / bin), 0, kBins))];
    });
    std::vector<size_t> hist(kBins + 1, 0);
    for (const std::vector<size_t>& h : local)
        for (size_t b = 0; b <= size_t(kBins); ++b) hist[b] += h[b];
    Buffer centres;
    size_t cum = 0;
    int b = 0;
    for (int k = 0; k < std::max(1, slices); ++k) {
        const size_t target = size_t((k + 0.5) / std::max(1, slices) * double(r.hits));
        while (b < kBins && cum + hist[size_t(b)] <= target) cum += hist[size_t(b++)];
        const float c = std::min(r.hi, r.lo + (float(b) + 0.5f) * bin);
        if (centres.empty() || c - centres.back() > 0.05f) centres.push_back(c);
    }
    return centres;
}

// Pixel i's share of each slice (a[k][i]), from its log depth z: a Gaussian around each centre,
// normalised. Shares under 1e-3 are dropped, so that each slice covers only part of the image
// and the filter skips the rest.
LF_INLINE void assign_pixel(float z, const Buffer& centres, float inv2s2, std::vector<Buffer>& a, size_t i) {
    const size_t K = centres.size();
    float w[64];
    float sum = 0;
    for (size_t k = 0; k < K; ++k) {
        const float t = z - centres[k];
        w[k] = fast_exp_neg(-t * t * inv2s2);
        sum += w[k];
    }
    if (sum < 1e-30f) {  // beyond the outer centres: the nearest slice takes it
        const size_t nearest = z < centres.front() ? 0 : K - 1;
        for (size_t k = 0; k < K; ++k) a[k][i] = k == nearest ? 1.0f : 0.0f;
        return;
    }
    float kept = 0;
    for (size_t k = 0; k < K; ++k) {
        w[k] = w[k] < 1e-3f * sum ? 0.0f : w[k];
        kept += w[k];
    }
    for (size_t k = 0; k < K; ++k) a[k][i] = w[k] / kept;
}

}  // namespace

std::vector<Buffer> manifold_assignment(const Buffer& ld, int width, int slices) {
    const size_t n = ld.size(), W = size_t(std::max(1, width)), block = W * 16;
    auto hit = [&](size_t i) { return ld[i] != kMissLogDepth; };
    const DepthRange range = hit_range(ld, block);
    std::vector<Buffer> a;
    if (range.hits) {
        const Buffer centres = slice_centres(ld, block, range, slices);
        const float spread = centres.size() > 1 ? (centres.back() - centres.front()) / float(centres.size() - 1) : 1.0f;
        const float inv2s2 = 1.0f / (2.0f * 0.5f * spread * 0.5f * spread);
        for (size_t k = 0; k < centres.size(); ++k) a.emplace_back(n);  // every pixel is written below
        parallel_chunks(n, W, [&](size_t b0, size_t b1) {
            for (size_t i = b0; i < b1; ++i) {
                if (hit(i)) assign_pixel(ld[i], centres, inv2s2, a, i);
                else for (size_t k = 0; k < centres.size(); ++k) a[k][i] = 0.0f;  // a miss: the miss slice's
            }
        });
    }
    if (range.hits < n) {
        Buffer miss(n);
        parallel_chunks(n, W, [&](size_t b0, size_t b1) {
            for (size_t i = b0; i < b1; ++i) miss[i] = hit(i) ? 0.0f : 1.0f;
        });
        a.push_back(std::move(miss));
    }
    return a;
}

void manifold(const Image& color, const FeatureStack& fs, const ColourFeatures& lum, const Buffer& log_depth,
              const ManifoldParams& p, Image& dst, const ProgressSink& progress) {
    const size_t n = color.pixels();
    const int C = color.channels;
    if (log_depth.empty()) {  // no depth: one slice, the separable filter
        separable_bilateral(color, fs, lum, p.filter, dst);
        return;
    }
    const auto a = manifold_assignment(log_depth, color.width, p.slices);
    Image out = Image::zeros(color.width, color.height, C), norm = Image::zeros(color.width, color.height, stack_terms(color));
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
