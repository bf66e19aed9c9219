#include "bilateral.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace lf {

namespace {

// Kahan step: a += v, with the lost low part kept in k.
inline void compensated_add(float& a, float& k, float v) {
    const float y = v - k;
    const float t = a + y;
    k = (t - a) - y;
    a = t;
}

// One output row: the sums over the (2r+1)^2 window, tap by tap, each tap a loop over the row.
// The feature exponent of a tap is computed once for all the layers of the stack.
LF_ROW_KERNEL
void bilateral_row(const Image& color, const FeatureStack& fs, const std::vector<Buffer>& lum, int r,
                   float inv2sd2, int y, Image& out) {
    const int W = color.width, H = color.height, C = color.channels, L = stack_layers(color);
    const bool per_layer = !lum.empty();
    // Compensated (Kahan) sums: a (2r+1)^2 window of floats loses ~1e-5 relative to rounding
    // at large radii (test_filters: CompensatedSumsMatchDouble); comp holds the lost parts.
    // acc: L weight sums, then C colour sums.
    Buffer acc(size_t(W) * (C + L), 0.0f), comp(size_t(W) * (C + L), 0.0f);
    Buffer e(static_cast<size_t>(W)), wbuf(static_cast<size_t>(W));
    float* ep = e.data();
    float* w = wbuf.data();
    for (int dy = -r; dy <= r; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= H) continue;
        const size_t ri = size_t(y) * W, rj = size_t(yy) * W;
        for (int dx = -r; dx <= r; ++dx) {
            const float spatial = float(dx * dx + dy * dy) * inv2sd2;
            const int x0 = std::max(0, -dx), x1 = std::min(W, W - dx);
            if (x0 >= x1) continue;
            // Exponent of the weight for every x of the row, feature by feature.
            for (int x = x0; x < x1; ++x) ep[x] = spatial;
            add_feature_distances(ep, fs, ri, rj, dx, x0, x1);
            if (!per_layer)
                for (int x = x0; x < x1; ++x) w[x] = fast_exp_neg(-ep[x]);
            for (int k = 0; k < L; ++k) {
                if (per_layer) {
                    const float* li = lum[size_t(k)].data() + ri;
                    const float* lj = lum[size_t(k)].data() + rj;
                    for (int x = x0; x < x1; ++x) {
                        const float t = li[x] - lj[x + dx];
                        w[x] = fast_exp_neg(-(ep[x] + t * t));
                    }
                }
                float* a = acc.data() + size_t(W) * k;
                float* kc = comp.data() + size_t(W) * k;
                for (int x = x0; x < x1; ++x) compensated_add(a[x], kc[x], w[x]);
                for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) {
                    const float* src = color.row(c, yy);
                    a = acc.data() + size_t(W) * (L + c);
                    kc = comp.data() + size_t(W) * (L + c);
                    for (int x = x0; x < x1; ++x) compensated_add(a[x], kc[x], w[x] * src[x + dx]);
                }
            }
        }
    }
    for (int c = 0; c < C; ++c) {
        const float* a = acc.data() + size_t(W) * (L + c);
        const float* wsum = acc.data() + size_t(W) * (c / 3);
        float* o = out.row(c, y);
        for (int x = 0; x < W; ++x) o[x] = a[x] / wsum[x];
    }
}

}  // namespace

void bilateral(const Image& color, const FeatureStack& fs, const std::vector<Buffer>& lum,
               const BilateralParams& p, Image& dst, const ProgressSink& progress) {
    const int W = color.width, H = color.height, C = color.channels;
    const int r = std::max(0, p.radius);
    const float sd = p.sigma_spatial > 0 ? p.sigma_spatial : std::max(0.5f, 0.5f * float(r));
    const float inv2sd2 = 1.0f / (2.0f * sd * sd);
    Image out = Image::uninitialized(W, H, C);

    // Bands of rows between progress reports; the rows of a band run in parallel.
    const int band = std::max(16, H / 32);
    for (int y0 = 0; y0 < H; y0 += band) {
        const int y1 = std::min(H, y0 + band);
        tbb::parallel_for(tbb::blocked_range<int>(y0, y1), [&](const tbb::blocked_range<int>& rg) {
            for (int y = rg.begin(); y < rg.end(); ++y) bilateral_row(color, fs, lum, r, inv2sd2, y, out);
        });
        progress.report(double(y1) / H);
    }
    dst = std::move(out);
}

void bilateral(const Image& color, const Guides& guides, const BilateralParams& params, Image& dst,
               const ProgressSink& progress) {
    bilateral(color, make_guide_features(guides, params.sigmas, color.width, color.height),
              color_features(color, params.sigmas.color), params, dst, progress);
}

Image bilateral(const Image& color, const Guides& guides, const BilateralParams& params,
                const ProgressSink& progress) {
    Image out;
    bilateral(color, guides, params, out, progress);
    return out;
}

}  // namespace lf
