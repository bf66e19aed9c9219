#include "pipeline/reprojection.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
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

// Whether value v lies in [lo - tol, hi + tol].
bool within(float v, float lo, float hi, float tol) { return v >= lo - tol && v <= hi + tol; }

// Whether the neighbour's guides at the taps describe this pixel's surface.
bool same_surface(const Guides& here, const GuideBounds& bounds, const Guides& there, size_t i, const Bilinear& b,
                  const ReprojectionTests& t) {
    if (!here.depth.empty() && !there.depth.empty()) {
        const float d = here.depth.plane(0)[i];
        const float* dp = there.depth.plane(0);
        // Every tap that weighs on the same side of a miss as this pixel, and their depth near its.
        const std::pair<size_t, float> taps[] = {{b.i00, b.w00}, {b.i10, b.w10}, {b.i01, b.w01}, {b.i11, b.w11}};
        for (const auto& [k, w] : taps)
            if (w > 0.0f && (dp[k] == 0.0f) != (d == 0.0f)) return false;
        const float lo = bounds.lo.depth.plane(0)[i], hi = bounds.hi.depth.plane(0)[i], there_d = b.at(dp);
        if (d != 0.0f && !(there_d >= lo * (1 - t.depth_relative) && there_d <= hi * (1 + t.depth_relative))) return false;
    }
    if (!here.normal.empty() && !there.normal.empty()) {
        float dot = 0, len_here = 0, len_there = 0, n[3];
        bool in_range = true;
        for (int c = 0; c < 3; ++c) {
            const float a = here.normal.plane(c)[i];
            n[c] = b.at(there.normal.plane(c));
            dot += a * n[c], len_here += a * a, len_there += n[c] * n[c];
            in_range = in_range && within(n[c], bounds.lo.normal.plane(c)[i], bounds.hi.normal.plane(c)[i], t.normal);
        }
        if ((len_here > 0) != (len_there > 0)) return false;
        if (len_here > 0 && len_there > 0 && dot < t.normal_cos * std::sqrt(len_here * len_there) && !in_range) return false;
    }
    if (!here.albedo.empty() && !there.albedo.empty())
        for (int c = 0; c < 3; ++c)
            if (!within(b.at(there.albedo.plane(c)), bounds.lo.albedo.plane(c)[i], bounds.hi.albedo.plane(c)[i], t.albedo))
                return false;
    return true;
}

// The least and greatest of plane `p` over each pixel's (2r+1)^2 neighbourhood, rows then
// columns, tap by tap across a whole row; `skip_zero` leaves zeros out (misses of a depth
// plane) where anything else is there.
void plane_bounds(const float* p, int W, int H, int r, bool skip_zero, float* lo, float* hi) {
    const float inf = std::numeric_limits<float>::infinity();
    Buffer row_lo(size_t(W) * H), row_hi(size_t(W) * H);
    tbb::parallel_for(0, H, [&](int y) {
        const float* in = p + size_t(y) * W;
        float* a = row_lo.data() + size_t(y) * W;
        float* z = row_hi.data() + size_t(y) * W;
        std::fill(a, a + W, inf), std::fill(z, z + W, -inf);
        for (int k = -r; k <= r; ++k)
            for (int x = std::max(0, -k); x < std::min(W, W - k); ++x) {
                const float v = in[x + k];
                const bool skip = skip_zero && v == 0.0f;
                a[x] = std::min(a[x], skip ? inf : v), z[x] = std::max(z[x], skip ? -inf : v);
            }
    });
    tbb::parallel_for(0, H, [&](int y) {
        float* a = lo + size_t(y) * W;
        float* z = hi + size_t(y) * W;
        std::fill(a, a + W, inf), std::fill(z, z + W, -inf);
        for (int k = std::max(0, y - r); k <= std::min(H - 1, y + r); ++k) {
            const float* ra = row_lo.data() + size_t(k) * W;
            const float* rz = row_hi.data() + size_t(k) * W;
            for (int x = 0; x < W; ++x) a[x] = std::min(a[x], ra[x]), z[x] = std::max(z[x], rz[x]);
        }
        for (int x = 0; x < W; ++x) a[x] = a[x] == inf ? 0.0f : a[x], z[x] = z[x] == -inf ? 0.0f : z[x];
    });
}

// The bounds of one guide image.
void image_bounds(const Image& g, int r, bool skip_zero, Image& lo, Image& hi) {
    if (g.empty()) return;
    lo = Image::uninitialized(g.width, g.height, g.channels);
    hi = Image::uninitialized(g.width, g.height, g.channels);
    for (int c = 0; c < g.channels; ++c) plane_bounds(g.plane(c), g.width, g.height, r, skip_zero, lo.plane(c), hi.plane(c));
}

// Whether vector value pair m is a motion: finite, and no longer than max_motion.
bool is_motion(const float* m, const ReprojectionTests& t) {
    return std::isfinite(m[0]) && std::isfinite(m[1]) && std::abs(m[0]) <= t.max_motion && std::abs(m[1]) <= t.max_motion;
}

// The Vector pass values of `v` at pixel i.
void vector_at(const Image& v, size_t i, float out[4]) {
    for (int c = 0; c < 4; ++c) out[c] = v.plane(c)[i];
}

}  // namespace

GuideBounds guide_bounds(const Guides& g, int radius) {
    GuideBounds b;
    image_bounds(g.albedo, radius, false, b.lo.albedo, b.hi.albedo);
    image_bounds(g.normal, radius, false, b.lo.normal, b.hi.normal);
    image_bounds(g.depth, radius, true, b.lo.depth, b.hi.depth);
    return b;
}

Reprojected reproject(const std::vector<const Image*>& there, const std::vector<const Image*>& chain, Towards towards,
                      const Guides& here, const GuideBounds& bounds, const Guides& there_guides,
                      const ReprojectionTests& tests) {
    const int W = there.front()->width, H = there.front()->height;
    std::vector<const float*> in;  // every plane fetched, in order
    for (const Image* im : there)
        for (int c = 0; c < im->channels; ++c) in.push_back(im->plane(c));
    Reprojected out;
    out.planes = Image::uninitialized(W, H, int(in.size()));
    out.valid.assign(size_t(W) * H, 0);
    std::vector<ReprojectionCounts> rows(static_cast<size_t>(H));
    const int m0 = towards == Towards::Previous ? 0 : 2;  // the half of each vector that points there
    tbb::parallel_for(0, H, [&](int y) {
        ReprojectionCounts& n = rows[size_t(y)];
        std::vector<Bilinear> row(static_cast<size_t>(W));  // each pixel's taps; the planes are fetched after, plane by plane
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            float px = float(x), py = float(y);
            bool motion = true, inside = true;
            for (size_t step = 0; step < chain.size() && motion && inside; ++step) {
                const long ix = std::lround(px), iy = std::lround(py);
                float v[4];
                vector_at(*chain[step], step == 0 ? i : size_t(iy) * W + size_t(ix), v);
                motion = is_motion(v + m0, tests);
                if (motion) position_in(towards, v, px, py, px, py);
                inside = px >= 0.0f && py >= 0.0f && px <= float(W - 1) && py <= float(H - 1);
            }
            Bilinear b;
            if (!motion) {
                ++n.nonfinite;
            } else if (!taps(px, py, W, H, b)) {
                ++n.outside;
            } else if (!same_surface(here, bounds, there_guides, i, b, tests)) {
                ++n.disagree;
            } else {
                row[size_t(x)] = b;
                out.valid[i] = 1;
                ++n.kept;
            }
        }
        const size_t r0 = size_t(y) * W;
        for (size_t c = 0; c < in.size(); ++c) {
            float* o = out.planes.plane(int(c)) + r0;
            for (int x = 0; x < W; ++x) o[x] = out.valid[r0 + size_t(x)] ? row[size_t(x)].at(in[c]) : 0.0f;
        }
    });
    for (const ReprojectionCounts& r : rows) {  // in row order
        out.counts.kept += r.kept, out.counts.nonfinite += r.nonfinite;
        out.counts.outside += r.outside, out.counts.disagree += r.disagree;
    }
    return out;
}

Reprojected reproject(const Image& there, const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                      const Guides& there_guides, const ReprojectionTests& tests) {
    return reproject({&there}, chain, towards, here, guide_bounds(here, tests.neighbourhood), there_guides, tests);
}

Reprojected reproject(const Image& there, const Image& vector, Towards towards, const Guides& here,
                      const Guides& there_guides, const ReprojectionTests& tests) {
    return reproject(there, std::vector<const Image*>{&vector}, towards, here, there_guides, tests);
}

}  // namespace lf
