#include "filters/bilateral.h"

#include "core/parallel.h"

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

// Row segments short enough that a segment's sums (and their compensation) stay in cache.
constexpr int kSegment = 256;

// One output row: the sums over the (2r+1)^2 window, tap by tap, each tap a loop over a
// segment of the row. The feature exponent of a tap is computed once for all the terms of the
// stack (two, where some terms leave the albedo planes out: split_albedo). `scratch`:
// kSegment * (2 (C + L) + 4) floats.
template <int N>
LF_INLINE void bilateral_row(const Image& color, const FeatureStack& fs, const ColourFeatures& lum, int r,
                   float inv2sd2, int y, Image& out, float* scratch) {
    const int W = color.width, H = color.height, C = color.channels, L = stack_terms(color);
    const bool per_layer = !lum.empty(), split = fs.splits_albedo();
    const size_t S = kSegment;
    for (int xs = 0; xs < W; xs += kSegment) {
        const int xe = std::min(W, xs + kSegment);
        // Compensated (Kahan) sums: a (2r+1)^2 window of floats loses ~1e-5 relative to
        // rounding at large radii (test_filters: CompensatedSumsMatchDouble); comp holds the
        // lost parts. acc: L weight sums, then C colour sums; all indexed by x - xs.
        float* acc = scratch;
        float* comp = scratch + S * size_t(C + L);
        float* ep = scratch + 2 * S * size_t(C + L);
        float* w_plain = ep + S;
        float* ep_full = ep + 2 * S;  // the terms with the albedo term
        float* w_full = ep + 3 * S;
        std::fill(scratch, scratch + 2 * S * size_t(C + L), 0.0f);
        for (int dy = -r; dy <= r; ++dy) {
            const int yy = y + dy;
            if (yy < 0 || yy >= H) continue;
            const size_t ri = size_t(y) * W, rj = size_t(yy) * W;
            for (int dx = -r; dx <= r; ++dx) {
                const float spatial = float(dx * dx + dy * dy) * inv2sd2;
                const int x0 = std::max(xs, -dx), x1 = std::min(xe, W - dx);
                if (x0 >= x1) continue;
                // Exponent of the weight for every x of the segment, feature by feature.
                for (int x = x0; x < x1; ++x) ep[x - xs] = spatial;
                split_albedo<N>(ep + (x0 - xs), ep_full + (x0 - xs), fs, split, ri + size_t(x0), rj + size_t(x0), dx, 0,
                                x1 - x0);
                if (!per_layer)
                    for (int x = x0; x < x1; ++x) w_plain[x - xs] = fast_exp_neg(-ep[x - xs]);
                if (!per_layer && split)
                    for (int x = x0; x < x1; ++x) w_full[x - xs] = fast_exp_neg(-ep_full[x - xs]);
                for (int k = 0; k < L; ++k) {
                    const bool full = split && !fs.term_without_albedo(size_t(k));
                    float* const w = full ? w_full : w_plain;
                    const float* const ek = full ? ep_full : ep;
                    if (per_layer) {
                        const float* li = lum.planes[size_t(k)].data() + ri;
                        const float* lj = lum.planes[size_t(k)].data() + rj;
                        const float* si = lum.scale_of(size_t(k));  // the centre's, or none (1)
                        for (int x = x0; x < x1; ++x) {
                            const float t = si ? (li[x] - lj[x + dx]) * si[ri + size_t(x)] : li[x] - lj[x + dx];
                            w[x - xs] = fast_exp_neg(-(ek[x - xs] + t * t));
                        }
                    }
                    float* a = acc + S * size_t(k);
                    float* kc = comp + S * size_t(k);
                    for (int x = x0; x < x1; ++x) compensated_add(a[x - xs], kc[x - xs], w[x - xs]);
                    for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) {
                        const float* src = color.row(c, yy);
                        a = acc + S * size_t(L + c);
                        kc = comp + S * size_t(L + c);
                        for (int x = x0; x < x1; ++x) compensated_add(a[x - xs], kc[x - xs], w[x - xs] * src[x + dx]);
                    }
                }
            }
        }
        for (int c = 0; c < C; ++c) {
            const float* a = acc + S * size_t(L + c);
            const float* wsum = acc + S * size_t(c / 3);
            float* o = out.row(c, y);
            for (int x = xs; x < xe; ++x) o[x] = a[x - xs] / wsum[x - xs];
        }
    }
}

}  // namespace

void bilateral(const Image& color, const FeatureStack& fs, const ColourFeatures& lum,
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
            Buffer scratch(size_t(kSegment) * size_t(2 * (C + stack_terms(color)) + 4));
            for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
                for (int y = rg.begin(); y < rg.end(); ++y)
                    bilateral_row<decltype(lanes)::value>(color, fs, lum, r, inv2sd2, y, out, scratch.data());
            });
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
