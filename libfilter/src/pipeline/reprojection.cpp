#include "pipeline/reprojection.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "core/error.h"
#include "simd/dispatch.h"
#include "simd/vec.h"

namespace lf {
namespace {

// What became of a pixel's sample in a row of the reprojection.
enum : unsigned char { kKept = 0, kNonfinite = 1, kOutside = 2, kDisagree = 3 };

// A row's bilinear taps, side by side (structure of arrays, for the row kernels): each pixel's
// top-left tap `base` and the weights of it and of the taps +sx, +sy and +sx+sy from it (sx =
// 1 and sy = W, or 0 on an image one pixel wide or high). A position on the last column or
// row takes the tap before it with weight 0, so that every tap lies in the image; a pixel
// not kept has tap 0 and no weight.
struct RowTaps {
    std::vector<int32_t> base;
    std::vector<float> w00, w10, w01, w11;
    explicit RowTaps(int W) : base(size_t(W)), w00(size_t(W)), w10(size_t(W)), w01(size_t(W)), w11(size_t(W)) {}
};

// A row's Catmull-Rom taps (4x4), side by side: per pixel, the offsets of its 4 rows (times W)
// and 4 columns, clamped to the image, and their weights. A pixel not kept has offsets 0 and
// no weight.
struct RowCatmullRom {
    std::vector<int32_t> row[4], col[4];
    std::vector<float> wy[4], wx[4];
    explicit RowCatmullRom(int W) {
        for (int k = 0; k < 4; ++k)
            row[k].resize(size_t(W)), col[k].resize(size_t(W)), wy[k].resize(size_t(W)), wx[k].resize(size_t(W));
    }
};

// Row kernel: the bilinear taps of pixels [0, n) at (px, py), those where `keep` (inside the
// image: 0 <= px <= W - 1, 0 <= py <= H - 1).
LF_ROW_KERNEL void bilinear_taps_row(const float* px, const float* py, const unsigned char* keep, int W, int H, int n,
                                     int32_t* __restrict base, float* __restrict w00, float* __restrict w10,
                                     float* __restrict w01, float* __restrict w11) {
    for (int x = 0; x < n; ++x) {
        const bool k = keep[x] != 0;
        const float fx = k ? px[x] : 0.0f, fy = k ? py[x] : 0.0f;
        const int x0 = std::max(0, std::min(int(fx), W - 2)), y0 = std::max(0, std::min(int(fy), H - 2));
        const float ax = fx - float(x0), ay = fy - float(y0), weight = k ? 1.0f : 0.0f;
        base[x] = y0 * W + x0;
        w00[x] = weight * ((1 - ax) * (1 - ay)), w10[x] = weight * (ax * (1 - ay));
        w01[x] = weight * ((1 - ax) * ay), w11[x] = weight * (ax * ay);
    }
}

void catmull_rom_weights(float t, float w[4]) {
    w[0] = t * (-0.5f + t * (1.0f - 0.5f * t));
    w[1] = 1.0f + t * t * (-2.5f + 1.5f * t);
    w[2] = t * (0.5f + t * (2.0f - 1.5f * t));
    w[3] = t * t * (-0.5f + 0.5f * t);
}

// The Catmull-Rom taps of pixels [0, n) of a row at (px, py), where `keep`.
void catmull_rom_taps_row(const float* px, const float* py, const unsigned char* keep, int W, int H, int n,
                          RowCatmullRom& t) {
    for (int x = 0; x < n; ++x) {
        float wx[4] = {0, 0, 0, 0}, wy[4] = {0, 0, 0, 0};
        int x0 = 0, y0 = 0;
        if (keep[x]) {
            x0 = int(std::floor(px[x])), y0 = int(std::floor(py[x]));
            catmull_rom_weights(px[x] - float(x0), wx);
            catmull_rom_weights(py[x] - float(y0), wy);
        }
        for (int k = 0; k < 4; ++k) {
            t.col[k][size_t(x)] = keep[x] ? std::clamp(x0 - 1 + k, 0, W - 1) : 0;
            t.row[k][size_t(x)] = keep[x] ? std::clamp(y0 - 1 + k, 0, H - 1) * W : 0;
            t.wx[k][size_t(x)] = wx[k], t.wy[k][size_t(x)] = wy[k];
        }
    }
}

// The fetches below take N pixels of a row at once where their taps lie side by side in the
// neighbour (a motion that moves them all by the same whole number of pixels, as a camera's
// or an object's smooth motion does over most of a row): each tap of the N pixels is then one
// vector load. Elsewhere they take the pixels one by one, with the same arithmetic. A gather
// across pixels would load every tap one by one, and is not faster on the machines measured
// (docs/temporal.md).

// Whether v[k] = v[0] + k * step for the N values from v.
template <int N>
LF_INLINE bool in_step(const int32_t* v, int32_t step) {
    using I = typename Lanes<N>::I;
    I a, ramp;
    std::memcpy(&a, v, sizeof a);
    for (int k = 0; k < N; ++k) ramp[k] = v[0] + k * step;
    const I d = a - ramp;
    int32_t any = 0;
    for (int k = 0; k < N; ++k) any |= d[k];
    return any == 0;
}

// The lanes of the N pixels from `keep` that are kept, as a mask.
template <int N>
LF_INLINE typename Lanes<N>::I kept_lanes(const unsigned char* keep) {
    typedef unsigned char B __attribute__((vector_size(N)));
    B k;
    std::memcpy(&k, keep, sizeof k);
    return __builtin_convertvector(k, typename Lanes<N>::I) != 0;
}

// Plane `p` fetched at a row's bilinear taps into `out`, 0 where `keep` is 0.
template <int N>
LF_INLINE void bilinear_row_n(const float* p, const RowTaps& t, int sx, int sy, const unsigned char* keep, int n,
                              float* out) {
    using V = Vf<N>;
    const int32_t* base = t.base.data();
    const float *w00 = t.w00.data(), *w10 = t.w10.data(), *w01 = t.w01.data(), *w11 = t.w11.data();
    const auto pixel = [&](int x) LF_LAMBDA_INLINE {
        const int32_t b = base[x];
        const float v = w00[x] * p[b] + w10[x] * p[b + sx] + w01[x] * p[b + sy] + w11[x] * p[b + sx + sy];
        out[x] = keep[x] ? v : 0.0f;
    };
    int x = 0;
    for (; x + N <= n; x += N) {
        if (!in_step<N>(base + x, 1)) {
            for (int k = 0; k < N; ++k) pixel(x + k);
            continue;
        }
        const float* q = p + base[x];
        const V v = vload<N>(w00 + x) * vload<N>(q) + vload<N>(w10 + x) * vload<N>(q + sx) +
                    vload<N>(w01 + x) * vload<N>(q + sy) + vload<N>(w11 + x) * vload<N>(q + sx + sy);
        vstore(out + x, kept_lanes<N>(keep + x) ? v : V{});
    }
    for (; x < n; ++x) pixel(x);
}

void bilinear_row(const float* p, const RowTaps& t, int sx, int sy, const unsigned char* keep, int n, float* out) {
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE { bilinear_row_n<decltype(lanes)::value>(p, t, sx, sy, keep, n, out); });
}

// Plane `p` (W wide) fetched with Catmull-Rom at a row's taps into `out`, 0 where `keep` is 0.
// The fetch is clamped to the range of its 16 taps: the kernel's negative lobes would ring
// past an edge (and could make light negative). Column sums first, then across them.
template <int N>
LF_INLINE void catmull_rom_row_n(const float* p, int32_t W, const RowCatmullRom& t, const unsigned char* keep, int n,
                                 float* out) {
    using V = Vf<N>;
    const int32_t *row0 = t.row[0].data(), *col0 = t.col[0].data();
    const auto pixel = [&](int x) LF_LAMBDA_INLINE {
        if (!keep[x]) {
            out[x] = 0.0f;
            return;
        }
        const size_t i = size_t(x);
        if (t.col[3][i] == col0[x] + 3 && t.row[3][i] == row0[x] + 3 * W) {  // none clamped: a row is one load of 4
            using V4 = Vf<4>;
            const float* q = p + row0[x] + col0[x];
            const V4 r0 = vload<4>(q), r1 = vload<4>(q + W), r2 = vload<4>(q + 2 * W), r3 = vload<4>(q + 3 * W);
            const V4 s = r0 * t.wy[0][i] + r1 * t.wy[1][i] + r2 * t.wy[2][i] + r3 * t.wy[3][i];
            const V4 mn0 = r0 < r1 ? r0 : r1, mn1 = r2 < r3 ? r2 : r3, mn = mn0 < mn1 ? mn0 : mn1;
            const V4 mx0 = r0 > r1 ? r0 : r1, mx1 = r2 > r3 ? r2 : r3, mx = mx0 > mx1 ? mx0 : mx1;
            const float lo = std::min(std::min(mn[0], mn[1]), std::min(mn[2], mn[3]));
            const float hi = std::max(std::max(mx[0], mx[1]), std::max(mx[2], mx[3]));
            const float v = s[0] * t.wx[0][i] + s[1] * t.wx[1][i] + s[2] * t.wx[2][i] + s[3] * t.wx[3][i];
            out[x] = v < lo ? lo : v > hi ? hi : v;
            return;
        }
        float v = 0.0f, lo = p[row0[x] + col0[x]], hi = lo;
        for (int c = 0; c < 4; ++c) {
            float s = 0.0f;
            for (int j = 0; j < 4; ++j) {
                const float tap = p[t.row[j][i] + t.col[c][i]];
                s = j == 0 ? tap * t.wy[0][i] : s + tap * t.wy[j][i];
                lo = tap < lo ? tap : lo, hi = tap > hi ? tap : hi;
            }
            v = c == 0 ? s * t.wx[0][i] : v + s * t.wx[c][i];
        }
        out[x] = v < lo ? lo : v > hi ? hi : v;
    };
    int x = 0;
    for (; x + N <= n; x += N) {
        // Side by side: one row for all, consecutive columns, none of the 16 clamped.
        const bool whole = col0[x] + 3 == t.col[3][size_t(x)] && row0[x] + 3 * W == t.row[3][size_t(x)] &&
                           col0[x + N - 1] + 3 == t.col[3][size_t(x + N - 1)];
        if (!whole || !in_step<N>(row0 + x, 0) || !in_step<N>(col0 + x, 1)) {
            for (int k = 0; k < N; ++k) pixel(x + k);
            continue;
        }
        const float* q = p + row0[x] + col0[x];
        V v{}, lo{}, hi{};
        for (int i = 0; i < 4; ++i) {
            V s{};
            for (int j = 0; j < 4; ++j) {
                const V tap = vload<N>(q + j * W + i);
                s = j == 0 ? tap * vload<N>(t.wy[0].data() + x) : s + tap * vload<N>(t.wy[j].data() + x);
                lo = i + j == 0 ? tap : (tap < lo ? tap : lo), hi = i + j == 0 ? tap : (tap > hi ? tap : hi);
            }
            v = i == 0 ? s * vload<N>(t.wx[0].data() + x) : v + s * vload<N>(t.wx[i].data() + x);
        }
        const V clamped = v < lo ? lo : (v > hi ? hi : v);
        vstore(out + x, kept_lanes<N>(keep + x) ? clamped : V{});
    }
    for (; x < n; ++x) pixel(x);
}

void catmull_rom_row(const float* p, int32_t W, const RowCatmullRom& t, const unsigned char* keep, int n, float* out) {
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE { catmull_rom_row_n<decltype(lanes)::value>(p, W, t, keep, n, out); });
}

// Whether value v lies in [lo - tol, hi + tol].
inline bool within(float v, float lo, float hi, float tol) { return (v >= lo - tol) & (v <= hi + tol); }

// Row kernel: clears agree[x] where the neighbour's depth, fetched at the taps (`there`, from
// its plane `dp`), does not describe this pixel's surface: a tap with weight on the other
// side of a miss (depth 0) from this pixel's depth `d`, or a depth outside this frame's bounds
// widened by `rel`. On a silhouette against the background (`sil`) a hit and a miss, and any
// depth up to the neighbourhood's greatest, are the pixel's part-covered surface.
LF_ROW_KERNEL void depth_agrees_row(const float* d, const float* lo, const float* hi, const unsigned char* sil,
                                    const float* dp, const int32_t* base, const float* w00, const float* w10,
                                    const float* w01, const float* w11, int sx, int sy, const float* there, float rel,
                                    int n, unsigned char* __restrict agree) {
    for (int x = 0; x < n; ++x) {
        const bool miss = d[x] == 0.0f, s = sil[x] != 0;
        const int32_t b = base[x];
        // Bitwise rather than short-circuit operators: one vector select per test, no branch.
        const bool across = ((w00[x] > 0.0f) & ((dp[b] == 0.0f) != miss)) |
                            ((w10[x] > 0.0f) & ((dp[b + sx] == 0.0f) != miss)) |
                            ((w01[x] > 0.0f) & ((dp[b + sy] == 0.0f) != miss)) |
                            ((w11[x] > 0.0f) & ((dp[b + sx + sy] == 0.0f) != miss));
        const float l = s ? 0.0f : lo[x];
        const bool in_range = miss | ((there[x] >= l * (1 - rel)) & (there[x] <= hi[x] * (1 + rel)));
        agree[x] = agree[x] & (s | !across) & in_range;
    }
}

// Row kernel: clears agree[x] where the neighbour's normal, fetched at the taps (n0, n1, n2),
// is not this pixel's (h0, h1, h2): one of them has length 0 and the other not (except on a
// silhouette, `sil`), or their angle's cosine is below `cos` and a channel lies outside this
// frame's bounds (lo, hi) widened by `tol`.
LF_ROW_KERNEL void normal_agrees_row(const float* h0, const float* h1, const float* h2, const float* n0,
                                     const float* n1, const float* n2, const float* lo0, const float* lo1,
                                     const float* lo2, const float* hi0, const float* hi1, const float* hi2,
                                     const unsigned char* sil, float cos, float tol, int n,
                                     unsigned char* __restrict agree) {
    for (int x = 0; x < n; ++x) {
        const float dot = h0[x] * n0[x] + h1[x] * n1[x] + h2[x] * n2[x];
        const float len_here = h0[x] * h0[x] + h1[x] * h1[x] + h2[x] * h2[x];
        const float len_there = n0[x] * n0[x] + n1[x] * n1[x] + n2[x] * n2[x];
        const bool lengths = ((len_here > 0) == (len_there > 0)) | (sil[x] != 0);
        const bool apart = (len_here > 0) & (len_there > 0) & (dot < cos * std::sqrt(len_here * len_there));
        const bool in_range = within(n0[x], lo0[x], hi0[x], tol) & within(n1[x], lo1[x], hi1[x], tol) &
                              within(n2[x], lo2[x], hi2[x], tol);
        agree[x] = agree[x] & lengths & (!apart | in_range);
    }
}

// Row kernel: clears agree[x] where the neighbour's albedo channel `a` (fetched at the taps)
// lies outside this frame's bounds (lo, hi) widened by `tol`.
LF_ROW_KERNEL void albedo_agrees_row(const float* a, const float* lo, const float* hi, float tol, int n,
                                     unsigned char* __restrict agree) {
    for (int x = 0; x < n; ++x) agree[x] = agree[x] & within(a[x], lo[x], hi[x], tol);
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
bool is_motion(float mx, float my, const ReprojectionTests& t) {
    return std::isfinite(mx) && std::isfinite(my) && std::abs(mx) <= t.max_motion && std::abs(my) <= t.max_motion;
}

// The nearest integer to v >= 0, halves rounded up (std::lround for such values).
int nearest(float v) {
    const int i = int(v);
    return v - float(i) >= 0.5f ? i + 1 : i;
}

// What one block of rows needs per pixel, reused row after row.
struct RowScratch {
    std::vector<float> px, py;           // each pixel's position in the neighbour
    std::vector<unsigned char> state;    // kKept, or why it was rejected
    std::vector<unsigned char> keep;     // 1 where kept so far
    std::vector<unsigned char> none;     // 0 everywhere: no silhouette
    std::vector<float> guide[7];         // the neighbour's guides at the taps: depth, normal, albedo
    RowTaps taps;
    RowCatmullRom sharp{0};              // a fetch with Catmull-Rom's taps, made for the first row that needs them
    explicit RowScratch(int W)
        : px(size_t(W)), py(size_t(W)), state(size_t(W)), keep(size_t(W)), none(size_t(W), 0), taps(W) {
        for (auto& g : guide) g.resize(size_t(W));
    }
};

// Where each pixel of row y lies in the neighbour, moved by each Vector pass of `chain` in
// turn (the first at the pixel, each later one at the nearest pixel to where the point is);
// state kNonfinite where a step's vector is not a motion, kOutside where a position leaves
// the image.
void positions_row(int y, int W, int H, const std::vector<const Image*>& chain, Towards towards,
                   const ReprojectionTests& tests, RowScratch& r) {
    const int m0 = towards == Towards::Previous ? 0 : 2;  // the half of each vector that points there
    for (int x = 0; x < W; ++x) {
        float px = float(x), py = float(y);
        unsigned char state = kKept;
        for (size_t step = 0; step < chain.size() && state == kKept; ++step) {
            const size_t i = step == 0 ? size_t(y) * W + x : size_t(nearest(py)) * W + size_t(nearest(px));
            float v[4];
            for (int c = 0; c < 4; ++c) v[c] = chain[step]->plane(c)[i];
            if (!is_motion(v[m0], v[m0 + 1], tests)) {
                state = kNonfinite;
                break;
            }
            position_in(towards, v, px, py, px, py);
            if (!(px >= 0.0f && py >= 0.0f && px <= float(W - 1) && py <= float(H - 1))) state = kOutside;
        }
        r.px[size_t(x)] = px, r.py[size_t(x)] = py, r.state[size_t(x)] = state;
    }
}

// r.keep from r.state.
void keep_from_state(RowScratch& r) {
    for (size_t x = 0; x < r.state.size(); ++x) r.keep[x] = r.state[x] == kKept;
}

// The planes of image `g` of the neighbour, fetched at the row's taps into r.guide[g0...].
void fetch_guide(const Image& g, int g0, int sx, int sy, RowScratch& r) {
    const RowTaps& t = r.taps;
    for (int c = 0; c < g.channels; ++c)
        bilinear_row(g.plane(c), t, sx, sy, r.keep.data(), int(r.keep.size()), r.guide[g0 + c].data());
}

// Marks kDisagree the kept pixels of row y whose neighbour's guides at their taps do not
// describe their surface: each guide where both frames have it, against this frame's
// bounds (ReprojectionTests).
void test_guides_row(int y, const Guides& here, const GuideBounds& bounds, const Guides& there,
                     const ReprojectionTests& t, int sx, int sy, RowScratch& r) {
    const size_t i0 = size_t(y) * r.keep.size();
    const int n = int(r.keep.size());
    const RowTaps& tp = r.taps;
    std::vector<unsigned char>& agree = r.keep;  // cleared where a guide disagrees
    const unsigned char* sil = t.silhouettes && !bounds.silhouette.empty() ? bounds.silhouette.data() + i0 : r.none.data();
    if (!here.depth.empty() && !there.depth.empty()) {
        fetch_guide(there.depth, 0, sx, sy, r);
        depth_agrees_row(here.depth.plane(0) + i0, bounds.lo.depth.plane(0) + i0, bounds.hi.depth.plane(0) + i0, sil,
                         there.depth.plane(0), tp.base.data(), tp.w00.data(), tp.w10.data(), tp.w01.data(),
                         tp.w11.data(), sx, sy, r.guide[0].data(), t.depth_relative, n, agree.data());
    }
    if (!here.normal.empty() && !there.normal.empty()) {
        fetch_guide(there.normal, 1, sx, sy, r);
        const Image &h = here.normal, &lo = bounds.lo.normal, &hi = bounds.hi.normal;
        normal_agrees_row(h.plane(0) + i0, h.plane(1) + i0, h.plane(2) + i0, r.guide[1].data(), r.guide[2].data(),
                          r.guide[3].data(), lo.plane(0) + i0, lo.plane(1) + i0, lo.plane(2) + i0, hi.plane(0) + i0,
                          hi.plane(1) + i0, hi.plane(2) + i0, sil, t.normal_cos, t.normal, n, agree.data());
    }
    if (!here.albedo.empty() && !there.albedo.empty()) {
        fetch_guide(there.albedo, 4, sx, sy, r);
        for (int c = 0; c < 3; ++c)
            albedo_agrees_row(r.guide[4 + c].data(), bounds.lo.albedo.plane(c) + i0, bounds.hi.albedo.plane(c) + i0,
                              t.albedo, n, agree.data());
    }
    for (int x = 0; x < n; ++x)
        if (r.state[size_t(x)] == kKept && !agree[size_t(x)]) r.state[size_t(x)] = kDisagree;
}

// Each row of the W x H frame located in the neighbour, rows in parallel: where each pixel
// was, its taps there and the guides' tests (RowScratch), then visit(y, r) (its planes
// fetched, or its positions kept), then the row's counts into valid and the total.
template <class Visit>
ReprojectionCounts locate_rows(int W, int H, const std::vector<const Image*>& chain, Towards towards,
                               const Guides& here, const GuideBounds& bounds, const Guides& there_guides,
                               const ReprojectionTests& tests, std::vector<unsigned char>& valid, const Visit& visit) {
    if (size_t(W) * size_t(H) > size_t(std::numeric_limits<int32_t>::max()))  // the row kernels' tap offsets
        throw Error(Error::Kind::InvalidArgument, "an image of more than 2^31 pixels cannot be reprojected");
    valid.resize(size_t(W) * H);
    std::vector<ReprojectionCounts> rows(static_cast<size_t>(H));
    const int sx = W > 1 ? 1 : 0, sy = H > 1 ? W : 0;  // from a bilinear fetch's first tap to the others
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& range) {
        RowScratch r(W);
        for (int y = range.begin(); y < range.end(); ++y) {
            positions_row(y, W, H, chain, towards, tests, r);
            keep_from_state(r);
            bilinear_taps_row(r.px.data(), r.py.data(), r.keep.data(), W, H, W, r.taps.base.data(), r.taps.w00.data(),
                              r.taps.w10.data(), r.taps.w01.data(), r.taps.w11.data());
            test_guides_row(y, here, bounds, there_guides, tests, sx, sy, r);  // r.keep: kept after them
            visit(y, r);
            const size_t r0 = size_t(y) * W;
            ReprojectionCounts& n = rows[size_t(y)];
            for (int x = 0; x < W; ++x) {
                const unsigned char st = r.state[size_t(x)];
                n.kept += st == kKept, n.nonfinite += st == kNonfinite, n.outside += st == kOutside,
                    n.disagree += st == kDisagree;
                valid[r0 + size_t(x)] = st == kKept;
            }
        }
    });
    ReprojectionCounts total;
    for (const ReprojectionCounts& r : rows) {  // in row order
        total.kept += r.kept, total.nonfinite += r.nonfinite;
        total.outside += r.outside, total.disagree += r.disagree;
    }
    return total;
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

Positions reproject_positions(int W, int H, const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                              const GuideBounds& bounds, const Guides& there_guides, const ReprojectionTests& tests) {
    Positions p;
    p.width = W, p.height = H;
    p.x.resize(size_t(W) * H), p.y.resize(size_t(W) * H);
    p.counts = locate_rows(W, H, chain, towards, here, bounds, there_guides, tests, p.valid,
                           [&](int y, RowScratch& r) {
                               std::copy(r.px.begin(), r.px.end(), p.x.begin() + long(size_t(y) * W));
                               std::copy(r.py.begin(), r.py.end(), p.y.begin() + long(size_t(y) * W));
                           });
    return p;
}

Reprojected reproject(const std::vector<const Image*>& there, const std::vector<const Image*>& chain, Towards towards,
                      const Guides& here, const GuideBounds& bounds, const Guides& there_guides,
                      const ReprojectionTests& tests, const std::vector<Resample>& resample, Image storage) {
    const int W = there.front()->width, H = there.front()->height;
    std::vector<const float*> in;  // every plane fetched, in order
    std::vector<unsigned char> sharp;  // 1: fetched Catmull-Rom
    for (size_t k = 0; k < there.size(); ++k)
        for (int c = 0; c < there[k]->channels; ++c) {
            in.push_back(there[k]->plane(c));
            sharp.push_back(k < resample.size() && resample[k] == Resample::CatmullRom);
        }
    const bool any_sharp = std::find(sharp.begin(), sharp.end(), 1) != sharp.end();
    Reprojected out;
    if (storage.data.size() == size_t(W) * H * in.size()) {
        out.planes = std::move(storage);
        out.planes.width = W, out.planes.height = H, out.planes.channels = int(in.size());
    } else {
        out.planes = Image::uninitialized(W, H, int(in.size()));
    }
    const int sx = W > 1 ? 1 : 0, sy = H > 1 ? W : 0;
    // The planes fetched at the taps the tests used (a rejected pixel's come out 0), each
    // bilinearly or with Catmull-Rom, plane by plane.
    out.counts = locate_rows(W, H, chain, towards, here, bounds, there_guides, tests, out.valid,
                             [&](int y, RowScratch& r) {
                                 RowCatmullRom& c = r.sharp;
                                 if (any_sharp) {
                                     if (c.wx[0].size() != size_t(W)) c = RowCatmullRom(W);
                                     catmull_rom_taps_row(r.px.data(), r.py.data(), r.keep.data(), W, H, W, c);
                                 }
                                 const size_t r0 = size_t(y) * W;
                                 for (size_t k = 0; k < in.size(); ++k) {
                                     float* o = out.planes.plane(int(k)) + r0;
                                     if (sharp[k]) catmull_rom_row(in[k], W, c, r.keep.data(), W, o);
                                     else bilinear_row(in[k], r.taps, sx, sy, r.keep.data(), W, o);
                                 }
                             });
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
