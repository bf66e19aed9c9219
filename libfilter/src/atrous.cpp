#include "atrous.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace lf {
namespace {

constexpr float kB3[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};

// 3x3 Gaussian (1 2 1) of a plane, clamped borders (SVGF prefilters the variance so).
Buffer blur3(const Buffer& v, int W, int H) {
    Buffer o(v.size());
    tbb::parallel_for(0, H, [&](int y) {
        const float* rows[3] = {v.data() + size_t(std::max(0, y - 1)) * W, v.data() + size_t(y) * W,
                                v.data() + size_t(std::min(H - 1, y + 1)) * W};
        float* out = o.data() + size_t(y) * W;
        for (int x = 0; x < W; ++x) {
            const int xl = std::max(0, x - 1), xr = std::min(W - 1, x + 1);
            float s = 0.0f;
            for (int k = 0; k < 3; ++k) {
                const float wy = k == 1 ? 0.5f : 0.25f;
                s += wy * (0.25f * rows[k][xl] + 0.5f * rows[k][x] + 0.25f * rows[k][xr]);
            }
            out[x] = s;
        }
    });
    return o;
}

// The planes one a-trous level reads, and the planes it writes. Per layer k of the stack:
// its luminance l[k], the luminance term's 1 / (s_l sqrt(g(Var)) + e) inv_l[k], its variance.
struct Level {
    const Image* cur;
    Image* next;
    const FeatureStack* fs;
    const Buffer *ld, *inv_z;
    const std::vector<Buffer> *l, *inv_l, *var;
    std::vector<Buffer>* var_next;
    const std::vector<int>* layers;  // the layers still being filtered at this level
    const std::vector<const unsigned char*>* masks;  // per layer, or null: where it is filtered
    int step;
};

// One tap of one RGB layer over n pixels: its weight h exp(-(e + |l_i - l_j| / sigma_i)),
// the weight and squared-weight-variance sums, the colour sums. A function of its own so that
// __restrict on its arguments (distinct planes) lets it vectorise as one loop.
// kMask: the tap counts only where the layer's mask mj is set.
template <bool kMask>
__attribute__((always_inline)) inline void accumulate_tap(
    float* __restrict wsum, float* __restrict vsum, float* __restrict a0, float* __restrict a1,
    float* __restrict a2, const float* __restrict e, const float* __restrict li, const float* __restrict lj,
    const float* __restrict il, const float* __restrict vj, const float* __restrict s0,
    const float* __restrict s1, const float* __restrict s2, const unsigned char* __restrict mj, int n, float h) {
    for (int i = 0; i < n; ++i) {
        float w = h * fast_exp_neg(-(e[i] + std::abs(li[i] - lj[i]) * il[i]));
        if constexpr (kMask) w *= float(mj[i]);
        wsum[i] += w;
        vsum[i] += w * w * vj[i];
        a0[i] += w * s0[i];
        a1[i] += w * s1[i];
        a2[i] += w * s2[i];
    }
}

// Row segments short enough that a segment's sums for every layer stay in the L1/L2 cache.
constexpr int kSegment = 256;

// The part [begin, end) of the row segment [xb, xe) that holds every pixel of a mask.
struct Span {
    int begin, end;
};
Span mask_span(const unsigned char* m, int xb, int xe) {
    if (!m) return {xb, xe};
    int b = xb, e = xe;
    while (b < e && !m[b]) ++b;
    while (e > b && !m[e - 1]) --e;
    return {b, e};
}

// One output row of one level: 25 taps of the dilated B3 kernel, each a loop over a segment of
// the row. The feature and depth part of a tap's exponent is computed once for every layer of
// the stack; each layer's weight, sums and variance are then one fused loop. A layer with a
// mask is filtered only where the mask is set, from taps where it is set; elsewhere its values
// pass through (they are multiplied by a colour of 0 when the terms are recombined).
LF_ROW_KERNEL
void atrous_row(const Level& lv, int y, float* e, float* acc) {
    const Image& cur = *lv.cur;
    Image& next = *lv.next;
    const FeatureStack& fs = *lv.fs;
    const Buffer &ld = *lv.ld, &inv_z = *lv.inv_z;
    const int W = cur.width, H = cur.height, C = cur.channels, step = lv.step;
    const std::vector<int>& layers = *lv.layers;
    const int A = int(layers.size());
    const size_t ri = size_t(y) * W;
    std::vector<Span> spans(static_cast<size_t>(A));
    auto mask_of = [&](int k) { return (*lv.masks)[size_t(k)]; };
    for (int xb = 0; xb < W; xb += kSegment) {
        const int xe = std::min(W, xb + kSegment), S = xe - xb;
        Span all{xe, xb};  // the union of the layers' spans
        for (int j = 0; j < A; ++j) {
            const unsigned char* m = mask_of(layers[size_t(j)]);
            spans[size_t(j)] = mask_span(m ? m + ri : nullptr, xb, xe);
            if (spans[size_t(j)].begin < spans[size_t(j)].end)
                all = {std::min(all.begin, spans[size_t(j)].begin), std::max(all.end, spans[size_t(j)].end)};
        }
        // acc, per active layer: 3 colour sums, the weight sum, the variance sum (S each).
        std::fill(acc, acc + size_t(S) * 5 * A, 0.0f);
        for (int ty = -2; ty <= 2 && all.begin < all.end; ++ty) {
            const int yy = y + ty * step;
            if (yy < 0 || yy >= H) continue;
            const size_t rj = size_t(yy) * W;
            for (int tx = -2; tx <= 2; ++tx) {
                const int dx = tx * step;
                const int x0 = std::max(all.begin, -dx), x1 = std::min(all.end, W - dx);
                if (x0 >= x1) continue;
                const float h = kB3[tx + 2] * kB3[ty + 2];
                const float inv_dist = 1.0f / (float(step) * std::sqrt(float(tx * tx + ty * ty)) + 1e-6f);
                for (int x = x0; x < x1; ++x) e[x] = 0.0f;
                add_feature_distances(e, fs, ri, rj, dx, x0, x1);
                if (!inv_z.empty()) {
                    const float* zi = ld.data() + ri;
                    const float* zj = ld.data() + rj;
                    const float* iz = inv_z.data() + ri;
                    for (int x = x0; x < x1; ++x) e[x] += std::abs(zi[x] - zj[x + dx]) * iz[x] * inv_dist;
                }
                for (int j = 0; j < A; ++j) {
                    const int k = layers[size_t(j)];
                    const int lx0 = std::max(x0, spans[size_t(j)].begin), lx1 = std::min(x1, spans[size_t(j)].end);
                    if (lx0 >= lx1) continue;
                    const float* li = (*lv.l)[size_t(k)].data() + ri;
                    const float* lj = (*lv.l)[size_t(k)].data() + rj;
                    const float* il = (*lv.inv_l)[size_t(k)].data() + ri;
                    const float* vj = (*lv.var)[size_t(k)].data() + rj;
                    const unsigned char* m = mask_of(k);
                    const unsigned char* mj = m ? m + rj + lx0 + dx : nullptr;
                    const int nc = std::min(3, C - 3 * k), n = lx1 - lx0;
                    float* a = acc + size_t(S) * 5 * j + (lx0 - xb);  // the sums at lx0
                    float* wsum = a + 3 * size_t(S);
                    float* vsum = a + 4 * size_t(S);
                    const float* ei = e + lx0;
                    const float *lci = li + lx0, *lcj = lj + lx0 + dx, *ili = il + lx0, *vjj = vj + lx0 + dx;
                    if (nc == 3) {
                        const size_t o = rj + size_t(lx0 + dx);
                        const float *s0 = cur.plane(3 * k) + o, *s1 = cur.plane(3 * k + 1) + o, *s2 = cur.plane(3 * k + 2) + o;
                        if (mj)
                            accumulate_tap<true>(wsum, vsum, a, a + S, a + 2 * size_t(S), ei, lci, lcj, ili, vjj, s0, s1, s2, mj, n, h);
                        else
                            accumulate_tap<false>(wsum, vsum, a, a + S, a + 2 * size_t(S), ei, lci, lcj, ili, vjj, s0, s1, s2, mj, n, h);
                    } else {  // a layer of fewer channels (a stack that is not RGB)
                        for (int i = 0; i < n; ++i) {
                            float w = h * fast_exp_neg(-(ei[i] + std::abs(lci[i] - lcj[i]) * ili[i]));
                            if (mj) w *= float(mj[i]);
                            wsum[i] += w;
                            vsum[i] += w * w * vjj[i];
                            for (int c = 0; c < nc; ++c) a[size_t(S) * c + i] += w * cur.plane(3 * k + c)[rj + lx0 + dx + i];
                        }
                    }
                }
            }
        }
        // Filtered where the layer's mask is set (its own tap always counts there); elsewhere
        // the level's input passes through.
        for (int j = 0; j < A; ++j) {
            const int k = layers[size_t(j)];
            const float* a = acc + size_t(S) * 5 * j;
            const float* wsum = a + 3 * size_t(S);
            const float* vsum = a + 4 * size_t(S);
            const unsigned char* m = mask_of(k);
            const unsigned char* mi = m ? m + ri + xb : nullptr;
            for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) {
                const float* sum = a + size_t(S) * (c - 3 * k);
                const float* in = cur.row(c, y) + xb;
                float* o = next.row(c, y) + xb;
                if (mi)
                    for (int x = 0; x < S; ++x) o[x] = mi[x] && wsum[x] > 0.0f ? sum[x] / wsum[x] : in[x];
                else
                    for (int x = 0; x < S; ++x) o[x] = sum[x] / wsum[x];
            }
            const float* vi = (*lv.var)[size_t(k)].data() + ri + xb;
            float* vo = (*lv.var_next)[size_t(k)].data() + ri + xb;
            if (mi)
                for (int x = 0; x < S; ++x) vo[x] = mi[x] && wsum[x] > 0.0f ? vsum[x] / (wsum[x] * wsum[x]) : vi[x];
            else
                for (int x = 0; x < S; ++x) vo[x] = vsum[x] / (wsum[x] * wsum[x]);
        }
    }
}

}  // namespace

std::vector<Buffer> estimate_luminance_variance(const std::vector<Buffer>& l, int W, int H, const FeatureStack& fs,
                                                const std::vector<float>& noise_cap,
                                                const std::vector<const unsigned char*>& masks) {
    const int L = int(l.size());
    std::vector<Buffer> var;
    for (int k = 0; k < L; ++k) var.emplace_back(l[size_t(k)].size());
    auto mask_of = [&](int k) { return size_t(k) < masks.size() ? masks[size_t(k)] : nullptr; };
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        // Per layer: the weight sum (of a masked layer; the others share sw), sum, sum of squares.
        Buffer e(static_cast<size_t>(W)), sw(static_cast<size_t>(W)), s(size_t(W) * 3 * L);
        for (int y = rg.begin(); y < rg.end(); ++y) {
            std::fill(sw.begin(), sw.end(), 0.0f);
            std::fill(s.begin(), s.end(), 0.0f);
            for (int dy = -1; dy <= 1; ++dy) {
                const int yy = y + dy;
                if (yy < 0 || yy >= H) continue;
                for (int dx = -1; dx <= 1; ++dx) {
                    const int x0 = std::max(0, -dx), x1 = std::min(W, W - dx);
                    const size_t ri = size_t(y) * W, rj = size_t(yy) * W;
                    for (int x = x0; x < x1; ++x) e[x] = 0.0f;
                    add_feature_distances(e.data(), fs, ri, rj, dx, x0, x1);
                    for (int x = x0; x < x1; ++x) {
                        e[x] = fast_exp_neg(-e[x]);
                        sw[x] += e[x];
                    }
                    for (int k = 0; k < L; ++k) {
                        const float* lj = l[size_t(k)].data() + rj;
                        float* s0 = s.data() + size_t(W) * 3 * k;
                        float* s1 = s0 + W;
                        float* s2 = s1 + W;
                        if (const unsigned char* m = mask_of(k)) {
                            const unsigned char* mj = m + rj;
                            for (int x = x0; x < x1; ++x) {
                                const float w = e[x] * float(mj[x + dx]);
                                s0[x] += w;
                                s1[x] += w * lj[x + dx];
                                s2[x] += w * lj[x + dx] * lj[x + dx];
                            }
                        } else {
                            for (int x = x0; x < x1; ++x) {
                                s1[x] += e[x] * lj[x + dx];
                                s2[x] += e[x] * lj[x + dx] * lj[x + dx];
                            }
                        }
                    }
                }
            }
            for (int k = 0; k < L; ++k) {
                const float* s0 = s.data() + size_t(W) * 3 * k;
                const float* s1 = s0 + W;
                const float* s2 = s1 + W;
                const float* wk = mask_of(k) ? s0 : sw.data();
                float* v = var[size_t(k)].data() + size_t(y) * W;
                const float cap = size_t(k) < noise_cap.size() ? noise_cap[size_t(k)] : 0.0f;
                for (int x = 0; x < W; ++x) {
                    const float inv = wk[x] > 0.0f ? 1.0f / wk[x] : 0.0f;  // 0: a masked-out pixel
                    const float m = s1[x] * inv;
                    v[x] = std::max(0.0f, s2[x] * inv - m * m);
                    // No more than the noise measured in the layer, at this pixel's level: the
                    // window's variance also holds the signal's own variation.
                    if (cap > 0) v[x] = std::min(v[x], cap * cap * m * m);
                }
            }
        }
    });
    return var;
}

void atrous(const Image& color, const FeatureStack& fs, const Buffer& ld,
            const AtrousParams& p, Image& dst, const ProgressSink& progress, const std::vector<int>& group_levels,
            const std::vector<float>& layer_noise, const std::vector<const unsigned char*>& layer_masks) {
    const int W = color.width, H = color.height, C = color.channels, L = stack_layers(color);
    std::vector<const unsigned char*> masks(static_cast<size_t>(L), nullptr);
    for (int k = 0; k < L && size_t(k) < layer_masks.size(); ++k) masks[size_t(k)] = layer_masks[size_t(k)];
    const size_t n = color.pixels();
    Image cur = color, next = Image::uninitialized(W, H, C);
    std::vector<float> cap;
    for (float noise : layer_noise) cap.push_back(p.variance_cap > 0 && noise > 0 ? p.variance_cap * noise : 0.0f);
    // Each layer's luminance: for the variance, the luminance terms' scale, and level 0.
    std::vector<Buffer> l;
    for (int k = 0; k < L; ++k) l.push_back(layer_luminance(color, k));
    std::vector<Buffer> var = estimate_luminance_variance(l, W, H, fs, cap, masks), var_next(static_cast<size_t>(L), Buffer(n));

    // Depth term denominators: s_z * |grad z_p| per pixel (central differences of log depth).
    Buffer inv_z;
    if (!ld.empty() && p.sigma_depth > 0) {
        inv_z.resize(n);
        tbb::parallel_for(0, H, [&](int y) {
            const float* up = ld.data() + size_t(std::max(0, y - 1)) * W;
            const float* mid = ld.data() + size_t(y) * W;
            const float* dn = ld.data() + size_t(std::min(H - 1, y + 1)) * W;
            for (int x = 0; x < W; ++x) {
                float gx = 0.5f * std::abs(mid[std::min(W - 1, x + 1)] - mid[std::max(0, x - 1)]);
                float gy = 0.5f * std::abs(dn[x] - up[x]);
                gx = std::min(gx, 10.0f), gy = std::min(gy, 10.0f);  // across a miss
                inv_z[size_t(y) * W + x] = 1.0f / (p.sigma_depth * std::max(gx, gy) + 1e-3f);
            }
        });
    }
    std::vector<float> lum_eps(static_cast<size_t>(L));
    for (int k = 0; k < L; ++k) lum_eps[size_t(k)] = 1e-6f * float(std::max(mean_abs(l[size_t(k)]), 1e-30));

    // Levels per layer (the light layers of a stack may stop at different levels).
    auto levels_of = [&](int k) { return size_t(k) < group_levels.size() ? group_levels[size_t(k)] : p.levels; };
    int max_levels = 0;
    for (int k = 0; k < L; ++k) max_levels = std::max(max_levels, levels_of(k));
    std::vector<Buffer> inv_l(static_cast<size_t>(L));
    for (int level = 0; level < max_levels; ++level) {
        const int step = 1 << level;
        std::vector<int> active;
        for (int k = 0; k < L; ++k) {
            if (level >= levels_of(k)) {  // done: its planes pass through
                for (int c = 3 * k; c < std::min(C, 3 * k + 3); ++c) std::copy(cur.plane(c), cur.plane(c) + n, next.plane(c));
                continue;
            }
            active.push_back(k);
            if (level > 0) l[size_t(k)] = layer_luminance(cur, k);
            const Buffer gvar = blur3(var[size_t(k)], W, H);
            Buffer& il = inv_l[size_t(k)];
            il.resize(n);
            const float sl = p.sigma_luminance, eps = lum_eps[size_t(k)];
            parallel_chunks(n, size_t(W), [&](size_t b, size_t e) {
                for (size_t i = b; i < e; ++i) il[i] = 1.0f / (sl * std::sqrt(gvar[i]) + eps);
            });
        }
        const Level lv{&cur, &next, &fs, &ld, &inv_z, &l, &inv_l, &var, &var_next, &active, &masks, step};
        const int A = int(active.size());
        tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
            Buffer e(static_cast<size_t>(W)), acc(size_t(kSegment) * 5 * std::max(A, 1));
            for (int y = rg.begin(); y < rg.end(); ++y) atrous_row(lv, y, e.data(), acc.data());
        });
        std::swap(cur, next);
        for (int k : active) std::swap(var[size_t(k)], var_next[size_t(k)]);
        progress.report(double(level + 1) / max_levels);
    }
    dst = std::move(cur);
}

}  // namespace lf
