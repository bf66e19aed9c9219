#include "pipeline/light_return.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/parallel.h"
#include "pipeline/statistics.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lf {
namespace {

// The planes of the return, in double, from the buffer pool: planes the filters let go of
// serve again rather than new memory being faulted in beside them.
using Doubles = std::vector<double, PageAllocator<double>>;

// The most one pixel's returned light may change any pixel around it, as a multiple of that
// pixel's own light.
constexpr double kMaxGain = 8.0;
// The scales the light goes back at: the radius, then twice and four times it.
constexpr int kScales = 3;

// One box of half width r along a row of n values (stride apart), zero outside: out[i] =
// sum of in[i - r .. i + r] inside, in double. in and out may not alias.
void box_line(const double* in, double* out, int n, size_t stride, int r) {
    double sum = 0.0;
    for (int i = 0; i < std::min(n, r); ++i) sum += in[size_t(i) * stride];
    for (int i = 0; i < n; ++i) {
        if (i + r < n) sum += in[size_t(i + r) * stride];
        out[size_t(i) * stride] = sum;
        if (i - r >= 0) sum -= in[size_t(i - r) * stride];
    }
}

// Three boxes along x, then three along y: a symmetric operator, so its scatter and gather
// forms are the same. Rows in parallel, each blurred three times in a row of scratch; then
// blocks of columns in parallel, each pass a running sum per column down the rows (rows of
// the block are contiguous, so the passes stay in cache). Each sum has a fixed order.
void blur3(Doubles& p, int W, int H, int r) {
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        std::vector<double> a(static_cast<size_t>(W)), b(static_cast<size_t>(W));
        for (int y = rg.begin(); y < rg.end(); ++y) {
            double* row = p.data() + size_t(y) * W;
            box_line(row, a.data(), W, 1, r);
            box_line(a.data(), b.data(), W, 1, r);
            box_line(b.data(), row, W, 1, r);
        }
    });
    constexpr int kBlock = 64;
    tbb::parallel_for(0, (W + kBlock - 1) / kBlock, [&](int blk) {
        const int x0 = blk * kBlock, n = std::min(kBlock, W - x0);
        std::vector<double> a(size_t(n) * H), b(size_t(n) * H);
        for (int y = 0; y < H; ++y) std::copy_n(p.data() + size_t(y) * W + x0, n, a.data() + size_t(y) * n);
        for (int pass = 0; pass < 3; ++pass) {
            double sum[kBlock] = {};
            for (int y = 0; y < std::min(H, r); ++y)
                for (int x = 0; x < n; ++x) sum[x] += a[size_t(y) * n + x];
            for (int y = 0; y < H; ++y) {
                if (y + r < H)
                    for (int x = 0; x < n; ++x) sum[x] += a[size_t(y + r) * n + x];
                for (int x = 0; x < n; ++x) b[size_t(y) * n + x] = sum[x];
                if (y - r >= 0)
                    for (int x = 0; x < n; ++x) sum[x] -= a[size_t(y - r) * n + x];
            }
            a.swap(b);
        }
        for (int y = 0; y < H; ++y) std::copy_n(a.data() + size_t(y) * n, n, p.data() + size_t(y) * W + x0);
    });
}

// The largest weight of K (three boxes of half width r, in x and in y): at the centre of a
// pixel's footprint away from the borders.
double centre_weight(int r) {
    const int w = 2 * r + 1, n = 3 * w;
    std::vector<double> a(size_t(n), 0.0), b(size_t(n), 0.0);
    a[size_t(n / 2)] = 1.0;
    for (int pass = 0; pass < 3; ++pass) {
        box_line(a.data(), b.data(), n, 1, r);
        a.swap(b);
    }
    return a[size_t(n / 2)] * a[size_t(n / 2)];
}

double total(const Image& im) {
    double t = 0.0;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < im.pixels(); ++i) t += im.plane(c)[i];
    return t;
}

}  // namespace

namespace {

// The light the return follows (return_guide): where the filters left a lit pixel darker than
// this share of the input's light around it, that share. A small bright source whose samples
// the filters spread thin (a spotlight's apex in a fog) is nearly black in their output, and
// its light could otherwise only go back to the light around it.
constexpr float kInputFloor = 0.2f;

// An input value this many times the output's mean (in its channel) or more is a broken
// sample, not light the return may follow.
constexpr double kBrokenOverMean = 1e4;

// The filters' output, raised to kInputFloor times the 3x3 mean of the input's light
// (negative, non-finite and broken values as 0) at each pixel the input lights, or whose 3x3
// window it mostly lights (a sparse source's samples with the pixels between them). A black
// pixel beside a lit edge gets no floor (black stays black), and a broken sample
// (kBrokenOverMean times the output's mean) is no light to follow. The same for any thread
// count.
Image return_guide(const Image& filtered, const Image& input) {
    const int W = filtered.width, H = filtered.height;
    const size_t n = filtered.pixels();
    Image guide = filtered;
    Buffer light(n), lit(n);
    for (int c = 0; c < 3; ++c) {
        const float* in = input.plane(c);
        float* g = guide.plane(c);
        double sum = 0.0;  // of the output, which the filters and the repair keep clear of broken samples
        for (size_t i = 0; i < n; ++i)
            if (const float v = filtered.plane(c)[i]; std::isfinite(v) && v > 0.0f) sum += v;
        const double broken = kBrokenOverMean * sum / double(std::max<size_t>(n, 1));
        parallel_chunks(n, size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) {
                light[i] = std::isfinite(in[i]) && in[i] > 0.0f && double(in[i]) < broken ? in[i] : 0.0f;
                lit[i] = light[i] > 0.0f ? 1.0f : 0.0f;
            }
        });
        const Buffer around = box_mean(light, W, H, 1), share = box_mean(lit, W, H, 1);
        parallel_chunks(n, size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i)
                if (light[i] > 0.0f || share[i] >= 0.5f) g[i] = std::max(g[i], kInputFloor * around[i]);
        });
    }
    return guide;
}

// One scale of the return: each pixel's residual res (per channel, n each) goes to the pixels
// around it in proportion to the light the guide has there (the normalised scatter
// g * K (res / K g), K symmetric): back where light is, never lighting up what is black.
// No pixel's return raises (or lowers) any pixel around it by more than kMaxGain times its
// light over all the scales (each takes a third of the bound), the light being the guide's;
// what it cannot return is left in res for a wider scale. Adds the light returned.
void return_at(Image& denoised, const Image& guide, Doubles& res, int radius, std::vector<double>& returned) {
    const int W = denoised.width, H = denoised.height;
    const double peak = centre_weight(radius);
    const size_t n = denoised.pixels(), chunk = size_t(W) * 16, chunks = (n + chunk - 1) / chunk;
    Doubles light(n), r(n);  // each written in full before it is read
    for (int c = 0; c < 3; ++c) {
        float* out = denoised.plane(c);
        const float* base = guide.plane(c);
        double* rc = res.data() + size_t(c) * n;
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) light[i] = std::max(0.0, double(base[i]));
        });
        blur3(light, W, H, radius);
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) {
                const double cap = kMaxGain / kScales * light[i] / peak, back = std::clamp(rc[i], -cap, cap);
                rc[i] -= back;
                r[i] = light[i] > 0.0 ? back / light[i] : 0.0;
            }
        });
        blur3(r, W, H, radius);
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) {
                const double add = std::max(0.0, double(base[i])) * r[i];
                out[i] = float(double(out[i]) + add);
                returned[size_t(c) * chunks + k] += add;
            }
        });
    }
}

}  // namespace

LightReturn return_light(Image& denoised, const Image& input, int radius) {
    LightReturn lr;
    lr.input_total = total(input);
    const int W = denoised.width, H = denoised.height;
    if (radius > 0 && W > 0 && H > 0) {
        // The residual at the radius, then what that could not return at twice and four
        // times it: light goes back as near to where it was taken as the bound allows.
        const size_t n = denoised.pixels(), chunks = (n + size_t(W) * 16 - 1) / (size_t(W) * 16);
        Doubles res(3 * n);
        std::vector<double> returned(3 * chunks, 0.0);  // per chunk: the same sum for any thread count
        for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < n; ++i) res[size_t(c) * n + i] = double(input.plane(c)[i]) - double(denoised.plane(c)[i]);
        const Image guide = return_guide(denoised, input);
        for (int scale = radius, k = 0; k < kScales; ++k, scale *= 2) {
            return_at(denoised, guide, res, scale, returned);
            double left = 0.0;
            for (double v : res) left += std::abs(v);
            if (left <= 1e-6 * std::abs(lr.input_total)) break;  // (nearly) all of it went back
        }
        for (double v : returned) lr.returned += v;
        for (double v : res) lr.held_back += v;
    }
    lr.balance = lr.input_total != 0.0 ? (total(denoised) - lr.input_total) / lr.input_total : 0.0;
    return lr;
}

}  // namespace lf
