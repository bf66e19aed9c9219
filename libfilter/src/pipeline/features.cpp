#include "pipeline/features.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "core/parallel.h"
#include "simd/fast_math.h"

namespace lf {

FeatureStack make_guide_features(const Guides& g, const FeatureSigmas& s, int width, int height,
                                 const Buffer* log_depth) {
    FeatureStack fs;
    fs.width = width;
    fs.height = height;
    const size_t n = size_t(width) * height;
    const float k = 1.0f / std::sqrt(2.0f);
    auto add_scaled = [&](const Image& im, int c, float sigma) {
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / sigma;
        const float* src = im.plane(c);
        float* dst = p->data();
        parallel_chunks(n, size_t(width), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) dst[i] = src[i] * scale;
        });
        fs.planes.push_back(std::move(p));
    };
    if (s.albedo > 0 && !g.albedo.empty()) {  // prefiltered and scaled in one pass
        float* planes[3];
        for (int c = 0; c < 3; ++c) {
            auto p = std::make_shared<Buffer>(n);
            planes[c] = p->data();
            fs.planes.push_back(std::move(p));
        }
        prefilter_albedo_into(g, planes, k / s.albedo);
    }
    fs.albedo_planes = fs.planes.size();
    if (s.normal > 0 && !g.normal.empty())
        for (int c = 0; c < 3; ++c) add_scaled(g.normal, c, s.normal);
    if (s.depth > 0 && !g.depth.empty()) {
        // log depth: differences are relative; misses stay at kMissLogDepth, unscaled.
        const Buffer own = log_depth ? Buffer() : log_depth_plane(g.depth);
        const Buffer& ld = log_depth ? *log_depth : own;
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / s.depth;
        float* dst = p->data();
        parallel_chunks(n, size_t(width), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) dst[i] = ld[i] == kMissLogDepth ? kMissLogDepth : ld[i] * scale;
        });
        fs.planes.push_back(std::move(p));
    }
    return fs;
}

namespace {
// A pixel's bandwidth is at most this factor wider or narrower than the term's: wider still
// blurred the light across the textured sample's edges (docs/halves.md).
constexpr float kColourNoiseRatio = 2.0f;

// Each pixel's relative noise r_i into the scale 1 / (sigma_color max(noise q_i,
// kMinColorNoise)), q_i = r_i / median r within [1 / kColourNoiseRatio, kColourNoiseRatio]:
// the per-pixel figures share the bandwidth out between pixels, the term's robust noise
// figure keeps its level. (A pixel's variance is a mean of squares, which the rare bright
// samples of a path-traced pixel dominate; the noise figure is a median, which they do not:
// over the median, the two measure the same typical pixel.)
void pixel_bandwidths(Buffer& r, float sigma_color, float noise) {
    std::vector<float> lit;  // every 7th pixel's (a median needs a number of samples, not all)
    lit.reserve(r.size() / 7 + 1);
    for (size_t i = 0; i < r.size(); i += 7)
        if (r[i] > 0.0f) lit.push_back(r[i]);
    const float median = lit.empty() ? 0.0f : kth_smallest(lit, lit.size() / 2);
    const float inv_median = median > 0.0f ? 1.0f / median : 0.0f, most = kColourNoiseRatio;
    parallel_chunks(r.size(), size_t(4096), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
            const float q = median > 0.0f ? std::clamp(r[i] * inv_median, 1.0f / most, most) : 1.0f;
            r[i] = 1.0f / (sigma_color * std::max(q * noise, float(kMinColorNoise)));
        }
    });
}
}  // namespace

ColourFeatures color_features(const Image& stack, float sigma_color, const std::vector<float>& noise,
                              const std::vector<const float*>& variances) {
    ColourFeatures cf;
    if (sigma_color <= 0) return cf;
    const int W = stack.width, H = stack.height, L = stack_terms(stack);
    cf.scale.resize(size_t(L));
    for (int k = 0; k < L; ++k) {
        const float* var = size_t(k) < variances.size() ? variances[size_t(k)] : nullptr;
        const float rel = size_t(k) < noise.size() ? noise[size_t(k)] : 1.0f;
        // Without a variance the bandwidth is folded into the plane; with one, the plane is
        // the log itself and the scale is 1 / (sqrt 2 bandwidth_i).
        const float scale = var ? 1.0f / std::sqrt(2.0f) : 1.0f / (std::sqrt(2.0f) * (sigma_color * std::max(rel, float(kMinColorNoise))));
        Buffer lum = term_luminance(stack, k);
        const float offset = float(std::max(0.01 * mean_abs(lum), 1e-30));
        parallel_chunks(lum.size(), size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) lum[i] = std::max(lum[i], 0.0f);
        });
        Buffer p(lum.size()), s(var ? lum.size() : 0);
        tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
            std::vector<float> col(size_t(W) + 2), box(static_cast<size_t>(W));
            for (int y = rg.begin(); y < rg.end(); ++y) {
                // Column sums of the rows inside the image, then the row sums of those: a 3x3
                // box over the pixels inside, divided by their count.
                const float* mid = lum.data() + size_t(y) * W;
                const float* up = y > 0 ? mid - W : nullptr;
                const float* dn = y < H - 1 ? mid + W : nullptr;
                const float rows = float(1 + (y > 0) + (y < H - 1));
                float* c = col.data() + 1;
                for (int x = 0; x < W; ++x) c[x] = mid[x] + (up ? up[x] : 0.0f) + (dn ? dn[x] : 0.0f);
                c[-1] = c[W] = 0.0f;
                for (int x = 0; x < W; ++x) box[size_t(x)] = (c[x - 1] + c[x] + c[x + 1]) / (rows * 3.0f);
                box[0] *= W > 1 ? 1.5f : 3.0f;  // the end columns have fewer neighbours
                if (W > 1) box[size_t(W) - 1] *= 1.5f;
                float* o = p.data() + size_t(y) * W;
                for (int x = 0; x < W; ++x) o[x] = fast_log(box[size_t(x)] + offset) * scale;
                if (!var) continue;
                // The pixel's relative noise: the a-trous variance is twice a pixel's (it
                // tests a difference of two), over the box mean it is compared at.
                const float* v = var + size_t(y) * W;
                float* so = s.data() + size_t(y) * W;
                for (int x = 0; x < W; ++x) so[x] = std::sqrt(v[x] > 0.0f ? 0.5f * v[x] : 0.0f) / (box[size_t(x)] + offset);  // NaN: 0
            }
        });
        if (var) pixel_bandwidths(s, sigma_color, rel);
        cf.planes.push_back(std::move(p));
        cf.scale[size_t(k)] = std::move(s);
    }
    return cf;
}

}  // namespace lf
