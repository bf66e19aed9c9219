#include "filters/separable.h"

#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>

#include "simd/vec.h"

namespace lf {
namespace {

// The x range [begin, end) of a row where a pass's output is needed; the rest is written 0.
struct Span {
    int begin, end;
};

// The planes of one 1-D pass over a stack of L terms (C channels): colour (times the mask),
// and the mask, shared (1 plane) or per term (L planes), or none; out: C colour planes, and
// L mask planes when there is a mask.
struct PassPlanes {
    std::vector<const float*> color, mask;
    std::vector<float*> out_color, out_mask;
    const ColourFeatures* lum = nullptr;  // per-term colour features, or empty
    bool premultiply = false;        // colour taps weighted by the mask too (the first pass)
    // Composite (the manifold's last pass): instead of writing out_color/out_mask, add
    // weight * result to comp_color and weight to comp_norm where the filtered mask is not 0.
    const float* comp_weight = nullptr;
    std::vector<float*> comp_color, comp_norm;
};

// One tap of one RGB term over n pixels: the weight exp(-(e + ((l_i - l_j) s_i)^2)) (kColour,
// s_i = 1 without a scale si; else the shared weight w), the weight sums, the mask sums
// (kMask), the colour sums (times the mask, kPremultiply: the first pass of a masked
// filter). A function of its own so that __restrict (distinct planes) lets each variant
// vectorise as one loop.
template <bool kColour, bool kMask, bool kPremultiply = false>
__attribute__((always_inline)) inline void accumulate_tap(
    float* __restrict wsum, float* __restrict msum, float* __restrict a0, float* __restrict a1,
    float* __restrict a2, const float* __restrict e, const float* __restrict w, const float* __restrict li,
    const float* __restrict lj, const float* __restrict si, const float* __restrict m, const float* __restrict s0,
    const float* __restrict s1, const float* __restrict s2, int n) {
    for (int i = 0; i < n; ++i) {
        float wi;
        if constexpr (kColour) {
            const float t = si ? (li[i] - lj[i]) * si[i] : li[i] - lj[i];
            wi = fast_exp_neg(-(e[i] + t * t));
        } else {
            wi = w[i];
        }
        wsum[i] += wi;
        if constexpr (kMask) msum[i] += wi * m[i];
        if constexpr (kPremultiply) wi *= m[i];
        a0[i] += wi * s0[i];
        a1[i] += wi * s1[i];
        a2[i] += wi * s2[i];
    }
}

// The manifold's composite of one row's sums (acc, as pass_row lays them out): where the
// slice's weight and its filtered mask are not 0, adds weight * result to comp_color and the
// weight to comp_norm.
inline void composite_row(const PassPlanes& pp, int C, int W, size_t row, int xs, int xe, const float* acc) {
    const int L = (C + 2) / 3;
    const float* wk = pp.comp_weight + row;
    for (int k = 0; k < L; ++k) {
        const float* wsum = acc + size_t(W) * (C + L + k);
        const float* msum = acc + size_t(W) * (C + k);
        float* norm = pp.comp_norm[size_t(k)] + row;
        for (int x = xs; x < xe; ++x) norm[x] += wk[x] > 0.0f && msum[x] / wsum[x] > 1e-20f ? wk[x] : 0.0f;
        for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) {
            const float* a = acc + size_t(W) * c;
            float* o = pp.comp_color[size_t(c)] + row;
            for (int x = xs; x < xe; ++x)
                if (wk[x] > 0.0f && msum[x] / wsum[x] > 1e-20f) o[x] += wk[x] * (msum[x] > 1e-30f ? a[x] / msum[x] : 0.0f);
        }
    }
}

// One row's normalised result from its sums: colour over the weights (over the masked weights
// for a normalised masked pass), and the filtered mask.
inline void write_row(const PassPlanes& pp, int C, int W, size_t row, int xs, int xe, bool normalise, const float* acc) {
    const int L = (C + 2) / 3;
    const bool masked = !pp.mask.empty();
    for (int k = 0; k < L; ++k) {
        const float* wsum = acc + size_t(W) * (C + L + k);
        const float* msum = acc + size_t(W) * (C + k);
        for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) {
            const float* a = acc + size_t(W) * c;
            float* o = pp.out_color[size_t(c)] + row;
            if (normalise && masked)
                for (int x = xs; x < xe; ++x) o[x] = msum[x] > 1e-30f ? a[x] / msum[x] : 0.0f;
            else
                for (int x = xs; x < xe; ++x) o[x] = a[x] / wsum[x];
        }
        if (!masked) continue;
        float* om = pp.out_mask[size_t(k)] + row;
        for (int x = xs; x < xe; ++x) om[x] = msum[x] / wsum[x];
    }
}

// One row of a 1-D pass along x (horizontal) or y. Each tap's feature exponent is computed
// once; each term adds its colour term. Horizontal: sums relative to the term's weight sum
// (values stay in range); vertical (normalise): colour over the filtered mask.
template <int N>
LF_INLINE void pass_row(const PassPlanes& pp, int C, int W, int H, const FeatureStack& fs, int r, float inv2sd2,
              bool horizontal, bool normalise, int y, Span span, float* ef, float* w_plain, float* acc,
              float* ef_full, float* w_full) {
    const int L = (C + 2) / 3, xs = span.begin, xe = span.end;
    const bool split = fs.splits_albedo();  // ef_full, w_full: the terms with the albedo term
    const bool per_layer = !pp.lum->empty(), masked = !pp.mask.empty();
    const size_t row = size_t(y) * W;
    for (float* o : pp.out_color) std::fill(o + row, o + row + xs, 0.0f), std::fill(o + row + std::max(xs, xe), o + row + W, 0.0f);
    for (float* o : pp.out_mask) std::fill(o + row, o + row + xs, 0.0f), std::fill(o + row + std::max(xs, xe), o + row + W, 0.0f);
    if (xs >= xe) return;
    // acc: C colour sums, then L mask sums, then L weight sums.
    std::fill(acc, acc + size_t(W) * (C + 2 * L), 0.0f);
    for (int d = -r; d <= r; ++d) {
        const int dx = horizontal ? d : 0, yy = horizontal ? y : y + d;
        if (yy < 0 || yy >= H) continue;
        const int x0 = std::max(xs, -dx), x1 = std::min(xe, W - dx);
        if (x0 >= x1) continue;
        const size_t ri = row, rj = size_t(yy) * W;
        const float spatial = float(d * d) * inv2sd2;
        for (int x = x0; x < x1; ++x) ef[x] = spatial;
        split_albedo<N>(ef, ef_full, fs, split, ri, rj, dx, x0, x1);
        if (!per_layer)
            for (int x = x0; x < x1; ++x) w_plain[x] = fast_exp_neg(-ef[x]);
        if (!per_layer && split)
            for (int x = x0; x < x1; ++x) w_full[x] = fast_exp_neg(-ef_full[x]);
        for (int k = 0; k < L; ++k) {
            const bool full = split && !fs.term_without_albedo(size_t(k));
            float* const w = full ? w_full : w_plain;
            const float* const ef_k = full ? ef_full : ef;
            float* wsum = acc + size_t(W) * (C + L + k);
            float* msum = acc + size_t(W) * (C + k);
            const float* m = masked ? pp.mask[std::min(size_t(k), pp.mask.size() - 1)] + rj : nullptr;
            const int nc = std::min(3, C - 3 * k), n = x1 - x0;
            if (nc == 3) {
                const float* lc = per_layer ? pp.lum->planes[size_t(k)].data() : nullptr;
                const float* sc = per_layer ? pp.lum->scale_of(size_t(k)) : nullptr;
                const size_t o = rj + size_t(x0 + dx);
                float* a = acc + size_t(W) * 3 * k + x0;
                const float *li = lc ? lc + ri + x0 : nullptr, *lj = lc ? lc + o : nullptr, *si = sc ? sc + ri + x0 : nullptr;
                const float* mj = m ? m + x0 + dx : nullptr;
                const float *s0 = pp.color[size_t(3 * k)] + o, *s1 = pp.color[size_t(3 * k + 1)] + o,
                            *s2 = pp.color[size_t(3 * k + 2)] + o;
                float *ws = wsum + x0, *ms = msum + x0, *a1 = a + W, *a2 = a + 2 * size_t(W);
                if (per_layer && masked && pp.premultiply)
                    accumulate_tap<true, true, true>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                else if (per_layer && masked)
                    accumulate_tap<true, true>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                else if (per_layer)
                    accumulate_tap<true, false>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                else if (masked && pp.premultiply)
                    accumulate_tap<false, true, true>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                else if (masked)
                    accumulate_tap<false, true>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                else
                    accumulate_tap<false, false>(ws, ms, a, a1, a2, ef_k + x0, w + x0, li, lj, si, mj, s0, s1, s2, n);
                continue;
            }
            // A term of fewer channels (a stack that is not RGB).
            if (per_layer) {
                const float* li = pp.lum->planes[size_t(k)].data() + ri;
                const float* lj = pp.lum->planes[size_t(k)].data() + rj;
                const float* si = pp.lum->scale_of(size_t(k));
                for (int x = x0; x < x1; ++x) {
                    const float t = si ? (li[x] - lj[x + dx]) * si[ri + size_t(x)] : li[x] - lj[x + dx];
                    w[x] = fast_exp_neg(-(ef_k[x] + t * t));
                }
            }
            for (int x = x0; x < x1; ++x) {
                wsum[x] += w[x];
                if (m) msum[x] += w[x] * m[x + dx];
                if (m && pp.premultiply) w[x] *= m[x + dx];
            }
            for (int c = 3 * k; c < C; ++c) {
                const float* src = pp.color[size_t(c)] + rj;
                float* a = acc + size_t(W) * c;
                for (int x = x0; x < x1; ++x) a[x] += w[x] * src[x + dx];
            }
        }
    }
    if (pp.comp_weight) composite_row(pp, C, W, row, xs, xe, acc);  // the manifold's composite (masked, vertical)
    else write_row(pp, C, W, row, xs, xe, normalise, acc);
}

// The block form of pass_row, for stacks of RGB terms with a colour term (the usual case):
// each tap's spatial and feature exponent over a row segment first (e, kSegment per tap),
// then per term N pixels at a time (vec.h) with the sums in registers across the taps.
// The same weights and sums, tap by tap in the same order, as pass_row.
constexpr int kSegment = 256;

// The taps of one row of a pass (kept between rows, so that a row allocates nothing).
struct PassTaps {
    int n = 0;
    std::vector<size_t> rj;
    std::vector<int> dx, x0, x1;
    std::vector<float> spatial;  // the tap's spatial exponent d^2 / (2 sigma_s^2)
};

// The sums of one term's taps for the pixels [x, x + n) of the segment at xb.
template <int N>
struct Sums {
    Vf<N> a0{}, a1{}, a2{}, ws{}, ms{};
};

template <int N, bool kMask, bool kPremultiply>
LF_INLINE void block_sums(Sums<N>& s, const PassTaps& t, const float* e, int xb, int x,
                                                      const float* lum, const float* scale, size_t ri, const float* m,
                                                      const float* s0, const float* s1, const float* s2) {
    using V = Vf<N>;
    const V li = vload<N>(lum + ri + x);
    const V si = scale ? vload<N>(scale + ri + x) : vsplat<V>(1.0f);
    for (int k = 0; k < t.n; ++k) {
        const size_t o = t.rj[size_t(k)] + size_t(x + t.dx[size_t(k)]);
        const V d = (li - vload<N>(lum + o)) * si;
        V w = vexp_neg(-(d * d) - vload<N>(e + size_t(k) * kSegment + (x - xb)));
        s.ws += w;
        if constexpr (kMask) {
            const V mj = vload<N>(m + o);
            s.ms += w * mj;
            if constexpr (kPremultiply) w *= mj;
        }
        s.a0 += w * vload<N>(s0 + o);
        s.a1 += w * vload<N>(s1 + o);
        s.a2 += w * vload<N>(s2 + o);
    }
}

// The manifold's composite for one block of n <= N pixels at i of term l: where the pixel
// is in the manifold slice (weight wk > 0) and the term covers it (ms / ws > 1e-20), its
// weight into the norm and its weighted colour into the sums. A full block is vector code
// without a branch: a select there tests one comparison, because GCC 12 lowers a select on
// the & of two comparisons, or on one joined from two paths, to a branch per lane.
template <int N>
LF_INLINE void composite_block(const PassPlanes& pp, const Sums<N>& s, int l, size_t i, int n) {
    using V = Vf<N>;
    const V* a[3] = {&s.a0, &s.a1, &s.a2};
    float* norm = pp.comp_norm[size_t(l)] + i;
    if (n == N) {
        const V wk = vload<N>(pp.comp_weight + i);
        const V on = (wk > vsplat<V>(0.0f) ? vsplat<V>(1.0f) : vsplat<V>(0.0f)) *
                     (s.ms / s.ws > vsplat<V>(1e-20f) ? vsplat<V>(1.0f) : vsplat<V>(0.0f));
        vstore(norm, vload<N>(norm) + (on > 0.0f ? wk : vsplat<V>(0.0f)));
        for (int c = 0; c < 3; ++c) {
            float* o = pp.comp_color[size_t(3 * l + c)] + i;
            const V v = s.ms > vsplat<V>(1e-30f) ? *a[c] / s.ms : vsplat<V>(0.0f);
            const V prev = vload<N>(o);
            vstore(o, on > 0.0f ? prev + wk * v : prev);
        }
        return;
    }
    float ms[N], ws[N], ac[3][N];
    vstore(ms, s.ms), vstore(ws, s.ws);
    for (int c = 0; c < 3; ++c) vstore(ac[c], *a[c]);
    for (int j = 0; j < n; ++j) {
        const float wk = pp.comp_weight[i + size_t(j)];
        if (!(wk > 0.0f && ms[j] / ws[j] > 1e-20f)) continue;
        norm[j] += wk;
        for (int c = 0; c < 3; ++c) pp.comp_color[size_t(3 * l + c)][i + size_t(j)] += wk * (ms[j] > 1e-30f ? ac[c][j] / ms[j] : 0.0f);
    }
}

// The same for n <= N pixels where some taps fall outside the image: tap by tap, over the
// pixels each reaches, into lanes.
template <int N>
LF_INLINE void border_sums(Sums<N>& s, const PassTaps& t, const float* e, int xb, int x, int n,
                                                       const float* lum, const float* scale, size_t ri, const float* m, bool premultiply,
                                                       const float* s0, const float* s1, const float* s2) {
    float a[5][N] = {};
    for (int k = 0; k < t.n; ++k) {
        const int b = std::max(x, t.x0[size_t(k)]), en = std::min(x + n, t.x1[size_t(k)]);
        for (int i = b; i < en; ++i) {
            const size_t o = t.rj[size_t(k)] + size_t(i + t.dx[size_t(k)]);
            const float d = (lum[ri + size_t(i)] - lum[o]) * (scale ? scale[ri + size_t(i)] : 1.0f);
            float w = fast_exp_neg(-(e[size_t(k) * kSegment + (i - xb)] + d * d));
            a[3][i - x] += w;
            if (m) {
                a[4][i - x] += w * m[o];
                if (premultiply) w *= m[o];
            }
            a[0][i - x] += w * s0[o];
            a[1][i - x] += w * s1[o];
            a[2][i - x] += w * s2[o];
        }
    }
    s.a0 = vload<N>(a[0]), s.a1 = vload<N>(a[1]), s.a2 = vload<N>(a[2]), s.ws = vload<N>(a[3]), s.ms = vload<N>(a[4]);
}

// A shared mask (a manifold slice) leaves parts of a row with nothing to do: where the
// horizontal taps of a block see no mask (its sums and output are 0), and where the
// composite's weight is 0 on a whole block (it adds nothing). empty(x, n): the n pixels at x.
struct EmptyBlocks {
    const PassPlanes& pp;
    int W, r;
    size_t ri;
    const float* shared_mask;
    std::vector<int> set_before;  // set_before[x]: mask pixels set in [0, x) of the row
    EmptyBlocks(const PassPlanes& p, int width, int radius, bool horizontal, size_t row)
        : pp(p), W(width), r(radius), ri(row),
          shared_mask(!p.mask.empty() && p.mask.size() == 1 && p.premultiply && horizontal ? p.mask[0] + row : nullptr) {
        if (!shared_mask) return;
        set_before.assign(size_t(W) + 1, 0);
        for (int x = 0; x < W; ++x) set_before[size_t(x) + 1] = set_before[size_t(x)] + (shared_mask[x] != 0.0f);
    }
    bool operator()(int x, int n) const {
        if (shared_mask) {
            const int b = std::max(0, x - r), en = std::min(W, x + n + r);
            return set_before[size_t(en)] == set_before[size_t(b)];
        }
        if (pp.comp_weight) {
            for (int i = x; i < x + n; ++i)
                if (pp.comp_weight[ri + size_t(i)] > 0.0f) return false;
            return true;
        }
        return false;
    }
};

// The taps of one output row of a pass whose rows lie inside the image: offsets, the x range
// where each lies inside the image, and the spatial part of its exponent.
inline void collect_pass_taps(PassTaps& t, int W, int H, int r, float inv2sd2, bool horizontal, int y) {
    t.n = 0;
    t.rj.clear(), t.dx.clear(), t.x0.clear(), t.x1.clear(), t.spatial.clear();
    for (int d = -r; d <= r; ++d) {
        const int dx = horizontal ? d : 0, yy = horizontal ? y : y + d;
        if (yy < 0 || yy >= H) continue;
        t.rj.push_back(size_t(yy) * W), t.dx.push_back(dx);
        t.x0.push_back(std::max(0, -dx)), t.x1.push_back(std::min(W, W - dx));
        t.spatial.push_back(float(d * d) * inv2sd2);
        ++t.n;
    }
}

template <int N>
LF_INLINE void pass_row_blocks(const PassPlanes& pp, int C, int W, int H, const FeatureStack& fs, int r, float inv2sd2,
                     bool horizontal, bool normalise, int y, Span span, float* e, PassTaps& t) {
    const int L = C / 3, xs = span.begin, xe = span.end;
    const bool masked = !pp.mask.empty();
    const size_t ri = size_t(y) * W;
    for (float* o : pp.out_color) std::fill(o + ri, o + ri + xs, 0.0f), std::fill(o + ri + std::max(xs, xe), o + ri + W, 0.0f);
    for (float* o : pp.out_mask) std::fill(o + ri, o + ri + xs, 0.0f), std::fill(o + ri + std::max(xs, xe), o + ri + W, 0.0f);
    if (xs >= xe) return;
    collect_pass_taps(t, W, H, r, inv2sd2, horizontal, y);
    // Pixels whose taps all lie inside the image, along x.
    const int inner_b = horizontal ? r : 0, inner_e = horizontal ? W - r : W;
    const EmptyBlocks empty(pp, W, r, horizontal, ri);
    using V = Vf<N>;
    // The terms with the albedo term read e_full (split_albedo), the others e.
    const bool split = fs.splits_albedo();
    float* e_full = split ? e + size_t(t.n) * kSegment : e;
    for (int xb = xs; xb < xe; xb += kSegment) {
        const int xend = std::min(xe, xb + kSegment);
        for (int k = 0; k < t.n; ++k) {
            const int x0 = std::max(xb, t.x0[size_t(k)]), x1 = std::min(xend, t.x1[size_t(k)]);
            float* ek = e + size_t(k) * kSegment;  // ek[x - xb] for x in the segment
            for (int x = x0; x < x1; ++x) ek[x - xb] = t.spatial[size_t(k)];
            split_albedo<N>(ek, e_full + size_t(k) * kSegment, fs, split, ri + size_t(xb), t.rj[size_t(k)] + size_t(xb),
                            t.dx[size_t(k)], x0 - xb, x1 - xb);
        }
        for (int l = 0; l < L; ++l) {
            const float* e_layer = split && !fs.term_without_albedo(size_t(l)) ? e_full : e;
            const float* lum = pp.lum->planes[size_t(l)].data();
            const float* scale = pp.lum->scale_of(size_t(l));
            const float* m = masked ? pp.mask[std::min(size_t(l), pp.mask.size() - 1)] : nullptr;
            const float *s0 = pp.color[size_t(3 * l)], *s1 = pp.color[size_t(3 * l + 1)], *s2 = pp.color[size_t(3 * l + 2)];
            for (int x = xb; x < xend; x += N) {
                const int n = std::min(N, xend - x);
                if (empty(x, n)) {
                    if (pp.comp_weight) continue;
                    for (int c = 0; c < 3; ++c) std::fill_n(pp.out_color[size_t(3 * l + c)] + ri + x, n, 0.0f);
                    std::fill_n(pp.out_mask[size_t(l)] + ri + x, n, 0.0f);
                    continue;
                }
                Sums<N> s;
                if (n == N && x >= inner_b && x + N <= inner_e) {
                    if (masked && pp.premultiply) block_sums<N, true, true>(s, t, e_layer, xb, x, lum, scale, ri, m, s0, s1, s2);
                    else if (masked) block_sums<N, true, false>(s, t, e_layer, xb, x, lum, scale, ri, m, s0, s1, s2);
                    else block_sums<N, false, false>(s, t, e_layer, xb, x, lum, scale, ri, m, s0, s1, s2);
                } else {
                    border_sums(s, t, e_layer, xb, x, n, lum, scale, ri, m, pp.premultiply, s0, s1, s2);
                }
                const V* a[3] = {&s.a0, &s.a1, &s.a2};
                if (pp.comp_weight) {  // the manifold's composite (masked, vertical)
                    composite_block<N>(pp, s, l, ri + size_t(x), n);
                    continue;
                }
                for (int c = 0; c < 3; ++c) {
                    float* o = pp.out_color[size_t(3 * l + c)] + ri + x;
                    if (normalise && masked) vstore_upto(o, s.ms > vsplat<V>(1e-30f) ? *a[c] / s.ms : vsplat<V>(0.0f), n);
                    else vstore_upto(o, *a[c] / s.ws, n);
                }
                if (masked) vstore_upto(pp.out_mask[size_t(l)] + ri + x, s.ms / s.ws, n);
            }
        }
    }
}

void pass(const PassPlanes& pp, int C, int W, int H, const FeatureStack& fs, int r, float inv2sd2,
          bool horizontal, bool normalise, const std::vector<Span>& spans) {
    const int L = (C + 2) / 3;
    const bool blocks = !pp.lum->empty() && C % 3 == 0;
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        if (blocks) {
            Buffer e(size_t(kSegment) * size_t(2 * r + 1) * (fs.splits_albedo() ? 2 : 1));
            PassTaps t;
            for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
                for (int y = rg.begin(); y < rg.end(); ++y)
                    pass_row_blocks<decltype(lanes)::value>(pp, C, W, H, fs, r, inv2sd2, horizontal, normalise, y,
                                                            spans.empty() ? Span{0, W} : spans[size_t(y)], e.data(), t);
            });
            return;
        }
        Buffer ef(static_cast<size_t>(W)), w(static_cast<size_t>(W)), acc(size_t(W) * (C + 2 * L));
        Buffer ef_full(fs.splits_albedo() ? size_t(W) : 0), w_full(fs.splits_albedo() ? size_t(W) : 0);
        for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
            for (int y = rg.begin(); y < rg.end(); ++y)
                pass_row<decltype(lanes)::value>(pp, C, W, H, fs, r, inv2sd2, horizontal, normalise, y,
                                                 spans.empty() ? Span{0, W} : spans[size_t(y)], ef.data(), w.data(), acc.data(),
                                                 ef_full.data(), w_full.data());
        });
    });
}

}  // namespace

namespace {

// Both passes; the second writes dst (and mask_out), or composites into comp_out/comp_norm.
void separable_passes(const Image& color, const FeatureStack& fs, const ColourFeatures& lum,
                      const BilateralParams& p, const float* mask, Image* dst, Image* mask_out,
                      Image* comp_out, Image* comp_norm) {
    const int W = color.width, H = color.height, C = color.channels, L = stack_terms(color);
    const int r = std::max(0, p.radius);
    const float sd = p.sigma_spatial > 0 ? p.sigma_spatial : std::max(0.5f, 0.5f * float(r));
    const float inv2sd2 = 1.0f / (2.0f * sd * sd);
    // The first pass reads the colour and the mask as they are (the mask weights its colour
    // taps); its output holds colour * mask sums and, per term, the mask sums.
    const int M = mask ? L : 0;  // mask planes of the passes' output
    Image b = Image::uninitialized(W, H, C + M);
    // A mask of zeros outside a part of the image (a manifold slice) leaves rows, or the ends
    // of rows, without output: the horizontal pass is needed within r of the mask, the
    // vertical one on the mask only.
    std::vector<Span> hspans, vspans;
    PassPlanes h;
    h.lum = &lum;
    h.premultiply = true;
    for (int c = 0; c < C; ++c) h.color.push_back(color.plane(c));
    if (mask) {
        hspans.resize(size_t(H));
        vspans.resize(size_t(H));
        tbb::parallel_for(0, H, [&](int y) {
            const float* m = mask + size_t(y) * W;
            int lo = W, hi = 0;
            for (int x = 0; x < W; ++x)
                if (m[x] != 0.0f) lo = std::min(lo, x), hi = x + 1;
            vspans[size_t(y)] = {lo, hi};
            hspans[size_t(y)] = lo < hi ? Span{std::max(0, lo - r), std::min(W, hi + r)} : Span{0, 0};
        });
        h.mask.push_back(mask);
    }
    for (int c = 0; c < C; ++c) h.out_color.push_back(b.plane(c));
    for (int k = 0; k < M; ++k) h.out_mask.push_back(b.plane(C + k));
    pass(h, C, W, H, fs, r, inv2sd2, true, false, hspans);
    // The vertical pass reads the horizontal sums and the per-term filtered masks.
    PassPlanes v;
    v.lum = &lum;
    for (int c = 0; c < C; ++c) v.color.push_back(b.plane(c));
    for (int k = 0; k < M; ++k) v.mask.push_back(b.plane(C + k));
    if (comp_out) {
        v.comp_weight = mask;
        for (int c = 0; c < C; ++c) v.comp_color.push_back(comp_out->plane(c));
        for (int k = 0; k < L; ++k) v.comp_norm.push_back(comp_norm->plane(k));
        pass(v, C, W, H, fs, r, inv2sd2, false, true, vspans);
        return;
    }
    Image res = Image::uninitialized(W, H, C), m_out = Image::uninitialized(W, H, M);
    for (int c = 0; c < C; ++c) v.out_color.push_back(res.plane(c));
    for (int k = 0; k < M; ++k) v.out_mask.push_back(m_out.plane(k));
    pass(v, C, W, H, fs, r, inv2sd2, false, true, vspans);
    *dst = std::move(res);
    if (mask_out) *mask_out = std::move(m_out);
}

}  // namespace

void separable_bilateral(const Image& color, const FeatureStack& fs, const ColourFeatures& lum,
                         const BilateralParams& p, Image& dst, const float* mask, Image* mask_out) {
    separable_passes(color, fs, lum, p, mask, &dst, mask_out, nullptr, nullptr);
}

void separable_composite(const Image& color, const FeatureStack& fs, const ColourFeatures& lum,
                         const BilateralParams& p, const float* mask, Image& out, Image& norm) {
    separable_passes(color, fs, lum, p, mask, nullptr, nullptr, &out, &norm);
}

}  // namespace lf
