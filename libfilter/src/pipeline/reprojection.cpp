#include "pipeline/reprojection.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "simd/dispatch.h"
#include "simd/vec.h"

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

// The 4x4 taps of a Catmull-Rom fetch at (x, y) (rows and columns clamped to the image), for a
// history fetched frame after frame: a bilinear fetch blurs it a little more each time.
struct CatmullRom {
    size_t row[4], col[4];
    float wy[4], wx[4];
    bool inside;  // all 16 taps in the image: rows row[0] + j W, columns col[0] + i

    // The fetch, clamped to the range of its 16 taps: the kernel's negative lobes would ring
    // past an edge (and could make light negative). Column sums first, then across them, in
    // the same order on both paths.
    float at(const float* p, size_t W) const {
        float s[4], lo, hi;
        if (inside) {  // the four rows' taps as vectors of 4
            using V = Vf<4>;
            const float* q = p + row[0] + col[0];
            const V r0 = vload<4>(q), r1 = vload<4>(q + W), r2 = vload<4>(q + 2 * W), r3 = vload<4>(q + 3 * W);
            const V sum = r0 * wy[0] + r1 * wy[1] + r2 * wy[2] + r3 * wy[3];
            const V mn0 = r0 < r1 ? r0 : r1, mn1 = r2 < r3 ? r2 : r3, mn = mn0 < mn1 ? mn0 : mn1;
            const V mx0 = r0 > r1 ? r0 : r1, mx1 = r2 > r3 ? r2 : r3, mx = mx0 > mx1 ? mx0 : mx1;
            vstore(s, sum);
            lo = std::min(std::min(mn[0], mn[1]), std::min(mn[2], mn[3]));
            hi = std::max(std::max(mx[0], mx[1]), std::max(mx[2], mx[3]));
        } else {
            lo = hi = p[row[0] + col[0]];
            for (int i = 0; i < 4; ++i) {
                const float t0 = p[row[0] + col[i]], t1 = p[row[1] + col[i]], t2 = p[row[2] + col[i]], t3 = p[row[3] + col[i]];
                s[i] = t0 * wy[0] + t1 * wy[1] + t2 * wy[2] + t3 * wy[3];
                lo = std::min(lo, std::min(std::min(t0, t1), std::min(t2, t3)));
                hi = std::max(hi, std::max(std::max(t0, t1), std::max(t2, t3)));
            }
        }
        return std::clamp(s[0] * wx[0] + s[1] * wx[1] + s[2] * wx[2] + s[3] * wx[3], lo, hi);
    }
};

void catmull_rom_weights(float t, float w[4]) {
    w[0] = t * (-0.5f + t * (1.0f - 0.5f * t));
    w[1] = 1.0f + t * t * (-2.5f + 1.5f * t);
    w[2] = t * (0.5f + t * (2.0f - 1.5f * t));
    w[3] = t * t * (-0.5f + 0.5f * t);
}

CatmullRom catmull_rom_taps(float x, float y, int W, int H) {
    CatmullRom c;
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    c.inside = x0 >= 1 && y0 >= 1 && x0 + 2 < W && y0 + 2 < H;
    for (int k = 0; k < 4; ++k) {
        c.col[k] = size_t(std::clamp(x0 - 1 + k, 0, W - 1));
        c.row[k] = size_t(std::clamp(y0 - 1 + k, 0, H - 1)) * size_t(W);
    }
    catmull_rom_weights(x - float(x0), c.wx);
    catmull_rom_weights(y - float(y0), c.wy);
    return c;
}

// Whether value v lies in [lo - tol, hi + tol].
bool within(float v, float lo, float hi, float tol) { return v >= lo - tol && v <= hi + tol; }

// Whether the neighbour's guides at the taps describe this pixel's surface.
bool same_surface(const Guides& here, const GuideBounds& bounds, const Guides& there, size_t i, const Bilinear& b,
                  const ReprojectionTests& t) {
    // On a silhouette against the background a hit and a miss, and any depth up to the
    // neighbourhood's greatest, are the pixel's part-covered surface (GuideBounds::silhouette).
    const bool silhouette = t.silhouettes && !bounds.silhouette.empty() && bounds.silhouette[i];
    if (!here.depth.empty() && !there.depth.empty()) {
        const float d = here.depth.plane(0)[i];
        const float* dp = there.depth.plane(0);
        // Every tap that weighs on the same side of a miss as this pixel, and their depth near its.
        const std::pair<size_t, float> taps[] = {{b.i00, b.w00}, {b.i10, b.w10}, {b.i01, b.w01}, {b.i11, b.w11}};
        if (!silhouette)
            for (const auto& [k, w] : taps)
                if (w > 0.0f && (dp[k] == 0.0f) != (d == 0.0f)) return false;
        const float lo = silhouette ? 0.0f : bounds.lo.depth.plane(0)[i], hi = bounds.hi.depth.plane(0)[i];
        const float there_d = b.at(dp);
        if (d != 0.0f && !(there_d >= lo * (1 - t.depth_relative) && there_d <= hi * (1 + t.depth_relative))) return false;
    }
    if (!here.normal.empty() && !there.normal.empty()) {
        float dot = 0, len_here = 0, len_there = 0, n[3];
        for (int c = 0; c < 3; ++c) {
            const float a = here.normal.plane(c)[i];
            n[c] = b.at(there.normal.plane(c));
            dot += a * n[c], len_here += a * a, len_there += n[c] * n[c];
        }
        if ((len_here > 0) != (len_there > 0) && !silhouette) return false;
        // Within the normals' angle, or else within the range of this frame's neighbourhood.
        if (len_here > 0 && len_there > 0 && dot < t.normal_cos * std::sqrt(len_here * len_there))
            for (int c = 0; c < 3; ++c)
                if (!within(n[c], bounds.lo.normal.plane(c)[i], bounds.hi.normal.plane(c)[i], t.normal)) return false;
    }
    if (!here.albedo.empty() && !there.albedo.empty())
        for (int c = 0; c < 3; ++c)
            if (!within(b.at(there.albedo.plane(c)), bounds.lo.albedo.plane(c)[i], bounds.hi.albedo.plane(c)[i], t.albedo))
                return false;
    return true;
}

// Row pass of plane_bounds: the least and greatest of `in` over each pixel's 2r+1 columns,
// tap by tap across the row; `skip_zero` leaves zeros out (infinite where all are), and
// marks in `zero_near` (where given) the pixels whose columns hold one.
LF_ROW_KERNEL void row_bounds(const float* in, int W, int r, bool skip_zero, float* a, float* z,
                              unsigned char* zero_near) {
    const float inf = std::numeric_limits<float>::infinity();
    std::fill(a, a + W, inf), std::fill(z, z + W, -inf);
    for (int k = -r; k <= r; ++k)
        for (int x = std::max(0, -k); x < std::min(W, W - k); ++x) {
            const float v = in[x + k];
            const bool skip = skip_zero && v == 0.0f;
            a[x] = std::min(a[x], skip ? inf : v), z[x] = std::max(z[x], skip ? -inf : v);
        }
    if (!zero_near) return;
    std::fill(zero_near, zero_near + W, 0);
    for (int k = -r; k <= r; ++k)
        for (int x = std::max(0, -k); x < std::min(W, W - k); ++x) zero_near[x] |= in[x + k] == 0.0f;
}

// Column pass of plane_bounds: a row's bounds folded into the pixel's.
LF_ROW_KERNEL void fold_bounds(const float* ra, const float* rz, const unsigned char* rzero, int W, float* a, float* z,
                               unsigned char* zero_near) {
    for (int x = 0; x < W; ++x) a[x] = std::min(a[x], ra[x]), z[x] = std::max(z[x], rz[x]);
    if (zero_near)
        for (int x = 0; x < W; ++x) zero_near[x] |= rzero[x];
}

// The least and greatest of plane `p` over each pixel's (2r+1)^2 neighbourhood, rows then
// columns; `skip_zero` leaves zeros out (misses of a depth plane) where anything else is
// there, and marks in `zero_near` (where given) the pixels whose neighbourhood holds one.
void plane_bounds(const float* p, int W, int H, int r, bool skip_zero, float* lo, float* hi,
                  unsigned char* zero_near = nullptr) {
    const float inf = std::numeric_limits<float>::infinity();
    Buffer row_lo(size_t(W) * H), row_hi(size_t(W) * H);
    std::vector<unsigned char> row_zero(zero_near ? size_t(W) * H : 0, 0);
    tbb::parallel_for(0, H, [&](int y) {
        const size_t r0 = size_t(y) * W;
        row_bounds(p + r0, W, r, skip_zero, row_lo.data() + r0, row_hi.data() + r0,
                   zero_near ? row_zero.data() + r0 : nullptr);
    });
    tbb::parallel_for(0, H, [&](int y) {
        const size_t r0 = size_t(y) * W;
        float* a = lo + r0;
        float* z = hi + r0;
        std::fill(a, a + W, inf), std::fill(z, z + W, -inf);
        if (zero_near) std::fill(zero_near + r0, zero_near + r0 + W, 0);
        for (int k = std::max(0, y - r); k <= std::min(H - 1, y + r); ++k) {
            const size_t rk = size_t(k) * W;
            fold_bounds(row_lo.data() + rk, row_hi.data() + rk, zero_near ? row_zero.data() + rk : nullptr, W, a, z,
                        zero_near ? zero_near + r0 : nullptr);
        }
        for (int x = 0; x < W; ++x) a[x] = a[x] == inf ? 0.0f : a[x], z[x] = z[x] == -inf ? 0.0f : z[x];
    });
}

// The bounds of one guide image; `zero_near` as plane_bounds' (one channel only).
void image_bounds(const Image& g, int r, bool skip_zero, Image& lo, Image& hi,
                  std::vector<unsigned char>* zero_near = nullptr) {
    if (g.empty()) return;
    lo = Image::uninitialized(g.width, g.height, g.channels);
    hi = Image::uninitialized(g.width, g.height, g.channels);
    if (zero_near) zero_near->resize(g.pixels());
    for (int c = 0; c < g.channels; ++c)
        plane_bounds(g.plane(c), g.width, g.height, r, skip_zero, lo.plane(c), hi.plane(c),
                     zero_near && c == 0 ? zero_near->data() : nullptr);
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
    std::vector<unsigned char> miss_near;
    image_bounds(g.depth, radius, true, b.lo.depth, b.hi.depth, &miss_near);
    if (!g.depth.empty()) {  // a miss nearby, and a hit
        b.silhouette.resize(g.depth.pixels());
        for (size_t i = 0; i < b.silhouette.size(); ++i) b.silhouette[i] = miss_near[i] && b.hi.depth.plane(0)[i] > 0.0f;
    }
    return b;
}

Reprojected reproject(const std::vector<const Image*>& there, const std::vector<const Image*>& chain, Towards towards,
                      const Guides& here, const GuideBounds& bounds, const Guides& there_guides,
                      const ReprojectionTests& tests, const std::vector<Resample>& resample, Image storage) {
    const int W = there.front()->width, H = there.front()->height;
    std::vector<const float*> in;  // every plane fetched, in order
    std::vector<unsigned char> sharp_plane;  // 1: fetched Catmull-Rom
    for (size_t k = 0; k < there.size(); ++k)
        for (int c = 0; c < there[k]->channels; ++c) {
            in.push_back(there[k]->plane(c));
            sharp_plane.push_back(k < resample.size() && resample[k] == Resample::CatmullRom);
        }
    const bool any_sharp = std::find(sharp_plane.begin(), sharp_plane.end(), 1) != sharp_plane.end();
    Reprojected out;
    if (storage.data.size() == size_t(W) * H * in.size()) {
        out.planes = std::move(storage);
        out.planes.width = W, out.planes.height = H, out.planes.channels = int(in.size());
    } else {
        out.planes = Image::uninitialized(W, H, int(in.size()));
    }
    out.valid.assign(size_t(W) * H, 0);
    std::vector<ReprojectionCounts> rows(static_cast<size_t>(H));
    const int m0 = towards == Towards::Previous ? 0 : 2;  // the half of each vector that points there
    tbb::parallel_for(0, H, [&](int y) {
        ReprojectionCounts& n = rows[size_t(y)];
        std::vector<Bilinear> row(static_cast<size_t>(W));  // each pixel's taps; the planes are fetched after, plane by plane
        std::vector<CatmullRom> sharp(any_sharp ? size_t(W) : 0);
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
                if (!sharp.empty()) sharp[size_t(x)] = catmull_rom_taps(px, py, W, H);
                out.valid[i] = 1;
                ++n.kept;
            }
        }
        const size_t r0 = size_t(y) * W;
        for (size_t c = 0; c < in.size(); ++c) {
            float* o = out.planes.plane(int(c)) + r0;
            if (!sharp_plane[c])
                for (int x = 0; x < W; ++x) o[x] = out.valid[r0 + size_t(x)] ? row[size_t(x)].at(in[c]) : 0.0f;
            else
                for (int x = 0; x < W; ++x)
                    o[x] = out.valid[r0 + size_t(x)] ? sharp[size_t(x)].at(in[c], size_t(W)) : 0.0f;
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
