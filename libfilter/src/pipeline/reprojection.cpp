#include "pipeline/reprojection.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <utility>

namespace lf {
namespace {

// The four taps of a bilinear fetch at (x, y), and their weights.
struct Bilinear {
    size_t i00, i10, i01, i11;
    float w00, w10, w01, w11;
    template <class P>
    float at(const P* p) const {
        return w00 * p[i00] + w10 * p[i10] + w01 * p[i01] + w11 * p[i11];
    }
};

// The taps at (x, y), or false where any tap with weight lies outside the W x H image (a
// position exactly on the last row or column has weightless taps beyond it).
bool taps(float x, float y, int W, int H, Bilinear& b) {
    if (!(x >= 0.0f && y >= 0.0f && x <= float(W - 1) && y <= float(H - 1))) return false;
    const int x0 = int(x), y0 = int(y);
    const int x1 = x0 + 1 < W ? x0 + 1 : x0, y1 = y0 + 1 < H ? y0 + 1 : y0;
    const float ax = x - float(x0), ay = y - float(y0);
    b = {size_t(y0) * W + x0, size_t(y0) * W + x1, size_t(y1) * W + x0, size_t(y1) * W + x1,
         (1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
    return true;
}

// Whether the neighbour's guides at the taps describe this pixel's surface.
bool same_surface(const Guides& here, const Guides& there, size_t i, const Bilinear& b, const ReprojectionTests& t) {
    if (!here.depth.empty() && !there.depth.empty()) {
        const float d = here.depth.plane(0)[i];
        const float* dp = there.depth.plane(0);
        // Every tap that weighs on the same side of a miss as this pixel, and their depth near its.
        const std::pair<size_t, float> taps[] = {{b.i00, b.w00}, {b.i10, b.w10}, {b.i01, b.w01}, {b.i11, b.w11}};
        for (const auto& [k, w] : taps)
            if (w > 0.0f && (dp[k] == 0.0f) != (d == 0.0f)) return false;
        if (d != 0.0f && std::abs(b.at(dp) - d) > t.depth_relative * d) return false;
    }
    if (!here.normal.empty() && !there.normal.empty()) {
        float dot = 0, len_here = 0, len_there = 0;
        for (int c = 0; c < 3; ++c) {
            const float a = here.normal.plane(c)[i], n = b.at(there.normal.plane(c));
            dot += a * n, len_here += a * a, len_there += n * n;
        }
        if (len_here > 0 && len_there > 0 && dot < t.normal_cos * std::sqrt(len_here * len_there)) return false;
        if ((len_here > 0) != (len_there > 0)) return false;
    }
    if (!here.albedo.empty() && !there.albedo.empty())
        for (int c = 0; c < 3; ++c)
            if (std::abs(b.at(there.albedo.plane(c)) - here.albedo.plane(c)[i]) > t.albedo) return false;
    return true;
}

}  // namespace

Reprojected reproject(const Image& there, const Image& vector, Towards towards, const Guides& here,
                      const Guides& there_guides, const ReprojectionTests& tests) {
    const int W = there.width, H = there.height;
    Reprojected out;
    out.planes = Image(W, H, there.channels);
    out.valid.assign(size_t(W) * H, 0);
    std::vector<ReprojectionCounts> rows(static_cast<size_t>(H));
    tbb::parallel_for(0, H, [&](int y) {
        ReprojectionCounts& n = rows[size_t(y)];
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            const float v[4] = {vector.plane(0)[i], vector.plane(1)[i], vector.plane(2)[i], vector.plane(3)[i]};
            const float* m = towards == Towards::Previous ? v : v + 2;
            if (!std::isfinite(m[0]) || !std::isfinite(m[1]) || std::abs(m[0]) > tests.max_motion ||
                std::abs(m[1]) > tests.max_motion) {
                ++n.nonfinite;
                continue;
            }
            float px, py;
            position_in(towards, v, x, y, px, py);
            Bilinear b;
            if (!taps(px, py, W, H, b)) {
                ++n.outside;
                continue;
            }
            if (!same_surface(here, there_guides, i, b, tests)) {
                ++n.disagree;
                continue;
            }
            for (int c = 0; c < there.channels; ++c) out.planes.plane(c)[i] = b.at(there.plane(c));
            out.valid[i] = 1;
            ++n.kept;
        }
    });
    for (const ReprojectionCounts& r : rows) {  // in row order
        out.counts.kept += r.kept, out.counts.nonfinite += r.nonfinite;
        out.counts.outside += r.outside, out.counts.disagree += r.disagree;
    }
    return out;
}

}  // namespace lf
