#include "pipeline/half_variance.h"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "core/parallel.h"
#include "pipeline/statistics.h"

namespace lf {
namespace {

// The mean of v over a (2r+1)^2 box, clamped at the image's borders: a running sum along the
// rows, then along the columns.
Buffer box_mean(const Buffer& v, int W, int H, int r) {
    Buffer rows(v.size()), out(v.size());
    tbb::parallel_for(0, H, [&](int y) {
        const float* in = v.data() + size_t(y) * W;
        float* o = rows.data() + size_t(y) * W;
        for (int x = 0; x < W; ++x) {
            const int x0 = std::max(0, x - r), x1 = std::min(W - 1, x + r);
            double s = 0.0;
            for (int i = x0; i <= x1; ++i) s += in[i];
            o[x] = float(s / (x1 - x0 + 1));
        }
    });
    tbb::parallel_for(0, H, [&](int y) {
        const int y0 = std::max(0, y - r), y1 = std::min(H - 1, y + r);
        float* o = out.data() + size_t(y) * W;
        std::fill(o, o + W, 0.0f);
        for (int j = y0; j <= y1; ++j) {
            const float* in = rows.data() + size_t(j) * W;
            for (int x = 0; x < W; ++x) o[x] += in[x];
        }
        const float inv = 1.0f / float(y1 - y0 + 1);
        for (int x = 0; x < W; ++x) o[x] *= inv;
    });
    return out;
}

}  // namespace

Buffer half_difference_luminance(const Term& t, const Image& light_diff, const PassImages& px) {
    Image d = Image::uninitialized(light_diff.width, light_diff.height, 3);
    term_illumination(t, light_diff, px, {d.plane(0), d.plane(1), d.plane(2)});
    return term_luminance(d, 0);  // non-finite: 0
}

Buffer half_variance(const Buffer& lum_diff, int width, int height) {
    // The luminance term tests a difference of two pixels, l_p - l_q, whose variance is
    // Var_p + Var_q, about twice a pixel's: the variance the filter is given.
    Buffer v(lum_diff.size());
    parallel_chunks(v.size(), size_t(width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) v[i] = 2.0f * lum_diff[i] * lum_diff[i];
    });
    return box_mean(v, width, height, kHalfVarianceRadius);
}

}  // namespace lf
