#include "guides.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>

namespace lf {

void sanitize_guides(Guides& g, bool albedo_finite, bool normal_finite) {
    for (Image* im : {&g.albedo, &g.normal, &g.depth}) {
        if ((im == &g.albedo && albedo_finite) || (im == &g.normal && normal_finite)) continue;
        float* d = im->data.data();
        const bool depth = im == &g.depth;
        parallel_chunks(im->data.size(), size_t(std::max(1, im->width)), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) {
                if (!std::isfinite(d[i])) d[i] = 0.0f;
                if (depth && (d[i] >= 1e9f || d[i] < 0.0f)) d[i] = 0.0f;
            }
        });
    }
}

namespace {
// layer_luminance over [b, e).
void luminance_range(const Image& im, int k, const unsigned char* mask, float outside, float* l, size_t b, size_t e) {
    const int c0 = 3 * k, nc = std::min(3, im.channels - c0);
    if (nc < 3) {
        if (nc > 0) std::copy(im.plane(c0) + b, im.plane(c0) + e, l + b);
        else std::fill(l + b, l + e, 0.0f);
    } else {
        const float *r = im.plane(c0), *g = im.plane(c0 + 1), *bl = im.plane(c0 + 2);
        for (size_t i = b; i < e; ++i) l[i] = 0.2126f * r[i] + 0.7152f * g[i] + 0.0722f * bl[i];
    }
    for (size_t i = b; i < e; ++i) l[i] = std::isfinite(l[i]) ? l[i] : 0.0f;
    if (mask)
        for (size_t i = b; i < e; ++i) l[i] = mask[i] ? l[i] : outside;
}
}  // namespace

Buffer layer_luminance(const Image& im, int k, const unsigned char* mask, float outside) {
    Buffer l(im.pixels());  // written in full below, by all threads
    parallel_chunks(l.size(), size_t(im.width), [&](size_t b, size_t e) { luminance_range(im, k, mask, outside, l.data(), b, e); });
    return l;
}

float kth_smallest(const std::vector<float>& v, size_t k) {
    std::vector<unsigned> hist(size_t(1) << 16, 0);
    for (float x : v) ++hist[std::bit_cast<unsigned>(x) >> 16];
    unsigned bin = 0;
    size_t before = 0;
    while (before + hist[bin] <= k) before += hist[bin++];
    std::vector<float> in_bin;
    in_bin.reserve(hist[bin]);
    for (float x : v)
        if (std::bit_cast<unsigned>(x) >> 16 == bin) in_bin.push_back(x);
    std::nth_element(in_bin.begin(), in_bin.begin() + long(k - before), in_bin.end());
    return in_bin[k - before];
}

double mean_abs(const Buffer& l) { return mean_abs(l.data(), l.size()); }

namespace {
// Sum of |p[0, n)| where m is set (everywhere if m is null), and how many that is: 16 float
// lanes over runs of 1024 values (so that the loop vectorises and a lane adds at most 64
// values), each run's lanes added in double.
LF_ROW_KERNEL
void sum_abs(const float* p, const unsigned char* m, size_t n, double& sum, double& count) {
    for (size_t r = 0; r < n; r += 1024) {
        const size_t e = std::min(n, r + 1024);
        float s[16] = {}, c[16] = {};
        size_t i = r;
        if (m) {
            for (; i + 16 <= e; i += 16)
                for (int j = 0; j < 16; ++j) {
                    const bool on = m[i + size_t(j)] != 0;
                    s[j] += on ? std::abs(p[i + size_t(j)]) : 0.0f;
                    c[j] += on ? 1.0f : 0.0f;
                }
            for (; i < e; ++i) s[0] += m[i] ? std::abs(p[i]) : 0.0f, c[0] += m[i] ? 1.0f : 0.0f;
        } else {
            for (; i + 16 <= e; i += 16)
                for (int j = 0; j < 16; ++j) s[j] += std::abs(p[i + size_t(j)]);
            for (; i < e; ++i) s[0] += std::abs(p[i]);
            c[0] = float(e - r);
        }
        for (int j = 0; j < 16; ++j) sum += s[j], count += c[j];
    }
}
}  // namespace

namespace {
// The mean of |l| over [0, n) where mask is set, from partial sums per fixed block, added in
// order (the same result for any thread count); fill(b, e) writes l[b, e) first.
template <class Fill>
double block_mean_abs(const float* l, size_t n, const unsigned char* mask, const Fill& fill) {
    const size_t block = size_t(1) << 14, nb = (n + block - 1) / block;
    std::vector<double> sum(nb, 0.0), count(nb, 0.0);
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        const size_t i0 = k * block, i1 = std::min(n, i0 + block);
        fill(i0, i1);
        sum_abs(l + i0, mask ? mask + i0 : nullptr, i1 - i0, sum[k], count[k]);
    });
    double s = 0.0, c = 0.0;
    for (size_t k = 0; k < nb; ++k) s += sum[k], c += count[k];
    return c > 0 ? s / c : 0.0;
}
}  // namespace

double mean_abs(const float* l, size_t n, const unsigned char* mask) {
    return block_mean_abs(l, n, mask, [](size_t, size_t) {});
}

Buffer layer_luminance(const Image& im, int k, const unsigned char* mask, float outside, double& mean_abs_on_mask) {
    Buffer l(im.pixels());  // written in full below, by all threads
    mean_abs_on_mask = block_mean_abs(l.data(), l.size(), mask,
                                      [&](size_t b, size_t e) { luminance_range(im, k, mask, outside, l.data(), b, e); });
    return l;
}

// The albedo a guide reads is prefiltered with a 3x3 binomial kernel over the neighbours on
// the same surface (normals within ~25 degrees, depths within 5%): at a few samples per pixel
// the Denoising Albedo is itself noisy at texture edges, and wherever the lens blurs it, and a
// noisy guide stops the filter at its own noise; geometric edges stay sharp. (Demodulation
// keeps the albedo as rendered, so the recombination is exact.)
namespace {
// One row y of prefilter_albedo into out (C planes), times scale, N pixels at a time: the 9
// taps' weights (binomial, 0 off the surface) and sums in registers; near the left and right
// borders the same sums pixel by pixel, over the taps inside the image.
template <int N>
LF_INLINE void prefilter_row(const Guides& g, int W, int H, int C, int y, float* const* out, float scale) {
    using V = Vf<N>;
    const Image& albedo = g.albedo;
    const bool has_n = !g.normal.empty(), has_d = !g.depth.empty();
    const size_t ri = size_t(y) * W;
    const float* n[3] = {has_n ? g.normal.plane(0) : nullptr, has_n ? g.normal.plane(1) : nullptr,
                         has_n ? g.normal.plane(2) : nullptr};
    const float* d = has_d ? g.depth.plane(0) : nullptr;
    const float* a[3] = {albedo.plane(0), albedo.plane(std::min(1, C - 1)), albedo.plane(std::min(2, C - 1))};
    const int y0 = std::max(0, y - 1), y1 = std::min(H - 1, y + 1);
    // One pixel's sums, tap by tap over the taps inside the image (the borders): the same
    // weights as the blocks below.
    auto pixel = [&](int x) {
        const size_t i = ri + size_t(x);
        float wsum = 0.0f, sum[3] = {};
        for (int yy = y0; yy <= y1; ++yy)
            for (int dx = -1; dx <= 1; ++dx) {
                const int xx = x + dx;
                if (xx < 0 || xx >= W) continue;
                const size_t j = size_t(yy) * W + size_t(xx);
                float w = float((2 - std::abs(dx)) * (2 - std::abs(yy - y)));
                if (has_n) w = n[0][i] * n[0][j] + n[1][i] * n[1][j] + n[2][i] * n[2][j] < 0.9f ? 0.0f : w;
                if (has_d) w = std::abs(d[i] - d[j]) > 0.05f * std::max(d[i], d[j]) ? 0.0f : w;
                wsum += w;
                for (int c = 0; c < C; ++c) sum[c] += w * a[c][j];
            }
        for (int c = 0; c < C; ++c) out[c][i] = (wsum > 0 ? sum[c] / wsum : a[c][i]) * scale;
    };
    int x = 0;
    for (; x < std::min(W, 1); ++x) pixel(x);
    for (; x + N <= W - 1; x += N) {
        const size_t i = ri + size_t(x);
        V n0{}, n1{}, n2{}, di{};
        if (has_n) n0 = vload<N>(n[0] + i), n1 = vload<N>(n[1] + i), n2 = vload<N>(n[2] + i);
        if (has_d) di = vload<N>(d + i);
        V wsum{}, s0{}, s1{}, s2{};  // a[1], a[2] repeat a[0] where C < 3; only C are stored
        for (int yy = y0; yy <= y1; ++yy)
            for (int dx = -1; dx <= 1; ++dx) {
                const size_t j = size_t(yy) * W + size_t(x + dx);
                V w = vsplat<V>(float((2 - std::abs(dx)) * (2 - std::abs(yy - y))));
                if (has_n) {
                    const V dot = n0 * vload<N>(n[0] + j) + n1 * vload<N>(n[1] + j) + n2 * vload<N>(n[2] + j);
                    w = dot < vsplat<V>(0.9f) ? vsplat<V>(0.0f) : w;
                }
                if (has_d) {
                    const V dj = vload<N>(d + j);
                    w = vabs(di - dj) > 0.05f * (di > dj ? di : dj) ? vsplat<V>(0.0f) : w;
                }
                wsum += w;
                s0 += w * vload<N>(a[0] + j);
                s1 += w * vload<N>(a[1] + j);
                s2 += w * vload<N>(a[2] + j);
            }
        const auto on = wsum > vsplat<V>(0.0f);
        const V inv = on ? vsplat<V>(1.0f) / wsum : vsplat<V>(0.0f);
        const V sum[3] = {s0, s1, s2};
        for (int c = 0; c < C; ++c) vstore(out[c] + i, (on ? sum[c] * inv : vload<N>(a[c] + i)) * scale);
    }
    for (; x < W; ++x) pixel(x);
}

// prefilter_albedo's first min(3, channels) planes into out, times scale.
void prefilter_albedo_into(const Guides& g, float* const* out, float scale) {
    const Image& albedo = g.albedo;
    const int W = albedo.width, H = albedo.height, C = std::min(3, albedo.channels);
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        for_machine_width([&](auto lanes) LF_LAMBDA_INLINE {
            for (int y = rg.begin(); y < rg.end(); ++y) prefilter_row<decltype(lanes)::value>(g, W, H, C, y, out, scale);
        });
    });
}
}  // namespace

Image prefilter_albedo(const Guides& g) {
    const Image& albedo = g.albedo;
    const int W = albedo.width, H = albedo.height;
    Image out = Image::uninitialized(W, H, albedo.channels);
    float* planes[3] = {};
    for (int c = 0; c < std::min(3, albedo.channels); ++c) planes[c] = out.plane(c);
    prefilter_albedo_into(g, planes, 1.0f);  // x 1 is exact
    for (int c = 3; c < albedo.channels; ++c) std::copy(albedo.plane(c), albedo.plane(c) + out.pixels(), out.plane(c));
    return out;
}

Buffer log_depth_plane(const Image& depth) {
    if (depth.empty()) return {};
    Buffer ld(depth.pixels());
    const float* d = depth.plane(0);
    parallel_chunks(ld.size(), size_t(depth.width), [&](size_t b, size_t e) {
        // fast_log: depths here are finite (sanitized) and normal (flushed on load; a denormal
        // would give about log 2^-127, still far from every hit).
        for (size_t i = b; i < e; ++i) ld[i] = d[i] > 0.0f ? fast_log(d[i]) : kMissLogDepth;
    });
    return ld;
}

FeatureStack make_guide_features(const Guides& g, const FeatureSigmas& s, int width, int height,
                                 const Buffer* log_depth) {
    FeatureStack fs;
    fs.width = width;
    fs.height = height;
    const size_t n = size_t(width) * height;
    const float k = 1.0f / std::sqrt(2.0f);
    auto add_scaled = [&](const Image& im, int c, float sigma) {
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / sigma;
        const float* src = im.plane(c);
        float* dst = p->data();
        parallel_chunks(n, size_t(width), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) dst[i] = src[i] * scale;
        });
        fs.planes.push_back(std::move(p));
    };
    if (s.albedo > 0 && !g.albedo.empty()) {  // prefiltered and scaled in one pass
        float* planes[3];
        for (int c = 0; c < 3; ++c) {
            auto p = std::make_shared<Buffer>(n);
            planes[c] = p->data();
            fs.planes.push_back(std::move(p));
        }
        prefilter_albedo_into(g, planes, k / s.albedo);
    }
    fs.albedo_planes = fs.planes.size();
    if (s.normal > 0 && !g.normal.empty())
        for (int c = 0; c < 3; ++c) add_scaled(g.normal, c, s.normal);
    if (s.depth > 0 && !g.depth.empty()) {
        // log depth: differences are relative; misses stay at kMissLogDepth, unscaled.
        const Buffer own = log_depth ? Buffer() : log_depth_plane(g.depth);
        const Buffer& ld = log_depth ? *log_depth : own;
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / s.depth;
        float* dst = p->data();
        parallel_chunks(n, size_t(width), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) dst[i] = ld[i] == kMissLogDepth ? kMissLogDepth : ld[i] * scale;
        });
        fs.planes.push_back(std::move(p));
    }
    return fs;
}

std::vector<Buffer> color_features(const Image& stack, float sigma_color) {
    if (sigma_color <= 0) return {};
    return color_features(stack, std::vector<float>(size_t(stack_layers(stack)), sigma_color));
}

std::vector<Buffer> color_features(const Image& stack, const std::vector<float>& sigma_color) {
    std::vector<Buffer> planes;
    // Each layer's luminance, box-prefiltered 3x3 to tame its own noise, as a log with an
    // offset of 1% of its mean: relative, and exposure invariant.
    const int W = stack.width, H = stack.height;
    for (int k = 0; k < stack_layers(stack); ++k) {
        const float sigma = size_t(k) < sigma_color.size() ? sigma_color[size_t(k)] : 0.0f;
        if (sigma <= 0) {
            planes.emplace_back(stack.pixels(), 0.0f);
            continue;
        }
        const float scale = 1.0f / (std::sqrt(2.0f) * sigma);
        Buffer lum = layer_luminance(stack, k);
        const float offset = float(std::max(0.01 * mean_abs(lum), 1e-30));
        parallel_chunks(lum.size(), size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) lum[i] = std::max(lum[i], 0.0f);
        });
        Buffer p(lum.size());
        tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
            std::vector<float> col(size_t(W) + 2), box(static_cast<size_t>(W));
            for (int y = rg.begin(); y < rg.end(); ++y) {
                // Column sums of the rows inside the image, then the row sums of those: a 3x3
                // box over the pixels inside, divided by their count.
                const float* mid = lum.data() + size_t(y) * W;
                const float* up = y > 0 ? mid - W : nullptr;
                const float* dn = y < H - 1 ? mid + W : nullptr;
                const float rows = float(1 + (y > 0) + (y < H - 1));
                float* c = col.data() + 1;
                for (int x = 0; x < W; ++x) c[x] = mid[x] + (up ? up[x] : 0.0f) + (dn ? dn[x] : 0.0f);
                c[-1] = c[W] = 0.0f;
                for (int x = 0; x < W; ++x) box[size_t(x)] = (c[x - 1] + c[x] + c[x + 1]) / (rows * 3.0f);
                box[0] *= W > 1 ? 1.5f : 3.0f;  // the end columns have fewer neighbours
                if (W > 1) box[size_t(W) - 1] *= 1.5f;
                float* o = p.data() + size_t(y) * W;
                for (int x = 0; x < W; ++x) o[x] = fast_log(box[size_t(x)] + offset) * scale;
            }
        });
        planes.push_back(std::move(p));
    }
    return planes;
}

}  // namespace lf
