#include "separable.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

namespace lf {
namespace {

// One row of a 1-D pass along x (horizontal) or y, over channels [0, C) and the weight channel
// C. in: C+1 planes (colour * mask, mask); out: the same, summed with the weights of the pass.
LF_ROW_KERNEL
void pass_row(const std::vector<const float*>& in, std::vector<float*>& out, int C, int W, int H,
              const FeatureStack& fs, int r, float inv2sd2, bool horizontal, bool normalise, int y,
              float* e, float* acc) {
    std::fill(acc, acc + size_t(W) * (C + 2), 0.0f);
    float* wsum = acc + size_t(W) * (C + 1);
    for (int d = -r; d <= r; ++d) {
        const int dx = horizontal ? d : 0, yy = horizontal ? y : y + d;
        if (yy < 0 || yy >= H) continue;
        const int x0 = std::max(0, -dx), x1 = std::min(W, W - dx);
        const float spatial = float(d * d) * inv2sd2;
        for (int x = x0; x < x1; ++x) e[x] = spatial;
        add_feature_distances(e, fs, size_t(y) * W, size_t(yy) * W, dx, x0, x1);
        for (int x = x0; x < x1; ++x) e[x] = fast_exp_neg(-e[x]);
        for (int x = x0; x < x1; ++x) wsum[x] += e[x];
        for (int c = 0; c <= C; ++c) {
            const float* src = in[c] + size_t(yy) * W;
            float* a = acc + size_t(W) * c;
            for (int x = x0; x < x1; ++x) a[x] += e[x] * src[x + dx];
        }
    }
    for (int c = 0; c <= C; ++c) {
        const float* a = acc + size_t(W) * c;
        float* o = out[c] + size_t(y) * W;
        if (normalise && c < C) {
            const float* m = acc + size_t(W) * C;
            for (int x = 0; x < W; ++x) o[x] = m[x] > 1e-30f ? a[x] / m[x] : 0.0f;
        } else {
            // Keep sums relative to the pass's weight so that values stay in range.
            for (int x = 0; x < W; ++x) o[x] = a[x] / wsum[x];
        }
    }
}

void pass(const std::vector<const float*>& in, std::vector<float*>& out, int C, int W, int H,
          const FeatureStack& fs, int r, float inv2sd2, bool horizontal, bool normalise) {
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        Buffer e(static_cast<size_t>(W)), acc(size_t(W) * (C + 2));
        for (int y = rg.begin(); y < rg.end(); ++y)
            pass_row(in, out, C, W, H, fs, r, inv2sd2, horizontal, normalise, y, e.data(), acc.data());
    });
}

}  // namespace

void separable_bilateral(const Image& color, const FeatureStack& fs, const BilateralParams& p, Image& dst,
                         const float* mask, Buffer* mask_out) {
    const int W = color.width, H = color.height, C = color.channels;
    const int r = std::max(0, p.radius);
    const float sd = p.sigma_spatial > 0 ? p.sigma_spatial : std::max(0.5f, 0.5f * float(r));
    const float inv2sd2 = 1.0f / (2.0f * sd * sd);
    const size_t n = color.pixels();
    // Planes: colour * mask, then the mask (all ones without one).
    Image a(W, H, C + 1), b(W, H, C + 1);
    for (int c = 0; c < C; ++c)
        for (size_t i = 0; i < n; ++i) a.plane(c)[i] = color.plane(c)[i] * (mask ? mask[i] : 1.0f);
    for (size_t i = 0; i < n; ++i) a.plane(C)[i] = mask ? mask[i] : 1.0f;
    std::vector<const float*> in(C + 1), in2(C + 1);
    std::vector<float*> out(C + 1), out2(C + 1);
    for (int c = 0; c <= C; ++c) in[c] = a.plane(c), out[c] = b.plane(c);
    pass(in, out, C, W, H, fs, r, inv2sd2, true, false);
    for (int c = 0; c <= C; ++c) in2[c] = b.plane(c), out2[c] = a.plane(c);
    pass(in2, out2, C, W, H, fs, r, inv2sd2, false, true);
    dst = Image(W, H, C);
    std::copy(a.data.begin(), a.data.begin() + long(dst.data.size()), dst.data.begin());
    if (mask_out) mask_out->assign(a.plane(C), a.plane(C) + n);
}

}  // namespace lf
