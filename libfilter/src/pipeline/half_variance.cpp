#include "pipeline/half_variance.h"

#include <tbb/parallel_for.h>

#include <algorithm>

#include "core/parallel.h"
#include "pipeline/statistics.h"

namespace lf {

Buffer half_difference_luminance(const Term& t, const Image& light_diff, const PassImages& px) {
    Image d = Image::uninitialized(light_diff.width, light_diff.height, 3);
    term_illumination(t, light_diff, px, {d.plane(0), d.plane(1), d.plane(2)});
    return term_luminance(d, 0);  // non-finite: 0
}

Buffer half_variance(const Buffer& lum_diff, int width, int height, int radius) {
    // The luminance term tests a difference of two pixels, l_p - l_q, whose variance is
    // Var_p + Var_q, about twice a pixel's: the variance the filter is given.
    Buffer v(lum_diff.size());
    parallel_chunks(v.size(), size_t(width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) v[i] = 2.0f * lum_diff[i] * lum_diff[i];
    });
    return box_mean(v, width, height, radius);
}

}  // namespace lf
