#include "atrous.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace lf {
namespace {

constexpr float kB3[5] = {1.0f / 16, 4.0f / 16, 6.0f / 16, 4.0f / 16, 1.0f / 16};
constexpr float kMiss = -1e3f;

Buffer luminance(const Image& c) {
    Buffer l(c.pixels());
    for (size_t i = 0; i < l.size(); ++i)
        l[i] = 0.2126f * c.plane(0)[i] + 0.7152f * c.plane(1)[i] + 0.0722f * c.plane(2)[i];
    return l;
}

// 3x3 Gaussian (1 2 1) of a plane, clamped borders (SVGF prefilters the variance so).
Buffer blur3(const Buffer& v, int W, int H) {
    Buffer t(v.size()), o(v.size());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float* r = v.data() + size_t(y) * W;
            t[size_t(y) * W + x] = 0.25f * r[std::max(0, x - 1)] + 0.5f * r[x] + 0.25f * r[std::min(W - 1, x + 1)];
        }
    for (int y = 0; y < H; ++y) {
        const float* a = t.data() + size_t(std::max(0, y - 1)) * W;
        const float* b = t.data() + size_t(y) * W;
        const float* c = t.data() + size_t(std::min(H - 1, y + 1)) * W;
        for (int x = 0; x < W; ++x) o[size_t(y) * W + x] = 0.25f * a[x] + 0.5f * b[x] + 0.25f * c[x];
    }
    return o;
}

// The planes one a-trous level reads, and the planes it writes.
struct Level {
    const Image* cur;
    Image* next;
    const FeatureStack* fs;
    const Buffer *ld, *inv_z, *l, *inv_l, *var;
    Buffer* var_next;
    int step;
};

// One output row of one level: 25 taps of the dilated B3 kernel, each a loop over the row.
LF_ROW_KERNEL
void atrous_row(const Level& lv, int y, float* e, float* acc) {
    const Image& cur = *lv.cur;
    Image& next = *lv.next;
    const FeatureStack& fs = *lv.fs;
    const Buffer &ld = *lv.ld, &inv_z = *lv.inv_z, &l = *lv.l, &inv_l = *lv.inv_l, &var = *lv.var;
    Buffer& var_next = *lv.var_next;
    const int W = cur.width, H = cur.height, C = cur.channels, step = lv.step;
    std::fill(acc, acc + size_t(W) * (C + 2), 0.0f);
    float* wsum = acc + size_t(W) * C;
    float* vsum = wsum + W;
    for (int ty = -2; ty <= 2; ++ty) {
        const int yy = y + ty * step;
        if (yy < 0 || yy >= H) continue;
        for (int tx = -2; tx <= 2; ++tx) {
            const int dx = tx * step;
            const int x0 = std::max(0, -dx), x1 = std::min(W, W - dx);
            if (x0 >= x1) continue;
            const float h = kB3[tx + 2] * kB3[ty + 2];
            const float inv_dist = 1.0f / (float(step) * std::sqrt(float(tx * tx + ty * ty)) + 1e-6f);
            float* ep = e;
            const size_t ri = size_t(y) * W, rj = size_t(yy) * W;
            for (int x = x0; x < x1; ++x) ep[x] = 0.0f;
            add_feature_distances(ep, fs, ri, rj, dx, x0, x1);
            if (!inv_z.empty()) {
                const float* zi = ld.data() + ri;
                const float* zj = ld.data() + rj;
                const float* iz = inv_z.data() + ri;
                for (int x = x0; x < x1; ++x) ep[x] += std::abs(zi[x] - zj[x + dx]) * iz[x] * inv_dist;
            }
            {
                const float* li = l.data() + ri;
                const float* lj = l.data() + rj;
                const float* il = inv_l.data() + ri;
                for (int x = x0; x < x1; ++x) ep[x] += std::abs(li[x] - lj[x + dx]) * il[x];
            }
            for (int x = x0; x < x1; ++x) ep[x] = h * fast_exp_neg(-ep[x]);
            const float* vj = var.data() + rj;
            for (int x = x0; x < x1; ++x) {
                wsum[x] += ep[x];
                vsum[x] += ep[x] * ep[x] * vj[x + dx];
            }
            for (int c = 0; c < C; ++c) {
                const float* src = cur.plane(c) + rj;
                float* a = acc + size_t(W) * c;
                for (int x = x0; x < x1; ++x) a[x] += ep[x] * src[x + dx];
            }
        }
    }
    for (int c = 0; c < C; ++c) {
        const float* a = acc + size_t(W) * c;
        float* o = next.row(c, y);
        for (int x = 0; x < W; ++x) o[x] = a[x] / wsum[x];
    }
    float* vo = var_next.data() + size_t(y) * W;
    for (int x = 0; x < W; ++x) vo[x] = vsum[x] / (wsum[x] * wsum[x]);
}

}  // namespace

Buffer log_depth_plane(const Image& depth) {
    Buffer ld(depth.pixels(), kMiss);
    if (depth.empty()) return {};
    for (size_t i = 0; i < ld.size(); ++i) {
        const float d = depth.plane(0)[i];
        if (d > 0.0f) ld[i] = std::log(d);
    }
    return ld;
}

Buffer estimate_luminance_variance(const Image& rgb, const FeatureStack& fs) {
    const int W = rgb.width, H = rgb.height;
    const Buffer l = luminance(rgb);
    Buffer var(l.size());
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        Buffer e(static_cast<size_t>(W)), sw(static_cast<size_t>(W)), s1(static_cast<size_t>(W)),
            s2(static_cast<size_t>(W));
        for (int y = rg.begin(); y < rg.end(); ++y) {
            std::fill(sw.begin(), sw.end(), 0.0f);
            std::fill(s1.begin(), s1.end(), 0.0f);
            std::fill(s2.begin(), s2.end(), 0.0f);
            for (int dy = -1; dy <= 1; ++dy) {
                const int yy = y + dy;
                if (yy < 0 || yy >= H) continue;
                for (int dx = -1; dx <= 1; ++dx) {
                    const int x0 = std::max(0, -dx), x1 = std::min(W, W - dx);
                    const size_t ri = size_t(y) * W, rj = size_t(yy) * W;
                    for (int x = x0; x < x1; ++x) e[x] = 0.0f;
                    add_feature_distances(e.data(), fs, ri, rj, dx, x0, x1);
                    const float* lj = l.data() + rj;
                    for (int x = x0; x < x1; ++x) {
                        const float w = fast_exp_neg(-e[x]);
                        sw[x] += w;
                        s1[x] += w * lj[x + dx];
                        s2[x] += w * lj[x + dx] * lj[x + dx];
                    }
                }
            }
            float* v = var.data() + size_t(y) * W;
            for (int x = 0; x < W; ++x) {
                const float m = s1[x] / sw[x];
                v[x] = std::max(0.0f, s2[x] / sw[x] - m * m);
            }
        }
    });
    return var;
}

void atrous(const Image& color, const FeatureStack& fs, const Buffer& ld,
            const AtrousParams& p, Image& dst, const ProgressSink& progress) {
    const int W = color.width, H = color.height, C = color.channels;
    const size_t n = color.pixels();
    Image cur = color, next(W, H, C);
    Buffer var = estimate_luminance_variance(color, fs), var_next(n);

    // Depth term denominators: s_z * |grad z_p| per pixel (central differences of log depth).
    Buffer inv_z;
    if (!ld.empty() && p.sigma_depth > 0) {
        inv_z.resize(n);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * W + x;
                auto at = [&](int xx, int yy) { return ld[size_t(std::clamp(yy, 0, H - 1)) * W + std::clamp(xx, 0, W - 1)]; };
                float gx = 0.5f * std::abs(at(x + 1, y) - at(x - 1, y));
                float gy = 0.5f * std::abs(at(x, y + 1) - at(x, y - 1));
                gx = std::min(gx, 10.0f), gy = std::min(gy, 10.0f);  // across a miss
                inv_z[i] = 1.0f / (p.sigma_depth * std::max(gx, gy) + 1e-3f);
            }
    }
    const float lum_eps = 1e-6f * float(std::max(mean_luminance(color), 1e-30));

    for (int level = 0; level < p.levels; ++level) {
        const int step = 1 << level;
        const Buffer l = luminance(cur);
        const Buffer gvar = blur3(var, W, H);
        Buffer inv_l(n);
        for (size_t i = 0; i < n; ++i) inv_l[i] = 1.0f / (p.sigma_luminance * std::sqrt(gvar[i]) + lum_eps);

        const Level lv{&cur, &next, &fs, &ld, &inv_z, &l, &inv_l, &var, &var_next, step};
        tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
            Buffer e(static_cast<size_t>(W)), acc(size_t(W) * (C + 2));
            for (int y = rg.begin(); y < rg.end(); ++y) atrous_row(lv, y, e.data(), acc.data());
        });
        std::swap(cur, next);
        std::swap(var, var_next);
        progress.report(double(level + 1) / p.levels);
    }
    dst = std::move(cur);
}

}  // namespace lf
