#include "pipeline/reprojection.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <utility>

#include "core/error.h"
#include "simd/dispatch.h"
#include "simd/vec.h"

namespace lf {
namespace {

// What became of a pixel's sample in a row of the reprojection.
enum : unsigned char { kKept = 0, kNonfinite = 1, kOutside = 2, kDisagree = 3 };

// How a row's fetches take each block of N pixels (BlockPlan::start): where its kept pixels'
// taps lie close together, the start of the values they are read from (>= 0); else one by
// one, or none kept. Made once per row for all the planes fetched at its taps.
enum : int32_t { kBlockPixels = -1, kBlockNone = -2 };
struct BlockPlan {
    int lanes = 0;                // N, the width the plan was made for
    std::vector<int32_t> start;   // per block of N pixels
    std::vector<int32_t> offset;  // per pixel: its first tap less its block's start (0 where not kept)
    explicit BlockPlan(int W) : start(size_t(W) / 4 + 1), offset(size_t(W)) {}
};

// A row's bilinear taps, side by side (structure of arrays, for the row kernels): each pixel's
// top-left tap `base` and the weights of it and of the taps +sx, +sy and +sx+sy from it (sx =
// 1 and sy = W, or 0 on an image one pixel wide or high). A position on the last column or
// row takes the tap before it with weight 0, so that every tap lies in the image; a pixel
// not kept has tap 0 and no weight.
struct RowTaps {
    std::vector<int32_t> base;
    std::vector<float> w00, w10, w01, w11;
    BlockPlan plan;
    explicit RowTaps(int W)
        : base(size_t(W)), w00(size_t(W)), w10(size_t(W)), w01(size_t(W)), w11(size_t(W)), plan(W) {}
};

// A row's Catmull-Rom taps (4x4), side by side: per pixel, the offsets of its 4 rows (times W)
// and 4 columns, clamped to the image, and their weights. A pixel not kept has offsets 0 and
// no weight.
struct RowCatmullRom {
    std::vector<int32_t> row[4], col[4];
    std::vector<float> wy[4], wx[4];
    BlockPlan plan{0};
    explicit RowCatmullRom(int W) : plan(W) {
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

// Row kernel: the Catmull-Rom taps of pixels [0, n) of a row at (px, py), where `keep`:
// columns c[k] and rows r[k] (times W) of the 4x4 taps, clamped to the image, and their
// weights wx[k], wy[k]; offsets 0 and no weight where not kept.
LF_ROW_KERNEL void catmull_rom_taps_row(const float* px, const float* py, const unsigned char* keep, int W, int H,
                                        int n, int32_t* __restrict c0, int32_t* __restrict c1, int32_t* __restrict c2,
                                        int32_t* __restrict c3, int32_t* __restrict r0, int32_t* __restrict r1,
                                        int32_t* __restrict r2, int32_t* __restrict r3, float* __restrict wx0,
                                        float* __restrict wx1, float* __restrict wx2, float* __restrict wx3,
                                        float* __restrict wy0, float* __restrict wy1, float* __restrict wy2,
                                        float* __restrict wy3) {
    for (int x = 0; x < n; ++x) {
        const bool k = keep[x] != 0;
        const float fx = k ? px[x] : 0.0f, fy = k ? py[x] : 0.0f, m = k ? 1.0f : 0.0f;
        const float flx = std::floor(fx), fly = std::floor(fy);
        const int x0 = int(flx), y0 = int(fly);
        const float tx = fx - flx, ty = fy - fly;
        wx0[x] = m * (tx * (-0.5f + tx * (1.0f - 0.5f * tx))), wx1[x] = m * (1.0f + tx * tx * (-2.5f + 1.5f * tx));
        wx2[x] = m * (tx * (0.5f + tx * (2.0f - 1.5f * tx))), wx3[x] = m * (tx * tx * (-0.5f + 0.5f * tx));
        wy0[x] = m * (ty * (-0.5f + ty * (1.0f - 0.5f * ty))), wy1[x] = m * (1.0f + ty * ty * (-2.5f + 1.5f * ty));
        wy2[x] = m * (ty * (0.5f + ty * (2.0f - 1.5f * ty))), wy3[x] = m * (ty * ty * (-0.5f + 0.5f * ty));
        c0[x] = k ? std::clamp(x0 - 1, 0, W - 1) : 0, c1[x] = k ? std::clamp(x0, 0, W - 1) : 0;
        c2[x] = k ? std::clamp(x0 + 1, 0, W - 1) : 0, c3[x] = k ? std::clamp(x0 + 2, 0, W - 1) : 0;
        r0[x] = k ? std::clamp(y0 - 1, 0, H - 1) * W : 0, r1[x] = k ? std::clamp(y0, 0, H - 1) * W : 0;
        r2[x] = k ? std::clamp(y0 + 1, 0, H - 1) * W : 0, r3[x] = k ? std::clamp(y0 + 2, 0, H - 1) * W : 0;
    }
}

// The Catmull-Rom taps of pixels [0, n) of a row at (px, py), where `keep`, into t.
void catmull_rom_taps(const float* px, const float* py, const unsigned char* keep, int W, int H, int n,
                      RowCatmullRom& t) {
    catmull_rom_taps_row(px, py, keep, W, H, n, t.col[0].data(), t.col[1].data(), t.col[2].data(), t.col[3].data(),
                         t.row[0].data(), t.row[1].data(), t.row[2].data(), t.row[3].data(), t.wx[0].data(),
                         t.wx[1].data(), t.wx[2].data(), t.wx[3].data(), t.wy[0].data(), t.wy[1].data(),
                         t.wy[2].data(), t.wy[3].data());
}

// The fetches below take N pixels of a row at once where their taps lie close together in
// the neighbour, as a camera's or an object's smooth motion leaves them over most of a row.
// At 8 lanes and more: where the N pixels' first taps lie within 2N values of each other,
// pixels not kept among them left out (so that a row of their taps spans at most 2N values
// from the least), each tap row of the N pixels is two vector loads and each tap a permute of
// them. At 4 lanes: where the taps lie side by side (the same whole-pixel motion for all),
// each tap is one vector load. Elsewhere the pixels go one by one, with the same arithmetic.
// Which block goes which way is planned once per row (BlockPlan), for all the planes fetched.
// A gather across pixels would load every tap one by one, and is not faster on the machines
// measured (docs/temporal.md).

// Whether v[k] = v[0] + k * step for the N values from v.
template <int N>
LF_INLINE bool in_step(const typename Lanes<N>::I& a, int32_t step) {
    using I = typename Lanes<N>::I;
    I ramp;
    for (int k = 0; k < N; ++k) ramp[k] = k * step;
    const I d = a - ramp - a[0];
    return vfold(d, [](const I& l, const I& r) LF_LAMBDA_INLINE { return l | r; }) == 0;
}

// Row kernel: the lane masks of a row's flags, ~0 where keep[x] is set, else 0: the fetches
// read them N pixels at a time as one vector (a vector of bytes widened to ints is not one
// instruction in every compiler).
LF_ROW_KERNEL void lane_masks(const unsigned char* keep, int n, int32_t* __restrict mask) {
    for (int x = 0; x < n; ++x) mask[x] = keep[x] ? -1 : 0;
}

template <int N>
LF_INLINE typename Lanes<N>::I load_ints(const int32_t* v) {
    typename Lanes<N>::I k;
    std::memcpy(&k, v, sizeof k);
    return k;
}

// Asks for the cache line of p[i] ahead of its use, where i may lie past the plane's end (a
// prefetch never faults; the address is formed as an integer). A row's fetch prefetches the
// tap row that the next row of pixels adds below its taps: the rows in turn read each of the
// planes' tap rows in turn, more streams than the hardware prefetchers follow.
LF_INLINE void prefetch_at(const float* p, size_t i) {
    __builtin_prefetch(reinterpret_cast<const void*>(reinterpret_cast<std::uintptr_t>(p) + sizeof(float) * i));
}

// The plan of the blocks of a row whose pixels' first taps are `first`, those of
// `kept_mask`: each pixel's taps reach `across` values to the right of its first and `below`
// values past it, in a plane of `size` values, except in the lanes of `clamped_mask`, whose
// taps are not at their fixed offsets from the first (clamped to the image).
template <int N>
LF_INLINE void plan_row_n(const int32_t* first, const int32_t* kept_mask, const int32_t* clamped_mask, int32_t across,
                          size_t below, size_t size, int n, BlockPlan& plan) {
    using I = typename Lanes<N>::I;
    const auto any = [](const I& m) LF_LAMBDA_INLINE {
        return vfold(m, [](const I& l, const I& r) LF_LAMBDA_INLINE { return l | r; }) != 0;
    };
    plan.lanes = N;
    for (int x = 0; x + N <= n; x += N) {
        const I f = load_ints<N>(first + x), kept = load_ints<N>(kept_mask + x), clamped = load_ints<N>(clamped_mask + x);
        int32_t& start = plan.start[size_t(x / N)];
        if (!any(kept)) {
            start = kBlockNone;
        } else if constexpr (N >= 8) {
            const I for_lo = kept ? f : I{} + std::numeric_limits<int32_t>::max();
            const I for_hi = kept ? f : I{} + std::numeric_limits<int32_t>::min();
            const int32_t lo = vfold(for_lo, [](const I& l, const I& r) LF_LAMBDA_INLINE { return l < r ? l : r; });
            const int32_t hi = vfold(for_hi, [](const I& l, const I& r) LF_LAMBDA_INLINE { return l > r ? l : r; });
            const bool fits = !any(kept & clamped) && hi + across - lo < 2 * N && size_t(lo) + below + 2 * N <= size;
            start = fits ? lo : kBlockPixels;
            const I offset = kept ? f - lo : I{};
            std::memcpy(plan.offset.data() + x, &offset, sizeof offset);
        } else {
            start = in_step<N>(f, 1) && !any(clamped) ? f[0] : kBlockPixels;
        }
    }
}

// The plan of a row's bilinear taps, for the pixels of `kept_mask`.
void plan_bilinear_row(RowTaps& t, const int32_t* kept_mask, int sx, int sy, size_t size, std::vector<int32_t>& none) {
    const int n = int(t.base.size());
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
        plan_row_n<decltype(lanes)::value>(t.base.data(), kept_mask, none.data(), sx, size_t(sy), size, n, t.plan);
    });
}

// Row kernel: the lanes of a row's Catmull-Rom taps that are clamped to the image (not 4
// columns and 4 rows in turn from the first; a pixel not kept has all its taps at 0): ~0
// there.
LF_ROW_KERNEL void clamped_lanes(const int32_t* row0, const int32_t* row3, const int32_t* col0, const int32_t* col3,
                                 int32_t W, int n, int32_t* __restrict out) {
    for (int x = 0; x < n; ++x) out[x] = (col3[x] != col0[x] + 3) | (row3[x] != row0[x] + 3 * W) ? -1 : 0;
}

// The plan of a row's Catmull-Rom taps (first + i + j W, i, j < 4, where none is clamped).
void plan_catmull_rom_row(RowCatmullRom& t, const int32_t* kept_mask, int W, size_t size, std::vector<int32_t>& first,
                          std::vector<int32_t>& clamped) {
    const int n = int(t.row[0].size());
    for (int x = 0; x < n; ++x) first[size_t(x)] = t.row[0][size_t(x)] + t.col[0][size_t(x)];
    clamped_lanes(t.row[0].data(), t.row[3].data(), t.col[0].data(), t.col[3].data(), W, n, clamped.data());
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
        plan_row_n<decltype(lanes)::value>(first.data(), kept_mask, clamped.data(), 3, 3 * size_t(W), size, n, t.plan);
    });
}

// Plane `p` fetched at a row's bilinear taps (planned for N lanes) into `out`, 0 where
// `kept_mask` is 0.
template <int N>
LF_INLINE void bilinear_row_n(const float* p, const RowTaps& t, int sx, int sy, const int32_t* kept_mask, int n,
                              float* out) {
    using I = typename Lanes<N>::I;
    using V = Vf<N>;
    const int32_t* base = t.base.data();
    const float *w00 = t.w00.data(), *w10 = t.w10.data(), *w01 = t.w01.data(), *w11 = t.w11.data();
    const auto pixel = [&](int x) LF_LAMBDA_INLINE {
        const int32_t b = base[x];
        const float v = w00[x] * p[b] + w10[x] * p[b + sx] + w01[x] * p[b + sy] + w11[x] * p[b + sx + sy];
        out[x] = kept_mask[x] ? v : 0.0f;
    };
    const bool planned = t.plan.lanes == N;  // else (the width changed since) one by one
    int x = 0;
    for (; x + N <= n; x += N) {
        prefetch_at(p, size_t(base[x]) + 2 * size_t(sy));
        const int32_t start = planned ? t.plan.start[size_t(x / N)] : kBlockPixels;
        if (start == kBlockPixels) {
            for (int k = 0; k < N; ++k) pixel(x + k);
            continue;
        }
        const I kept = load_ints<N>(kept_mask + x);
        V v00{}, v10{}, v01{}, v11{};
        if (start >= 0) {
            const float* q = p + start;
            if constexpr (N >= 8) {
                const I i0 = load_ints<N>(t.plan.offset.data() + x), i1 = i0 + sx;
                const V a0 = vload<N>(q), b0 = vload<N>(q + N), a1 = vload<N>(q + sy), b1 = vload<N>(q + sy + N);
                v00 = vpick2<N>(a0, b0, i0), v10 = vpick2<N>(a0, b0, i1);
                v01 = vpick2<N>(a1, b1, i0), v11 = vpick2<N>(a1, b1, i1);
            } else {
                v00 = vload<N>(q), v10 = vload<N>(q + sx), v01 = vload<N>(q + sy), v11 = vload<N>(q + sx + sy);
            }
        }
        const V v = vload<N>(w00 + x) * v00 + vload<N>(w10 + x) * v10 + vload<N>(w01 + x) * v01 +
                    vload<N>(w11 + x) * v11;
        vstore(out + x, kept ? v : V{});
    }
    for (; x < n; ++x) pixel(x);
}

void bilinear_row(const float* p, const RowTaps& t, int sx, int sy, const int32_t* kept, int n, float* out) {
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
        constexpr int N = decltype(lanes)::value;
        bilinear_row_n<N>(p, t, sx, sy, kept, n, out);
    });
}

// Plane `p` (W wide) fetched with Catmull-Rom at a row's taps (planned for N lanes) into
// `out`, 0 where `kept_mask` is 0. The fetch is clamped to the range of its 16 taps: the
// kernel's negative lobes would ring past an edge (and could make light negative). Column
// sums first, then across them.
template <int N>
LF_INLINE void catmull_rom_row_n(const float* p, int32_t W, const RowCatmullRom& t, const int32_t* kept_mask, int n,
                                 float* out) {
    using V = Vf<N>;
    using I = typename Lanes<N>::I;
    const int32_t *row0 = t.row[0].data(), *col0 = t.col[0].data();
    const auto pixel = [&](int x) LF_LAMBDA_INLINE {
        if (!kept_mask[x]) {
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
    // The N pixels' fetch, tap (column i, row j) of each taken by tap(i, j).
    const auto block = [&](int x, const auto& tap) LF_LAMBDA_INLINE {
        V v{}, lo{}, hi{};
        for (int i = 0; i < 4; ++i) {
            V s{};
            for (int j = 0; j < 4; ++j) {
                const V a = tap(i, j);
                s = j == 0 ? a * vload<N>(t.wy[0].data() + x) : s + a * vload<N>(t.wy[j].data() + x);
                lo = i + j == 0 ? a : (a < lo ? a : lo), hi = i + j == 0 ? a : (a > hi ? a : hi);
            }
            v = i == 0 ? s * vload<N>(t.wx[0].data() + x) : v + s * vload<N>(t.wx[i].data() + x);
        }
        const V clamped = v < lo ? lo : (v > hi ? hi : v);
        vstore(out + x, load_ints<N>(kept_mask + x) ? clamped : V{});
    };
    const bool planned = t.plan.lanes == N;  // else (the width changed since) one by one
    int x = 0;
    for (; x + N <= n; x += N) {
        prefetch_at(p, size_t(row0[x]) + size_t(col0[x]) + 4 * size_t(W));
        const int32_t start = planned ? t.plan.start[size_t(x / N)] : kBlockPixels;
        if (start == kBlockNone) {
            vstore(out + x, V{});
        } else if (start == kBlockPixels) {
            for (int k = 0; k < N; ++k) pixel(x + k);
        } else if constexpr (N >= 8) {
            const I i0 = load_ints<N>(t.plan.offset.data() + x);
            V a[4], b[4];
            for (int j = 0; j < 4; ++j) a[j] = vload<N>(p + start + j * W), b[j] = vload<N>(p + start + j * W + N);
            block(x, [&](int i, int j) LF_LAMBDA_INLINE { return vpick2<N>(a[j], b[j], i0 + i); });
        } else {
            const float* q = p + start;
            block(x, [&](int i, int j) LF_LAMBDA_INLINE { return vload<N>(q + j * W + i); });
        }
    }
    for (; x < n; ++x) pixel(x);
}

void catmull_rom_row(const float* p, int32_t W, const RowCatmullRom& t, const int32_t* kept, int n, float* out) {
    for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
        constexpr int N = decltype(lanes)::value;
        catmull_rom_row_n<N>(p, W, t, kept, n, out);
    });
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

// Whether vector value pair m is a motion: finite, and no longer than max_motion. Bitwise
// and branch-free, for the row kernels (v - v is 0 for a finite v, NaN otherwise).
inline bool is_motion(float mx, float my, float max_motion) {
    return (mx - mx == 0.0f) & (my - my == 0.0f) & (std::abs(mx) <= max_motion) & (std::abs(my) <= max_motion);
}

// Row kernel: the first step of positions_row for a row at height fy: each pixel moved by its
// own vector (mx, my) as (x + dx mx, fy + dy my), dx and dy the signs position_in gives them.
LF_ROW_KERNEL void first_step_row(const float* mx, const float* my, float fy, float dx, float dy, float max_motion,
                                  int W, int H, float* __restrict px, float* __restrict py,
                                  unsigned char* __restrict state) {
    for (int x = 0; x < W; ++x) {
        const bool motion = is_motion(mx[x], my[x], max_motion);
        const float nx = float(x) + dx * mx[x], ny = fy + dy * my[x];
        const bool inside = (nx >= 0.0f) & (ny >= 0.0f) & (nx <= float(W - 1)) & (ny <= float(H - 1));
        px[x] = motion ? nx : float(x), py[x] = motion ? ny : fy;
        state[x] = motion ? (inside ? kKept : kOutside) : kNonfinite;
    }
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
    std::vector<int32_t> kept_mask;      // the fetches' lane masks (lane_masks): of keep before the tests, then after
    std::vector<int32_t> no_lanes;       // 0 everywhere: no lane clamped
    std::vector<int32_t> first, clamped;  // the Catmull-Rom taps' first and clamped lanes, for its plan
    std::vector<unsigned char> none;     // 0 everywhere: no silhouette
    std::vector<float> guide[7];         // the neighbour's guides at the taps: depth, normal, albedo
    std::vector<float*> out;             // where a row's fetched planes go
    RowTaps taps;
    RowCatmullRom sharp{0};              // a fetch with Catmull-Rom's taps, made for the first row that needs them
    explicit RowScratch(int W)
        : px(size_t(W)), py(size_t(W)), state(size_t(W)), keep(size_t(W)), kept_mask(size_t(W)),
          no_lanes(size_t(W), 0), first(size_t(W)), clamped(size_t(W)), none(size_t(W), 0), taps(W) {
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
    const float unit[4] = {1.0f, 1.0f, 1.0f, 1.0f};
    float dx, dy;  // the signs with which position_in adds a vector's half
    position_in(towards, unit, 0.0f, 0.0f, dx, dy);
    const size_t r0 = size_t(y) * W;
    first_step_row(chain[0]->plane(m0) + r0, chain[0]->plane(m0 + 1) + r0, float(y), dx, dy, tests.max_motion, W, H,
                   r.px.data(), r.py.data(), r.state.data());
    for (int x = 0; x < W && chain.size() > 1; ++x) {
        float px = r.px[size_t(x)], py = r.py[size_t(x)];
        unsigned char state = r.state[size_t(x)];
        for (size_t step = 1; step < chain.size() && state == kKept; ++step) {
            const size_t i = size_t(nearest(py)) * W + size_t(nearest(px));
            float v[4] = {0, 0, 0, 0};  // only the half that points there is read
            v[m0] = chain[step]->plane(m0)[i], v[m0 + 1] = chain[step]->plane(m0 + 1)[i];
            if (!is_motion(v[m0], v[m0 + 1], tests.max_motion)) {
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

// The planes of image `g` of the neighbour, fetched at the row's taps into r.guide[g0...],
// for the pixels kept before the tests (a pixel a test has rejected stays rejected whatever
// the next test reads).
void fetch_guide(const Image& g, int g0, int sx, int sy, RowScratch& r) {
    const RowTaps& t = r.taps;
    for (int c = 0; c < g.channels; ++c)
        bilinear_row(g.plane(c), t, sx, sy, r.kept_mask.data(), int(r.keep.size()), r.guide[g0 + c].data());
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

// Row y of the W x H frame located in the neighbour: where each pixel was, its taps there and
// the guides' tests (RowScratch; r.keep: kept after them).
void locate_row(int y, int W, int H, const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                const GuideBounds& bounds, const Guides& there_guides, const ReprojectionTests& tests, RowScratch& r) {
    const int sx = W > 1 ? 1 : 0, sy = H > 1 ? W : 0;  // from a bilinear fetch's first tap to the others
    positions_row(y, W, H, chain, towards, tests, r);
    keep_from_state(r);
    bilinear_taps_row(r.px.data(), r.py.data(), r.keep.data(), W, H, W, r.taps.base.data(), r.taps.w00.data(),
                      r.taps.w10.data(), r.taps.w01.data(), r.taps.w11.data());
    lane_masks(r.keep.data(), W, r.kept_mask.data());
    plan_bilinear_row(r.taps, r.kept_mask.data(), sx, sy, size_t(W) * H, r.no_lanes);  // for every fetch of the row
    test_guides_row(y, here, bounds, there_guides, tests, sx, sy, r);
    lane_masks(r.keep.data(), W, r.kept_mask.data());
}

// A located row's states into its counts and its flags (1 where kept).
void count_row(const RowScratch& r, ReprojectionCounts& n, unsigned char* valid) {
    for (size_t x = 0; x < r.state.size(); ++x) {
        const unsigned char st = r.state[x];
        n.kept += st == kKept, n.nonfinite += st == kNonfinite, n.outside += st == kOutside,
            n.disagree += st == kDisagree;
        valid[x] = st == kKept;
    }
}

// The counts of the parts (rows, bands) in order.
ReprojectionCounts total_of(const std::vector<ReprojectionCounts>& parts) {
    ReprojectionCounts total;
    for (const ReprojectionCounts& r : parts) {
        total.kept += r.kept, total.nonfinite += r.nonfinite;
        total.outside += r.outside, total.disagree += r.disagree;
    }
    return total;
}

void check_size(int W, int H) {
    if (size_t(W) * size_t(H) > size_t(std::numeric_limits<int32_t>::max()))  // the row kernels' tap offsets
        throw Error(Error::Kind::InvalidArgument, "an image of more than 2^31 pixels cannot be reprojected");
}

// Each row of the W x H frame located in the neighbour (locate_row), rows in parallel, then
// visit(y, r) (its planes fetched, or its positions kept), then the row's counts into valid
// and the total.
template <class Visit>
ReprojectionCounts locate_rows(int W, int H, const std::vector<const Image*>& chain, Towards towards,
                               const Guides& here, const GuideBounds& bounds, const Guides& there_guides,
                               const ReprojectionTests& tests, std::vector<unsigned char>& valid, const Visit& visit) {
    check_size(W, H);
    valid.resize(size_t(W) * H);
    std::vector<ReprojectionCounts> rows(static_cast<size_t>(H));
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& range) {
        RowScratch r(W);
        for (int y = range.begin(); y < range.end(); ++y) {
            locate_row(y, W, H, chain, towards, here, bounds, there_guides, tests, r);
            visit(y, r);
            count_row(r, rows[size_t(y)], valid.data() + size_t(y) * W);
        }
    });
    return total_of(rows);
}

// The planes of the neighbour's images, fetched at a located row's taps: each bilinearly, or
// with Catmull-Rom where its image's Resample says so.
struct PlaneFetch {
    std::vector<const float*> in;      // every plane fetched, in order
    std::vector<unsigned char> sharp;  // 1: fetched with Catmull-Rom
    bool any_sharp = false;
    int W = 0, H = 0;
    PlaneFetch(const std::vector<const Image*>& there, const std::vector<Resample>& resample)
        : W(there.front()->width), H(there.front()->height) {
        for (size_t k = 0; k < there.size(); ++k)
            for (int c = 0; c < there[k]->channels; ++c) {
                in.push_back(there[k]->plane(c));
                sharp.push_back(k < resample.size() && resample[k] == Resample::CatmullRom);
            }
        any_sharp = std::find(sharp.begin(), sharp.end(), 1) != sharp.end();
    }
    int planes() const { return int(in.size()); }
    // Row r's planes into out[k] (W floats each); a rejected pixel's come out 0.
    void row(RowScratch& r, float* const* out) const {
        const int sx = W > 1 ? 1 : 0, sy = H > 1 ? W : 0;
        const size_t size = size_t(W) * H;
        RowCatmullRom& c = r.sharp;
        if (any_sharp) {
            if (c.wx[0].size() != size_t(W)) c = RowCatmullRom(W);
            catmull_rom_taps(r.px.data(), r.py.data(), r.keep.data(), W, H, W, c);
            plan_catmull_rom_row(c, r.kept_mask.data(), W, size, r.first, r.clamped);
        }
        for (size_t k = 0; k < in.size(); ++k) {
            if (sharp[k]) catmull_rom_row(in[k], W, c, r.kept_mask.data(), W, out[k]);
            else bilinear_row(in[k], r.taps, sx, sy, r.kept_mask.data(), W, out[k]);
        }
    }
};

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

Image silhouette_vectors(const Image& vector, const Image& depth, const std::vector<unsigned char>& silhouette) {
    if (vector.empty() || depth.empty() || silhouette.size() != vector.pixels() || depth.pixels() != vector.pixels())
        return vector;
    const int W = vector.width, H = vector.height;
    Image out = vector;
    const float* d = depth.plane(0);
    tbb::parallel_for(0, H, [&](int y) {
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + size_t(x);
            if (!silhouette[i]) continue;
            float nearest = std::numeric_limits<float>::infinity();
            size_t front = i;
            for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
                for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
                    const size_t j = size_t(yy) * W + size_t(xx);
                    if (d[j] > 0.0f && d[j] < nearest) nearest = d[j], front = j;
                }
            for (int c = 0; c < vector.channels; ++c) out.plane(c)[i] = vector.plane(c)[front];
        }
    });
    return out;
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
                      const ReprojectionTests& tests, const std::vector<Resample>& resample) {
    const PlaneFetch fetch(there, resample);
    const int W = fetch.W, H = fetch.H;
    Reprojected out;
    out.planes = Image::uninitialized(W, H, fetch.planes());
    out.counts = locate_rows(W, H, chain, towards, here, bounds, there_guides, tests, out.valid,
                             [&](int y, RowScratch& r) {
                                 r.out.resize(size_t(fetch.planes()));
                                 for (int k = 0; k < fetch.planes(); ++k) r.out[size_t(k)] = out.planes.plane(k) + size_t(y) * W;
                                 fetch.row(r, r.out.data());
                             });
    return out;
}

ReprojectionCounts reproject_rows(const std::vector<const Image*>& there, const std::vector<const Image*>& chain,
                                  Towards towards, const Guides& here, const GuideBounds& bounds,
                                  const Guides& there_guides, const ReprojectionTests& tests,
                                  const std::vector<Resample>& resample, int band, int halo, const RowSinks& sinks) {
    const PlaneFetch fetch(there, resample);
    const int W = fetch.W, H = fetch.H, bands = (H + band - 1) / band;
    check_size(W, H);
    std::vector<ReprojectionCounts> counts(static_cast<size_t>(bands));
    tbb::enumerable_thread_specific<std::pair<RowScratch, std::vector<unsigned char>>> scratch(
        [W] { return std::make_pair(RowScratch(W), std::vector<unsigned char>(size_t(W))); });
    tbb::parallel_for(0, bands, [&](int b) {
        const int y0 = b * band, y1 = std::min(H, y0 + band);
        const std::unique_ptr<RowSink> sink = sinks(y0, y1);
        auto& [r, valid] = scratch.local();  // a band runs on one thread, its rows in turn
        ReprojectionCounts halo_counts;  // of the rows either side, which other bands count
        for (int y = std::max(0, y0 - halo); y < std::min(H, y1 + halo); ++y) {
            locate_row(y, W, H, chain, towards, here, bounds, there_guides, tests, r);
            fetch.row(r, sink->planes_of(y));
            count_row(r, y >= y0 && y < y1 ? counts[size_t(b)] : halo_counts, valid.data());
            sink->fetched(y, valid.data());
        }
        sink->finish();
    });
    return total_of(counts);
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
