#include "filters/atrous.h"

#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>

#include "simd/vec.h"

namespace lf {
namespace {

constexpr float kB3[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};

// The luminance term's 1 / (s_l sqrt(g) + eps) (SVGF eq. 5) over [b, e) of a row: g = the 3x3
// Gaussian (1 2 1) of the variance, clamped borders (SVGF prefilters the variance so).
LF_ROW_KERNEL
void inv_sigma_row(const float* up, const float* mid, const float* dn, int W, int b, int e, float sl, float eps, float* out) {
    const float* rows[3] = {up, mid, dn};
    auto at = [&](int x) {
        const int xl = std::max(0, x - 1), xr = std::min(W - 1, x + 1);
        float s = 0.0f;
        for (int k = 0; k < 3; ++k) s += (k == 1 ? 0.5f : 0.25f) * (0.25f * rows[k][xl] + 0.5f * rows[k][x] + 0.25f * rows[k][xr]);
        return s;
    };
    if (b == 0) out[0] = 1.0f / (sl * std::sqrt(at(0)) + eps);
    for (int x = std::max(b, 1); x < std::min(e, W - 1); ++x) {  // the same sums as at(x), without the clamps
        float s = 0.0f;
        s += 0.25f * (0.25f * up[x - 1] + 0.5f * up[x] + 0.25f * up[x + 1]);
        s += 0.5f * (0.25f * mid[x - 1] + 0.5f * mid[x] + 0.25f * mid[x + 1]);
        s += 0.25f * (0.25f * dn[x - 1] + 0.5f * dn[x] + 0.25f * dn[x + 1]);
        out[x] = 1.0f / (sl * std::sqrt(s) + eps);
    }
    if (W > 1 && e == W) out[W - 1] = 1.0f / (sl * std::sqrt(at(W - 1)) + eps);
}

// The part [begin, end) of a row segment that holds every pixel of a mask (mask_span).
struct Span {
    int begin, end;
};

// The planes one a-trous level reads, and the planes it writes. Per term k of the stack:
// its luminance l[k] and its variance; the luminance term's scale (inv_sigma_row) is computed
// per output row from the variance, where the row is filtered.
struct Level {
    const Image* cur;
    Image* next;
    const FeatureStack* fs;
    const Buffer *ld, *inv_z;
    const std::vector<Buffer> *l, *var;
    float sigma_luminance;
    const std::vector<float>* lum_eps;  // per term: the luminance term's e
    std::vector<Buffer>* var_next;
    const std::vector<int>* terms;  // the terms still being filtered at this level
    const std::vector<const unsigned char*>* masks;  // per term, or null: where it is filtered
    std::vector<Buffer>* l_next;  // the next level's luminance, written here (null: last level)
    bool copy_outside;  // write what passes through (it is there from level 2 on; 1 if the input is consumed)
    int step;
    const std::vector<unsigned char>* last;  // per term: this is its last level (no variance out)
    const Span* spans;  // per row, segment and term: where its mask is set (mask_spans)
    // Per tap (tx, ty) at [(ty + 2) * 5 + tx + 2]: log2 of its B3 weight, the depth term's
    // 1 / distance at this step.
    float log2h[25], inv_dist[25];
};

// The luminance of a masked term where its mask is not set (atrous_row).
constexpr float kOutside = std::numeric_limits<float>::max();

// Row segments short enough that the taps' exponents over one (25 x kSegment floats) stay in
// cache while every term reads them.
constexpr int kSegment = 256;

// The part of the row segment [xb, xe) that holds every pixel of a mask.
Span mask_span(const unsigned char* m, int xb, int xe) {
    if (!m) return {xb, xe};
    int b = xb, e = xe;
    // 8 bytes at a time over the unset runs, which are long.
    auto zero8 = [&](int i) {
        std::uint64_t v;
        std::memcpy(&v, m + i, sizeof v);
        return v == 0;
    };
    while (b + 8 <= e && zero8(b)) b += 8;
    while (b < e && !m[b]) ++b;
    while (e - 8 >= b && zero8(e - 8)) e -= 8;
    while (e > b && !m[e - 1]) --e;
    return {b, e};
}
// Every row segment's span per term, [(y * segments + segment) * L + k]: the masks are the
// same at every level.
std::vector<Span> mask_spans(const std::vector<const unsigned char*>& masks, int W, int H) {
    const int segments = (W + kSegment - 1) / kSegment, L = int(masks.size());
    std::vector<Span> spans(size_t(H) * segments * L);
    tbb::parallel_for(0, H, [&](int y) {
        for (int seg = 0; seg < segments; ++seg)
            for (int k = 0; k < L; ++k) {
                const unsigned char* m = masks[size_t(k)];
                const int xb = seg * kSegment, xe = std::min(W, xb + kSegment);
                spans[(size_t(y) * segments + seg) * L + k] = mask_span(m ? m + size_t(y) * W : nullptr, xb, xe);
            }
    });
    return spans;
}

// Where a term's variance is read, per row: its 1 / sigma's 3x3 windows over its spans (every
// tap elsewhere has weight 0), that is the spans of rows y - 1 to y + 1, a pixel wider; none
// for a term of no levels. Per row and term up to one range per segment, in order, an empty
// one ending them: [(y * segments + i) * L + k], as the spans are indexed.
template <class LevelsOf>
std::vector<Span> variance_ranges(const std::vector<Span>& spans, int W, int H, const LevelsOf& levels_of) {
    const int segments = (W + kSegment - 1) / kSegment;
    const int L = H > 0 && segments > 0 ? int(spans.size() / (size_t(H) * segments)) : 0;
    std::vector<Span> ranges(spans.size(), Span{0, 0});
    tbb::parallel_for(0, H, [&](int y) {
        for (int k = 0; k < L; ++k) {
            if (levels_of(k) <= 0) continue;
            int i = 0;
            for (int seg = 0; seg < segments; ++seg) {
                Span u{W, 0};
                for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy) {
                    const Span sp = spans[(size_t(yy) * segments + seg) * L + k];
                    if (sp.begin < sp.end) u = {std::min(u.begin, sp.begin), std::max(u.end, sp.end)};
                }
                if (u.begin >= u.end) continue;
                u = {std::max(0, u.begin - 1), std::min(W, u.end + 1)};
                Span* out = &ranges[(size_t(y) * segments) * L + k];
                if (i > 0 && u.begin <= out[size_t(i - 1) * L].end) out[size_t(i - 1) * L].end = u.end;
                else out[size_t(i++) * L] = u;
            }
        }
    });
    return ranges;
}

// The 25 taps of a level, for one output row: each tap's feature and depth exponent over the
// row segment (e, kSegment each), its kernel weight, offsets, and the x range where it is
// inside the image.
struct Taps {
    int n = 0, centre = 0;  // centre: the index of the tap (0, 0)
    size_t rj[25];
    int dx[25], x0[25], x1[25];
    float log2h[25], inv_dist[25];  // log2 of its B3 weight; the depth term's 1 / distance
};

// One term's planes for one output row, as the kernels below read and write them: the block
// kernel (N pixels at a time, the sums in registers, where every tap lies inside the image)
// and the edge kernel (the same, lane by lane over the taps inside the image, near its left
// and right borders and for a block cut short).
struct TermRow {
    const float *li, *il;           // at ri
    const float *l, *var, *s0, *s1, *s2;  // whole planes
    const float *c0, *c1, *c2, *vi;  // the level's input at ri (what passes through)
    float *o0, *o1, *o2, *vo;       // the level's output at ri (vo null: no variance at the last level)
    float* lo;                      // its luminance at ri for the next level, or null
};

// The luminance of an output, as term_luminance computes it (non-finite gives 0).
template <class V>
LF_INLINE V vluminance(const V& r, const V& g, const V& b) {
    const V l = rec709(r, g, b);
    return vabs(l) <= vsplat<V>(std::numeric_limits<float>::max()) ? l : vsplat<V>(0.0f);
}

// The taps' exponents are in base 2 with the kernel weight folded in (atrous_row): for the
// feature and depth exponent f and the B3 weight h, e = f log2(e) - log2(h), so that a tap's
// weight h exp(-(f + |l_i - l_j| / sigma_i)) is 2^-(e + |l_i - l_j| log2(e) / sigma_i).
// kMask: the term's luminance is kOutside where its mask is not set, so that those taps'
// exponents fall below -125.9 and their weights are flushed to 0 (no mask is read per tap).
// kVar: the variance propagated (SVGF eq. 2-3: the squared weights' sum of the taps' variances),
// at every level but a term's last, after which nothing reads it.
template <int N, bool kMask, bool kVar>
LF_INLINE void block_kernel(const TermRow& r, const Taps& t, const float* e, int xb, int x) {
    using V = Vf<N>;
    V a0{}, a1{}, a2{}, ws{}, vs{};
    const V li = vload<N>(r.li + x), il = vload<N>(r.il + x) * kLog2e;
    auto add = [&](const V& w, size_t o) LF_LAMBDA_INLINE {
        ws += w;
        if constexpr (kVar) vs += w * w * vload<N>(r.var + o);
        a0 += w * vload<N>(r.s0 + o);
        a1 += w * vload<N>(r.s1 + o);
        a2 += w * vload<N>(r.s2 + o);
    };
    auto tap = [&](int k) LF_LAMBDA_INLINE {
        const size_t o = t.rj[k] + size_t(x + t.dx[k]);
        const V d = vabs(li - vload<N>(r.l + o));
        const V t = -(d * il) - vload<N>(e + size_t(k) * kSegment + (x - xb));  // the weight is 2^t
        add(kMask ? vexp2_neg_or_zero(t) : vexp2_neg(t), o);
    };
    // In tap order, the centre's in its place. do-while: the centre row has 2 taps on each
    // side of the centre. With a loop that might not run, GCC 12 gives the empty loop's sums a
    // path of their own, joins the epilogue's compare masks from both paths, and lowers that to
    // one branch per lane (checked: a for loop here brings back 32 scalar compares in the
    // 16-lane kernel).
    int k = 0;
    do tap(k);
    while (++k < t.centre);
    // The centre's exponent is -log2(h) (its feature, depth and luminance differences are 0;
    // atrous_segment does not compute it), so its weight is the same for every pixel.
    const V tc = vsplat<V>(t.log2h[t.centre]);
    add(kMask ? vexp2_neg_or_zero(tc) : vexp2_neg(tc), t.rj[t.centre] + size_t(x));
    k = t.centre + 1;
    do tap(k);
    while (++k < t.n);
    if constexpr (kMask) {
        // Filtered where the mask is set and some tap counts, that is where inv > 0 (1 / ws is
        // finite: a weight is 0 or normal). Every select tests one comparison of its own: GCC
        // 12 cannot blend on the & of two comparisons in 16 lanes, and falls back to one
        // branch per lane (it made the masked kernel's epilogue longer than its 25 taps).
        // The product is not folded into such a select: x 0 is not 0 for every x.
        const V inv = (ws > vsplat<V>(0.0f) ? vsplat<V>(1.0f) / ws : vsplat<V>(0.0f)) *
                      (li < vsplat<V>(kOutside) ? vsplat<V>(1.0f) : vsplat<V>(0.0f));
        const V o0 = inv > 0.0f ? a0 * inv : vload<N>(r.c0 + x), o1 = inv > 0.0f ? a1 * inv : vload<N>(r.c1 + x),
                 o2 = inv > 0.0f ? a2 * inv : vload<N>(r.c2 + x);
        vstore(r.o0 + x, o0);
        vstore(r.o1 + x, o1);
        vstore(r.o2 + x, o2);
        if constexpr (kVar) vstore(r.vo + x, inv > 0.0f ? vs * inv * inv : vload<N>(r.vi + x));
        if (r.lo) vstore(r.lo + x, li < vsplat<V>(kOutside) ? vluminance(o0, o1, o2) : vsplat<V>(kOutside));
    } else {
        const V o0 = a0 / ws, o1 = a1 / ws, o2 = a2 / ws;
        vstore(r.o0 + x, o0);
        vstore(r.o1 + x, o1);
        vstore(r.o2 + x, o2);
        if constexpr (kVar) vstore(r.vo + x, vs / (ws * ws));
        if (r.lo) vstore(r.lo + x, vluminance(o0, o1, o2));
    }
}

// The same sums for the m <= N pixels at x where some tap lies outside the image (near its
// left and right borders) or the block is cut short: each tap's loads and weight only in the
// lanes where it lies inside the image (vload_lanes), 0 in the others, and the output of the
// first m lanes. The same operations, lane by lane, as block_kernel, but an unmasked term's
// sums are multiplied by 1 / ws here, not divided by ws, which rounds differently (the same
// at every vector width, as the masked form).
template <int N, bool kMask, bool kVar>
LF_INLINE void edge_kernel(const TermRow& r, const Taps& t, const float* e, int xb, int x, int m) {
    using V = Vf<N>;
    typename Lanes<N>::U lane;
    for (int i = 0; i < N; ++i) lane[i] = unsigned(i);
    V a0{}, a1{}, a2{}, ws{}, vs{};
    const V li = vload_upto<N>(r.li + x, m), il = vload_upto<N>(r.il + x, m) * kLog2e;
    auto at = [](const float* p, std::ptrdiff_t o) { return reinterpret_cast<std::uintptr_t>(p) + sizeof(float) * std::uintptr_t(o); };
    for (int k = 0; k < t.n; ++k) {
        const int lo = std::max(0, t.x0[k] - x), hi = std::min(m, t.x1[k] - x);
        if (lo >= hi) continue;
        const std::ptrdiff_t o = std::ptrdiff_t(t.rj[k]) + x + t.dx[k];
        auto load = [&](const float* p) LF_LAMBDA_INLINE { return vload_lanes<N>(at(p, o), lo, hi); };
        const V d = vabs(li - load(r.l));
        const V tk = -(d * il) - vload_lanes<N>(at(e, std::ptrdiff_t(k) * kSegment + (x - xb)), lo, hi);
        const V wk = kMask ? vexp2_neg_or_zero(tk) : vexp2_neg(tk);
        const V w = lane - unsigned(lo) < unsigned(hi - lo) ? wk : vsplat<V>(0.0f);  // lo <= lane < hi
        ws += w;
        if constexpr (kVar) vs += w * w * load(r.var);
        a0 += w * load(r.s0);
        a1 += w * load(r.s1);
        a2 += w * load(r.s2);
    }
    const V inv = (ws > vsplat<V>(0.0f) ? vsplat<V>(1.0f) / ws : vsplat<V>(0.0f)) *
                  (!kMask || li < vsplat<V>(kOutside) ? vsplat<V>(1.0f) : vsplat<V>(0.0f));
    const V o0 = inv > 0.0f ? a0 * inv : vload_upto<N>(r.c0 + x, m), o1 = inv > 0.0f ? a1 * inv : vload_upto<N>(r.c1 + x, m),
            o2 = inv > 0.0f ? a2 * inv : vload_upto<N>(r.c2 + x, m);
    vstore_upto(r.o0 + x, o0, m);
    vstore_upto(r.o1 + x, o1, m);
    vstore_upto(r.o2 + x, o2, m);
    if constexpr (kVar) vstore_upto(r.vo + x, inv > 0.0f ? vs * inv * inv : vload_upto<N>(r.vi + x, m), m);
    if (r.lo) vstore_upto(r.lo + x, !kMask || li < vsplat<V>(kOutside) ? vluminance(o0, o1, o2) : vsplat<V>(kOutside), m);
}

// One tap's exponents (atrous_segment) for the pixels [b, en) of a row segment, in one pass:
// its depth term |z_i - z_j| / (s_z |grad z_i|) / distance (none without ld), plus its feature
// planes as split_albedo sums them (e without the albedo planes where the stack splits them,
// e_full with every plane), each then in base 2 with the kernel weight folded in. ci and cj
// are the centre and tap rows' offsets of the segment's first pixel in the planes; e and
// e_full are indexed from it. The same operations in the same order as a pass per term.
template <int N>
LF_INLINE void tap_exponents(float* e, float* e_full, const FeatureStack& fs, bool split, const float* ld,
                             const float* inv_z, size_t ci, size_t cj, int dx, float inv_dist, float log2h, int b, int en) {
    constexpr size_t kMaxPlanes = 8;
    const size_t P = fs.planes.size(), first = split ? fs.albedo_planes : 0;
    if (P > kMaxPlanes) {  // plane by plane (sum_feature_planes), then the conversion
        for (int x = b; x < en; ++x) e[x] = ld ? std::abs(ld[ci + x] - ld[cj + size_t(x + dx)]) * inv_z[ci + x] * inv_dist : 0.0f;
        split_albedo<N>(e, e_full, fs, split, ci, cj, dx, b, en);
        for (int x = b; x < en; ++x) e[x] = e[x] * kLog2e - log2h;
        if (split)
            for (int x = b; x < en; ++x) e_full[x] = e_full[x] * kLog2e - log2h;
        return;
    }
    const float* fi[kMaxPlanes];
    const float* fj[kMaxPlanes];
    for (size_t p = 0; p < P; ++p) fi[p] = fs.planes[p]->data() + ci, fj[p] = fs.planes[p]->data() + cj + dx;
    const float* zi = ld ? ld + ci : nullptr;
    const float* zj = ld ? ld + cj + dx : nullptr;
    const float* iz = inv_z ? inv_z + ci : nullptr;
    using V = Vf<N>;
    // m pixels at x: N, or fewer for the last block (only its pixels are read and written).
    auto block = [&](int x, int m) LF_LAMBDA_INLINE {
        V acc{};
        if (zi) acc = vabs(vload_upto<N>(zi + x, m) - vload_upto<N>(zj + x, m)) * vload_upto<N>(iz + x, m) * inv_dist;
        for (size_t p = first; p < P; ++p) {
            const V d = vload_upto<N>(fi[p] + x, m) - vload_upto<N>(fj[p] + x, m);
            acc += d * d;
        }
        vstore_upto(e + x, acc * kLog2e - log2h, m);
        if (!split) return;
        for (size_t p = 0; p < first; ++p) {
            const V d = vload_upto<N>(fi[p] + x, m) - vload_upto<N>(fj[p] + x, m);
            acc += d * d;
        }
        vstore_upto(e_full + x, acc * kLog2e - log2h, m);
    };
    for_blocks<N>(b, en, block);
}

// The taps of output row y at a level: the 25 of the dilated B3 kernel whose rows lie inside
// the image.
inline Taps row_taps(const Level& lv, int y, int W, int H) {
    Taps t;
    for (int ty = -2; ty <= 2; ++ty) {
        const int yy = y + ty * lv.step;
        if (yy < 0 || yy >= H) continue;
        for (int tx = -2; tx <= 2; ++tx) {
            const int k = t.n++;
            if (tx == 0 && ty == 0) t.centre = k;
            t.rj[k] = size_t(yy) * W;
            t.dx[k] = tx * lv.step;
            t.x0[k] = std::max(0, -t.dx[k]);
            t.x1[k] = std::min(W, W - t.dx[k]);
            t.log2h[k] = lv.log2h[(ty + 2) * 5 + tx + 2];
            t.inv_dist[k] = lv.inv_dist[(ty + 2) * 5 + tx + 2];
        }
    }
    return t;
}

// Each tap's feature and depth exponent over `all` (the union of the terms' spans in the row
// segment from xb), into e (and e_full, the albedo planes too, where the stack splits them:
// split_albedo). Where every tap reaches, all the taps at once, a block at a time
// (split_albedo_taps, for the usual feature planes); each tap on its own over what is left of
// its range. The centre's exponent is -log2(h) (every difference is 0).
template <int N>
LF_INLINE void segment_exponents(const Level& lv, const Taps& t, size_t ri, int xb, Span all, float* e, float* e_full) {
    const FeatureStack& fs = *lv.fs;
    const int W = lv.cur->width, inner_b = 2 * lv.step, inner_e = W - 2 * lv.step;
    const bool split = fs.splits_albedo();
    const float* ldp = lv.inv_z->empty() ? nullptr : lv.ld->data();
    const float* izp = lv.inv_z->empty() ? nullptr : lv.inv_z->data();
    const int cb = std::max(all.begin, inner_b), ce = std::min(all.end, inner_e);
    const bool fused = cb < ce && with_feature_planes(fs, split, [&](auto P, auto first) LF_LAMBDA_INLINE {
        using V = Vf<N>;
        size_t cj[24];
        int tap_of[24], nj = 0;
        for (int k = 0; k < t.n; ++k)
            if (k != t.centre) cj[nj] = t.rj[k] + size_t(t.dx[k]), tap_of[nj++] = k;
        auto block = [&](int x, int m) LF_LAMBDA_INLINE {
            V zi{}, iz{};
            if (ldp) zi = vload_upto<N>(ldp + ri + x, m), iz = vload_upto<N>(izp + ri + x, m);
            auto depth = [&](int j) LF_LAMBDA_INLINE {  // the exponent's depth term
                return ldp ? vabs(zi - vload_upto<N>(ldp + cj[j] + size_t(x), m)) * iz * t.inv_dist[tap_of[j]] : V{};
            };
            auto store = [&](int j, const V& f, const V& f_full) LF_LAMBDA_INLINE {
                const int k = tap_of[j];
                vstore_upto(e + size_t(k) * kSegment + (x - xb), f * kLog2e - t.log2h[k], m);
                if constexpr (decltype(first)::value > 0)
                    vstore_upto(e_full + size_t(k) * kSegment + (x - xb), f_full * kLog2e - t.log2h[k], m);
            };
            split_albedo_taps<N, decltype(P)::value, decltype(first)::value>(fs, ri, cj, nj, x, m, depth, store);
        };
        for_blocks<N>(cb, ce, block);
    });
    for (int k = 0; k < t.n && all.begin < all.end; ++k) {
        if (k == t.centre) {
            for (float* ek : {e, e_full})
                std::fill(ek + size_t(k) * kSegment + (all.begin - xb), ek + size_t(k) * kSegment + (all.end - xb), -t.log2h[k]);
            continue;
        }
        const int x0 = std::max(all.begin, t.x0[k]), x1 = std::min(all.end, t.x1[k]);
        float* ek = e + size_t(k) * kSegment;  // ek[x - xb] for x in the segment
        float* ekf = e_full + size_t(k) * kSegment;
        const Span left = fused ? Span{x0, std::min(x1, cb)} : Span{x0, x1};
        const Span right = fused ? Span{std::max(x0, ce), x1} : Span{x1, x1};
        for (auto [b, en] : {left, right})
            if (b < en)
                tap_exponents<N>(ek, ekf, fs, split, ldp, izp, ri + size_t(xb), t.rj[k] + size_t(xb), t.dx[k], t.inv_dist[k],
                                 t.log2h[k], b - xb, en - xb);
    }
}

// Term k's planes for output row y (at plane offset ri), as the kernels read and write them.
// A term of fewer channels (not an RGB stack) reads and writes its first channel in place of
// the missing ones, the writes into `scratch` (two rows).
inline TermRow term_row(const Level& lv, int k, size_t ri, const float* il, std::vector<float>& scratch) {
    const Image& cur = *lv.cur;
    Image& next = *lv.next;
    const int W = cur.width, c = 3 * k, nc = std::min(3, cur.channels - c);
    const float* s0 = cur.plane(c);
    const float* l = (*lv.l)[size_t(k)].data();
    const float* var = (*lv.var)[size_t(k)].data();
    std::vector<Buffer>* l_next = lv.l_next;
    if (nc < 3) scratch.assign(size_t(W) * 2, 0.0f);
    return TermRow{
        .li = l + ri,
        .il = il,
        .l = l,
        .var = var,
        .s0 = s0,
        .s1 = nc > 1 ? cur.plane(c + 1) : s0,
        .s2 = nc > 2 ? cur.plane(c + 2) : s0,
        .c0 = cur.plane(c) + ri,
        .c1 = nc > 1 ? cur.plane(c + 1) + ri : cur.plane(c) + ri,
        .c2 = nc > 2 ? cur.plane(c + 2) + ri : cur.plane(c) + ri,
        .vi = var + ri,
        .o0 = next.plane(c) + ri,
        .o1 = nc > 1 ? next.plane(c + 1) + ri : scratch.data(),
        .o2 = nc > 2 ? next.plane(c + 2) + ri : scratch.data() + W,
        .vo = (*lv.last)[size_t(k)] ? nullptr : (*lv.var_next)[size_t(k)].data() + ri,
        .lo = l_next && nc == 3 && !(*l_next)[size_t(k)].empty() ? (*l_next)[size_t(k)].data() + ri : nullptr,
    };
}

// Where term k is not filtered in the row segment [xb, xe) (outside its span sp), its input
// passes through.
inline void pass_through(const TermRow& r, int nc, int xb, int xe, Span sp) {
    for (auto [b, en] : {Span{xb, std::max(xb, sp.begin)}, Span{std::min(xe, std::max(sp.end, sp.begin)), xe}}) {
        if (b >= en) continue;
        std::copy(r.c0 + b, r.c0 + en, r.o0 + b);
        if (nc > 1) std::copy(r.c1 + b, r.c1 + en, r.o1 + b);
        if (nc > 2) std::copy(r.c2 + b, r.c2 + en, r.o2 + b);
        if (r.vo) std::copy(r.vi + b, r.vi + en, r.vo + b);
        if (r.lo) std::fill(r.lo + b, r.lo + en, kOutside);
    }
}

// Term k's row over its span: the block kernel where all 25 taps lie inside the image, the
// edge kernel elsewhere, each in the form for the term's mask and whether its variance goes on.
template <int N>
LF_INLINE void filter_span(const TermRow& r, const Taps& t, const float* e, int xb, Span sp, bool masked, int inner_b,
                           int inner_e) {
    for (int x = sp.begin; x < sp.end; x += N) {
        const int en = std::min(sp.end, x + N);
        if (en - x == N && x >= inner_b && en <= inner_e) {
            if (masked && r.vo) block_kernel<N, true, true>(r, t, e, xb, x);
            else if (masked) block_kernel<N, true, false>(r, t, e, xb, x);
            else if (r.vo) block_kernel<N, false, true>(r, t, e, xb, x);
            else block_kernel<N, false, false>(r, t, e, xb, x);
        } else {
            if (masked && r.vo) edge_kernel<N, true, true>(r, t, e, xb, x, en - x);
            else if (masked) edge_kernel<N, true, false>(r, t, e, xb, x, en - x);
            else if (r.vo) edge_kernel<N, false, true>(r, t, e, xb, x, en - x);
            else edge_kernel<N, false, false>(r, t, e, xb, x, en - x);
        }
    }
}

// One output row segment [xb, xe) of one level: 25 taps of the dilated B3 kernel. The feature
// and depth part of each tap's exponent is computed once for every term of the stack; each
// term then adds its luminance term and keeps its sums and variance. A term with a mask is
// filtered only where the mask is set, from taps where it is set; elsewhere its values pass
// through (they are multiplied by a colour of 0 when the terms are recombined).
template <int N>
LF_INLINE void atrous_segment(const Level& lv, int y, int xb, int xe, float* e, float* il) {
    const int W = lv.cur->width, H = lv.cur->height, C = lv.cur->channels;
    const size_t ri = size_t(y) * W;
    const Taps t = row_taps(lv, y, W, H);
    const int L = int(lv.masks->size());
    const Span* spans = lv.spans + (size_t(y) * ((W + kSegment - 1) / kSegment) + size_t(xb / kSegment)) * L;
    Span all{xe, xb};  // the union of the terms' spans
    for (int k : *lv.terms) {
        const Span sp = spans[k];
        if (sp.begin < sp.end) all = {std::min(all.begin, sp.begin), std::max(all.end, sp.end)};
    }
    const bool split = lv.fs->splits_albedo();
    float* const e_full = split ? e + 25 * size_t(kSegment) : e;
    segment_exponents<N>(lv, t, ri, xb, all, e, e_full);
    std::vector<float> scratch;
    for (int k : *lv.terms) {
        const Span sp = spans[k];
        const float* e_term = split && !lv.fs->term_without_albedo(size_t(k)) ? e_full : e;
        // The luminance term's scale where the term is filtered, from its variance's rows y - 1
        // to y + 1 (each is read for a few output rows only: a plane of it cost more).
        if (sp.begin < sp.end) {
            const float* v = (*lv.var)[size_t(k)].data();
            inv_sigma_row(v + size_t(std::max(0, y - 1)) * W, v + ri, v + size_t(std::min(H - 1, y + 1)) * W, W, sp.begin,
                          sp.end, lv.sigma_luminance, (*lv.lum_eps)[size_t(k)], il);
        }
        const TermRow r = term_row(lv, k, ri, il, scratch);
        if (lv.copy_outside) pass_through(r, std::min(3, C - 3 * k), xb, xe, sp);
        filter_span<N>(r, t, e_term, xb, sp, (*lv.masks)[size_t(k)] != nullptr, 2 * lv.step, W - 2 * lv.step);
    }
}

}  // namespace

namespace {
// The range a term's estimated variance is held to, relative to the local mean: within
// [(floor m)^2, (cap m)^2]; 0: no bound.
struct VarianceLimits {
    float floor = 0.0f, cap = 0.0f;
};

// A pass whose noise is at least half its light: a 3x3 window of it, nine samples of a
// heavy-tailed distribution (a few bright paths among many dark ones), is far more often
// below its variance than above, and the luminance term then takes noise for edges and
// leaves blotches. Its noise figure is a median's spread, several times below the RMS of
// such noise, so its estimate is held to at least half the cap.
constexpr float kNoisyPass = 0.5f;

VarianceLimits variance_limits(const AtrousParams& p, float noise) {
    VarianceLimits lim;
    if (p.variance_cap <= 0 || noise <= 0) return lim;
    lim.cap = p.variance_cap * noise;
    if (noise >= kNoisyPass) lim.floor = 0.5f * lim.cap;
    return lim;
}

// One row of estimate_luminance_variance: each of the 3x3 taps' feature weight over the row
// (E, 9 W; and E_full after it, for the terms with the albedo term where some leave it out),
// all the taps in one pass, then per term N pixels at a time with the sums in registers.
// The 3x3 taps of one row of the variance estimate: those whose rows lie inside the image.
struct VarianceTaps {
    int n;
    size_t rj[9];
    int dx[9], x0[9], x1[9];
};

// Term k's variance over row y (its ranges; 0 between them), from the taps' weights E (and
// E_full): the moments of each tap's luminance about the centre's, weighted, held within its
// limits.
template <int N>
LF_INLINE void term_variance_row(const std::vector<Buffer>& l, int W, const FeatureStack& fs, const std::vector<VarianceLimits>& limits,
                                 const Span* ranges, int R, std::vector<Buffer>& var, int y, const VarianceTaps& vt,
                                 const float* E, const float* E_full, int k) {
    using V = Vf<N>;
    const int L = int(l.size());
    const size_t ri = size_t(y) * W;
    const bool split = fs.splits_albedo();
    const int nt = vt.n;
    const size_t* rj = vt.rj;
    const int *dxs = vt.dx, *x0s = vt.x0, *x1s = vt.x1;
    const float* E_k = split && !fs.term_without_albedo(size_t(k)) ? E_full : E;
    if (l[size_t(k)].empty()) return;  // no levels: no variance
    const float* lk = l[size_t(k)].data();
    float* v = var[size_t(k)].data() + ri;
    const VarianceLimits lim = size_t(k) < limits.size() ? limits[size_t(k)] : VarianceLimits{};
    // Row y's ranges of term k, 0 between them; in the blocks of N of the whole row, as
    // the vector and scalar sums below differ in the last bit.
    int done = 0;
    for (int g = 0; g < R; ++g) {
        const Span rg = ranges[(size_t(y) * R + g) * L + k];
        if (rg.begin >= rg.end) break;
        const int from = std::max(done, rg.begin / N * N), to = std::min(W, (rg.end + N - 1) / N * N);
        if (from >= to) continue;
        std::fill(v + done, v + from, 0.0f);
        done = to;
        for (int x = from; x < to; x += N) {
            const int n = std::min(N, W - x);
            // The moments of l - c, c the centre's luminance (0 off the mask): the same
            // variance, without the cancellation of E[l^2] - E[l]^2 where it is small.
            V s0{}, s1{}, s2{};
            const V ci = vload_upto<N>(lk + ri + x, n), c = ci < vsplat<V>(kOutside) ? ci : vsplat<V>(0.0f);
            if (n == N && x >= 1 && x + N <= W - 1) {
                for (int t = 0; t < nt; ++t) {
                    const V lj = vload<N>(lk + rj[t] + size_t(x + dxs[t]));
                    const auto set = lj < vsplat<V>(kOutside);  // off the term's mask: no part
                    const V w = set ? vload<N>(E_k + size_t(t) * W + x) : vsplat<V>(0.0f), d = set ? lj - c : vsplat<V>(0.0f);
                    s0 += w;
                    s1 += w * d;
                    s2 += w * d * d;
                }
            } else {
                float a[3][N] = {}, cs[N];
                vstore(cs, c);
                for (int t = 0; t < nt; ++t)
                    for (int i = std::max(x, x0s[t]); i < std::min(x + n, x1s[t]); ++i) {
                        const float lj = lk[rj[t] + size_t(i + dxs[t])];
                        const bool set = lj < kOutside;
                        const float w = set ? E_k[size_t(t) * W + size_t(i)] : 0.0f, d = set ? lj - cs[i - x] : 0.0f;
                        a[0][i - x] += w;
                        a[1][i - x] += w * d;
                        a[2][i - x] += w * d * d;
                    }
                s0 = vload<N>(a[0]), s1 = vload<N>(a[1]), s2 = vload<N>(a[2]);
            }
            const V inv = s0 > vsplat<V>(0.0f) ? vsplat<V>(1.0f) / s0 : vsplat<V>(0.0f);  // 0: nothing on the mask
            const V md = s1 * inv, d = s2 * inv - md * md, m = c + md;
            V out = d > vsplat<V>(0.0f) ? d : vsplat<V>(0.0f);
            // No more than the noise measured in the term, at this pixel's level: the window's
            // variance also holds the signal's own variation.
            if (lim.cap > 0) {
                const V c = lim.cap * lim.cap * m * m;
                out = out < c ? out : c;
            }
            if (lim.floor > 0) {
                const V f = lim.floor * lim.floor * m * m;
                out = out > f ? out : f;
            }
            vstore_upto(v + x, out, n);
        }
    }
    std::fill(v + done, v + W, 0.0f);
}

template <int N>
LF_INLINE void variance_row(const std::vector<Buffer>& l, int W, int H, const FeatureStack& fs, const std::vector<VarianceLimits>& limits,
                  const Span* ranges, int R, std::vector<Buffer>& var, int y, float* E) {
    using V = Vf<N>;
    const int L = int(l.size());
    const size_t ri = size_t(y) * W;
    const bool split = fs.splits_albedo();
    float* const E_full = split ? E + 9 * size_t(W) : E;
    int nt = 0;
    size_t rj[9] = {};
    int dxs[9] = {}, x0s[9] = {}, x1s[9] = {};
    for (int dy = -1; dy <= 1; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= H) continue;
        for (int dx = -1; dx <= 1; ++dx, ++nt) {
            rj[nt] = size_t(yy) * W, dxs[nt] = dx, x0s[nt] = std::max(0, -dx), x1s[nt] = std::min(W, W - dx);
        }
    }
    // Where every tap reaches (1 <= x < W - 1), all the taps at once, a block at a time
    // (split_albedo_taps, for the usual feature planes); each tap on its own elsewhere.
    const bool fused = W > 2 && with_feature_planes(fs, split, [&](auto P, auto first) LF_LAMBDA_INLINE {
        size_t cj[9];
        for (int t = 0; t < nt; ++t) cj[t] = rj[t] + size_t(dxs[t]);
        auto block = [&](int x, int m) LF_LAMBDA_INLINE {
            auto zero = [](int) LF_LAMBDA_INLINE { return V{}; };
            auto store = [&](int t, const V& f, const V& f_full) LF_LAMBDA_INLINE {
                vstore_upto(E + size_t(t) * W + size_t(x), vexp_neg(-f), m);
                if constexpr (decltype(first)::value > 0) vstore_upto(E_full + size_t(t) * W + size_t(x), vexp_neg(-f_full), m);
            };
            split_albedo_taps<N, decltype(P)::value, decltype(first)::value>(fs, ri, cj, nt, x, m, zero, store);
        };
        for_blocks<N>(1, W - 1, block);
    });
    for (int t = 0; t < nt; ++t) {
        float* e = E + size_t(t) * W;
        float* ef = E_full + size_t(t) * W;
        const Span left = fused ? Span{x0s[t], 1} : Span{x0s[t], x1s[t]};
        const Span right = fused ? Span{W - 1, x1s[t]} : Span{x1s[t], x1s[t]};
        for (auto [b, en] : {left, right}) {
            for (int x = b; x < en; ++x) e[x] = 0.0f;
            split_albedo<N>(e, ef, fs, split, ri, rj[t], dxs[t], b, en);
            for (int x = b; x < en; ++x) e[x] = fast_exp_neg(-e[x]);
            if (split)
                for (int x = b; x < en; ++x) ef[x] = fast_exp_neg(-ef[x]);
        }
    }
    const VarianceTaps vt{nt, {rj[0], rj[1], rj[2], rj[3], rj[4], rj[5], rj[6], rj[7], rj[8]},
                          {dxs[0], dxs[1], dxs[2], dxs[3], dxs[4], dxs[5], dxs[6], dxs[7], dxs[8]},
                          {x0s[0], x0s[1], x0s[2], x0s[3], x0s[4], x0s[5], x0s[6], x0s[7], x0s[8]},
                          {x1s[0], x1s[1], x1s[2], x1s[3], x1s[4], x1s[5], x1s[6], x1s[7], x1s[8]}};
    for (int k = 0; k < L; ++k) term_variance_row<N>(l, W, fs, limits, ranges, R, var, y, vt, E, E_full, k);
}

// Per-pixel variance of each term's luminance plane l[k] (W x H), estimated from the image
// itself (Cycles writes none): the variance over a 3x3 window weighted by how well each
// pixel's features match the centre's, as SVGF estimates it spatially where it has no
// temporal history, held within term k's limits[k].
// A luminance of kOutside marks a pixel off the term's mask: it takes no part in any window.
// Computed where `ranges` (variance_ranges) reach, 0 elsewhere.
std::vector<Buffer> estimate_luminance_variance(const std::vector<Buffer>& l, int W, int H, const FeatureStack& fs,
                                                const std::vector<VarianceLimits>& limits, const std::vector<Span>& ranges) {
    const int R = (W + kSegment - 1) / kSegment;
    const int L = int(l.size());
    std::vector<Buffer> var;
    for (int k = 0; k < L; ++k) var.emplace_back(l[size_t(k)].size());
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        Buffer E(size_t(W) * 9 * (fs.splits_albedo() ? 2 : 1));
        for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
            for (int y = rg.begin(); y < rg.end(); ++y)
                variance_row<decltype(lanes)::value>(l, W, H, fs, limits, ranges.data(), R, var, y, E.data());
        });
    });
    return var;
}

// Each term's luminance variance: measured where `variances` gives it (copied), else
// estimated from its neighbourhood where its levels reach (none is estimated for a term
// that was measured). A term without a luminance plane (no levels) gets none.
std::vector<Buffer> term_variances(const std::vector<Buffer>& l, int W, int H, const FeatureStack& fs,
                                   const std::vector<VarianceLimits>& limits, const std::vector<Span>& spans,
                                   const std::function<int(int)>& levels_of, const std::vector<const float*>& variances) {
    auto measured = [&](int k) { return size_t(k) < variances.size() ? variances[size_t(k)] : nullptr; };
    const int L = int(l.size());
    bool estimate = false;
    for (int k = 0; k < L; ++k) estimate = estimate || (!measured(k) && levels_of(k) > 0);
    std::vector<Buffer> var;
    if (estimate) {
        var = estimate_luminance_variance(l, W, H, fs, limits, variance_ranges(spans, W, H, [&](int k) {
            return measured(k) ? 0 : levels_of(k);
        }));
    } else {
        for (int k = 0; k < L; ++k) var.emplace_back(l[size_t(k)].size());
    }
    for (int k = 0; k < L; ++k)
        if (const float* v = measured(k); v && !var[size_t(k)].empty())
            parallel_chunks(var[size_t(k)].size(), size_t(W), [&](size_t b, size_t e) { std::copy(v + b, v + e, var[size_t(k)].data() + b); });
    return var;
}

}  // namespace

namespace {

// Each term's luminance (off its mask kOutside, so that no tap there counts), for the
// luminance terms' scale, the variance and level 0; and the luminance term's e, from the
// mean over the mask's pixels. A term of no levels, which passes through, gets none.
void luminance_of_terms(const Image& color, const std::vector<const unsigned char*>& masks,
                        const std::function<int(int)>& levels_of, std::vector<Buffer>& l, std::vector<float>& lum_eps) {
    for (int k = 0; k < stack_terms(color); ++k) {
        double mean = 0.0;
        l.push_back(levels_of(k) > 0 ? term_luminance(color, k, masks[size_t(k)], kOutside, mean) : Buffer());
        lum_eps.push_back(1e-6f * float(std::max(mean, 1e-30)));
    }
}

// The depth term's denominators 1 / (s_z |grad z_p| + e) per pixel (central differences of
// log depth, clamped across a miss); empty without depth or with the term off.
Buffer depth_scale(const Buffer& ld, int W, int H, float sigma_depth) {
    Buffer inv_z;
    if (ld.empty() || sigma_depth <= 0) return inv_z;
    inv_z.resize(size_t(W) * H);
    tbb::parallel_for(0, H, [&](int y) {
        const float* up = ld.data() + size_t(std::max(0, y - 1)) * W;
        const float* mid = ld.data() + size_t(y) * W;
        const float* dn = ld.data() + size_t(std::min(H - 1, y + 1)) * W;
        for (int x = 0; x < W; ++x) {
            float gx = 0.5f * std::abs(mid[std::min(W - 1, x + 1)] - mid[std::max(0, x - 1)]);
            float gy = 0.5f * std::abs(dn[x] - up[x]);
            gx = std::min(gx, 10.0f), gy = std::min(gy, 10.0f);  // across a miss
            inv_z[size_t(y) * W + x] = 1.0f / (sigma_depth * std::max(gx, gy) + 1e-3f);
        }
    });
    return inv_z;
}

// The taps' kernel weights (log2) and depth distances of a level.
void level_taps(Level& lv) {
    for (int ty = -2; ty <= 2; ++ty)
        for (int tx = -2; tx <= 2; ++tx) {
            lv.log2h[(ty + 2) * 5 + tx + 2] = std::log2(kB3[tx + 2] * kB3[ty + 2]);
            lv.inv_dist[(ty + 2) * 5 + tx + 2] = 1.0f / (float(lv.step) * std::sqrt(float(tx * tx + ty * ty)) + 1e-6f);
        }
}

// Every output row of a level. The rows of a segment are visited a step apart (y, y + step,
// ...), so that four of the five rows an output row's taps read were read for the row before
// it and are still in cache; in plain order they would be read again only `step` rows later.
// Each task is a run of such rows in one segment; every pixel is computed the same in any order.
void run_level(const Level& lv) {
    const int W = lv.cur->width, H = lv.cur->height, step = lv.step;
    const int segments = (W + kSegment - 1) / kSegment, chains = std::min(step, H);
    constexpr int kRun = 32;  // output rows per task
    const int runs = ((H + chains - 1) / chains + kRun - 1) / kRun;
    tbb::parallel_for(tbb::blocked_range<int>(0, segments * chains * runs), [&](const tbb::blocked_range<int>& rg) {
        Buffer e(size_t(kSegment) * 25 * (lv.fs->splits_albedo() ? 2 : 1));
        Buffer il(static_cast<size_t>(W));  // one row's luminance-term scale
        for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
            for (int task = rg.begin(); task < rg.end(); ++task) {
                const int seg = task % segments, chain = task / segments % chains, run = task / (segments * chains);
                const int xb = seg * kSegment, xe = std::min(W, xb + kSegment);
                for (int y = chain + run * kRun * chains, i = 0; y < H && i < kRun; y += chains, ++i)
                    atrous_segment<decltype(lanes)::value>(lv, y, xb, xe, e.data(), il.data());
            }
        });
    });
}

// The terms still filtered at `level`, with their luminance for it: the previous level wrote
// it with its output (RGB terms), else it is computed from `cur`; and where the next level's
// luminance goes.
std::vector<int> start_level(int level, const Image& cur, const std::vector<const unsigned char*>& masks,
                             const std::function<int(int)>& levels_of, std::vector<Buffer>& l, std::vector<Buffer>& l_next) {
    std::vector<int> active;
    for (int k = 0; k < stack_terms(cur); ++k) {
        if (level >= levels_of(k)) continue;  // done: its planes stay where its last level wrote them
        active.push_back(k);
        if (level > 0 && !l_next[size_t(k)].empty()) std::swap(l[size_t(k)], l_next[size_t(k)]);
        else if (level > 0) l[size_t(k)] = term_luminance(cur, k, masks[size_t(k)], kOutside);
        if (level + 1 < levels_of(k) && cur.channels - 3 * k >= 3 && l_next[size_t(k)].empty()) l_next[size_t(k)].resize(cur.pixels());
    }
    return active;
}

// The terms that stopped before the last level (auto) into the output, once.
void gather_results(Image& out, const std::vector<const Image*>& done_in) {
    const int C = out.channels;
    for (size_t k = 0; k < done_in.size(); ++k)
        if (done_in[k] != &out)
            for (int c = 3 * int(k); c < std::min(C, 3 * int(k) + 3); ++c) {
                const float* from = done_in[k]->plane(c);
                float* to = out.plane(c);
                parallel_chunks(out.pixels(), size_t(out.width), [&](size_t b, size_t e) { std::copy(from + b, from + e, to + b); });
            }
}

// atrous, reading `input`; where `consumed` is given (it is `input`), its planes are taken for
// the second of the stacks the levels write in turn.
void atrous_levels(const Image& input, Image* consumed, const FeatureStack& fs, const Buffer& ld, const AtrousParams& p,
                   Image& dst, const ProgressSink& progress, const std::vector<int>& term_levels,
                   const std::vector<float>& term_noise, const std::vector<const unsigned char*>& term_masks,
                   const std::vector<const float*>& variances) {
    // Level 0 reads the input; the levels then write into two stacks in turn. A consumed input
    // is the second: level 1 writes over it, where what passes through (the input) is already.
    Image buf[2];
    if (consumed) buf[1] = std::move(*consumed);
    const Image& color = consumed ? buf[1] : input;
    const int W = color.width, H = color.height, C = color.channels, L = stack_terms(color);
    std::vector<const unsigned char*> masks(static_cast<size_t>(L), nullptr);
    for (int k = 0; k < L && size_t(k) < term_masks.size(); ++k) masks[size_t(k)] = term_masks[size_t(k)];
    std::vector<VarianceLimits> limits;
    for (float noise : term_noise) limits.push_back(variance_limits(p, noise));
    std::vector<Buffer> l, l_next(static_cast<size_t>(L)), var_next;
    std::vector<float> lum_eps;
    const std::function<int(int)> levels_of = [&](int k) { return size_t(k) < term_levels.size() ? term_levels[size_t(k)] : p.levels; };
    luminance_of_terms(color, masks, levels_of, l, lum_eps);
    const std::vector<Span> spans = mask_spans(masks, W, H);
    std::vector<Buffer> var = term_variances(l, W, H, fs, limits, spans, levels_of, variances);
    // Not a copy of var: that is a serial memcpy each.
    for (int k = 0; k < L; ++k) var_next.emplace_back(levels_of(k) > 0 ? color.pixels() : 0);
    const Buffer inv_z = depth_scale(ld, W, H, p.sigma_depth);
    int max_levels = 0;
    for (int k = 0; k < L; ++k) max_levels = std::max(max_levels, levels_of(k));
    // Where each term's result is: the input (no levels), or the stack its last level wrote.
    std::vector<const Image*> done_in(static_cast<size_t>(L), &color);
    const Image* cur = &color;
    Image* next = &buf[0];
    for (int level = 0; level < max_levels; ++level) {
        std::vector<unsigned char> last(static_cast<size_t>(L));
        for (int k = 0; k < L; ++k) last[size_t(k)] = level + 1 >= levels_of(k);
        if (next->empty()) *next = Image::uninitialized(W, H, C);
        const std::vector<int> active = start_level(level, *cur, masks, levels_of, l, l_next);
        Level lv{.cur = cur, .next = next, .fs = &fs, .ld = &ld, .inv_z = &inv_z, .l = &l, .var = &var,
                 .sigma_luminance = p.sigma_luminance, .lum_eps = &lum_eps, .var_next = &var_next, .terms = &active,
                 .masks = &masks, .l_next = level + 1 < max_levels ? &l_next : nullptr,
                 .copy_outside = level < (consumed ? 1 : 2), .step = 1 << level, .last = &last, .spans = spans.data(),
                 .log2h = {}, .inv_dist = {}};
        level_taps(lv);
        run_level(lv);
        for (int k : active) done_in[size_t(k)] = next, std::swap(var[size_t(k)], var_next[size_t(k)]);
        cur = next;
        next = next == &buf[0] ? &buf[1] : &buf[0];
        progress.report(double(level + 1) / max_levels);
    }
    if (max_levels == 0) {  // every term as is (a consumed input's stack may be the output too)
        dst = consumed ? std::move(buf[1]) : color;
        return;
    }
    // A consumed input gathers into its own planes, which hold the terms that pass through
    // already: the other stack's planes of those terms are never touched (never faulted in).
    Image& out = consumed || cur == &buf[1] ? buf[1] : buf[0];
    gather_results(out, done_in);
    dst = std::move(out);
}
}  // namespace

void atrous(const Image& color, const FeatureStack& fs, const Buffer& ld, const AtrousParams& p, Image& dst,
            const ProgressSink& progress, const std::vector<int>& term_levels, const std::vector<float>& term_noise,
            const std::vector<const unsigned char*>& masks, const std::vector<const float*>& variances) {
    atrous_levels(color, nullptr, fs, ld, p, dst, progress, term_levels, term_noise, masks, variances);
}

void atrous(Image&& color, const FeatureStack& fs, const Buffer& ld, const AtrousParams& p, Image& dst,
            const ProgressSink& progress, const std::vector<int>& term_levels, const std::vector<float>& term_noise,
            const std::vector<const unsigned char*>& masks, const std::vector<const float*>& variances) {
    atrous_levels(color, &color, fs, ld, p, dst, progress, term_levels, term_noise, masks, variances);
}

}  // namespace lf
