#include "pipeline/light_return.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/parallel.h"
#include "simd/dispatch.h"
#include "pipeline/statistics.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace lf {
namespace {

// The planes of the return, in double, from the buffer pool: planes the filters let go of
// serve again rather than new memory being faulted in beside them.
using Doubles = std::vector<double, PageAllocator<double>>;

// The most one pixel's returned light may change any pixel around it over the scales the
// whole residual goes back at, as a multiple of that pixel's own light: each scale takes a
// quarter of it (the fine scales too).
constexpr double kMaxGain = 8.0;
// The scales the whole residual goes back at: the radius, then twice, four and eight times it.
constexpr int kScales = 4;

// One box of half width r along a row of n values (stride apart), zero outside: out[i] =
// sum of in[i - r .. i + r] inside, summed in double. in and out may not alias.
template <class T>
void box_line(const T* in, T* out, int n, size_t stride, int r) {
    double sum = 0.0;
    for (int i = 0; i < std::min(n, r); ++i) sum += in[size_t(i) * stride];
    for (int i = 0; i < n; ++i) {
        if (i + r < n) sum += in[size_t(i + r) * stride];
        out[size_t(i) * stride] = T(sum);
        if (i - r >= 0) sum -= in[size_t(i - r) * stride];
    }
}

// Three boxes along x, then three along y: a symmetric operator, so its scatter and gather
// forms are the same. Rows in parallel, each blurred three times in a row of scratch; then
// blocks of columns in parallel, each pass a running sum per column down the rows (rows of
// the block are contiguous, so the passes stay in cache). Each sum has a fixed order, in
// double; planes of float (the statistics of filter_error_share) are stored as float.
template <class T>
void blur3(std::vector<T, PageAllocator<T>>& p, int W, int H, int r) {
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        std::vector<T> a(static_cast<size_t>(W)), b(static_cast<size_t>(W));
        for (int y = rg.begin(); y < rg.end(); ++y) {
            T* row = p.data() + size_t(y) * W;
            box_line(row, a.data(), W, 1, r);
            box_line(a.data(), b.data(), W, 1, r);
            box_line(b.data(), row, W, 1, r);
        }
    });
    constexpr int kBlock = 64;
    tbb::parallel_for(0, (W + kBlock - 1) / kBlock, [&](int blk) {
        const int x0 = blk * kBlock, n = std::min(kBlock, W - x0);
        std::vector<T> a(size_t(n) * H), b(size_t(n) * H);
        for (int y = 0; y < H; ++y) std::copy_n(p.data() + size_t(y) * W + x0, n, a.data() + size_t(y) * n);
        for (int pass = 0; pass < 3; ++pass) {
            double sum[kBlock] = {};
            for (int y = 0; y < std::min(H, r); ++y)
                for (int x = 0; x < n; ++x) sum[x] += a[size_t(y) * n + x];
            for (int y = 0; y < H; ++y) {
                if (y + r < H)
                    for (int x = 0; x < n; ++x) sum[x] += a[size_t(y + r) * n + x];
                for (int x = 0; x < n; ++x) b[size_t(y) * n + x] = T(sum[x]);
                if (y - r >= 0)
                    for (int x = 0; x < n; ++x) sum[x] -= a[size_t(y - r) * n + x];
            }
            a.swap(b);
        }
        for (int y = 0; y < H; ++y) std::copy_n(a.data() + size_t(y) * n, n, p.data() + size_t(y) * W + x0);
    });
}

// The weights of three boxes of half width r in a row: 6r + 1 integers, (2r + 1)^3 in all.
std::vector<double> three_box_kernel(int r) {
    std::vector<double> k(size_t(6 * r + 1), 0.0), t(k.size());
    k[size_t(3 * r)] = 1.0;
    for (int pass = 0; pass < 3; ++pass) {
        box_line(k.data(), t.data(), int(k.size()), 1, r);
        k.swap(t);
    }
    return k;
}

// out[x] = sum over j of k[j] in[j][x], j in order, for x < n: one row of a separable
// convolution (in[j] the rows, or the shifted places of one row, under tap j).
template <class T>
LF_INLINE void taps_row(const T* const* in, const double* k, int taps, T* out, int n) {
    for (int x = 0; x < n; ++x) out[x] = T(0);
    for (int j = 0; j < taps; ++j) {
        const T w = T(k[j]), *src = in[j];
        for (int x = 0; x < n; ++x) out[x] += w * src[x];
    }
}
LF_ROW_KERNEL void taps_row_of(const double* const* in, const double* k, int taps, double* out, int n) {
    taps_row(in, k, taps, out, n);
}
LF_ROW_KERNEL void taps_row_of(const float* const* in, const double* k, int taps, float* out, int n) {
    taps_row(in, k, taps, out, n);
}

// The fine scales' blur: the same three boxes as one kernel of 6r + 1 taps, along the rows and
// then down the columns, zero outside the image (so that near the borders it sums less than
// blur3, which cuts each box there). Symmetric, as blur3. Loops along the rows, which
// vectorise, where blur3's running sums do not; for a small r they cost less. Rows in
// parallel; each sum has a fixed order.
template <class T>
void blur_taps(std::vector<T, PageAllocator<T>>& p, int W, int H, int r) {
    const std::vector<double> k = three_box_kernel(r);
    const int taps = int(k.size()), half = 3 * r;
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        std::vector<T> pad(size_t(W + 2 * half), T(0));
        std::vector<const T*> at(static_cast<size_t>(taps));
        for (int j = 0; j < taps; ++j) at[size_t(j)] = pad.data() + j;
        for (int y = rg.begin(); y < rg.end(); ++y) {
            T* row = p.data() + size_t(y) * W;
            std::copy_n(row, W, pad.data() + half);
            taps_row_of(at.data(), k.data(), taps, row, W);
        }
    });
    std::vector<T, PageAllocator<T>> out(p.size());
    const std::vector<T> zeros(static_cast<size_t>(W), T(0));
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        std::vector<const T*> rows(static_cast<size_t>(taps));
        for (int y = rg.begin(); y < rg.end(); ++y) {
            for (int j = 0; j < taps; ++j) {
                const int yy = y + j - half;
                rows[size_t(j)] = yy >= 0 && yy < H ? p.data() + size_t(yy) * W : zeros.data();
            }
            taps_row_of(rows.data(), k.data(), taps, out.data() + size_t(y) * W, W);
        }
    });
    p.swap(out);
}

// The largest weight of K (three boxes of half width r, in x and in y): at the centre of a
// pixel's footprint away from the borders.
double centre_weight(int r) {
    const std::vector<double> k = three_box_kernel(r);
    return k[size_t(3 * r)] * k[size_t(3 * r)];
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

// The least value of channel c of the input that is a broken sample: kBrokenOverMean times
// the mean of the filters' output there, which the filters and the repair keep clear of
// broken samples.
double broken_value(const Image& filtered, int c) {
    double sum = 0.0;
    const size_t n = filtered.pixels();
    for (size_t i = 0; i < n; ++i)
        if (const float v = filtered.plane(c)[i]; std::isfinite(v) && v > 0.0f) sum += v;
    return kBrokenOverMean * sum / double(std::max<size_t>(n, 1));
}

// The filters' output, raised to kInputFloor times the 3x3 mean of the input's light
// (negative, non-finite and broken values as 0) at each pixel the input lights, or whose 3x3
// window it mostly lights (a sparse source's samples with the pixels between them). A black
// pixel beside a lit edge gets no floor (black stays black), and a broken sample (at or
// above broken_at[c], broken_value's) is no light to follow. The same for any thread count.
Image return_guide(const Image& filtered, const Image& input, const double broken_at[3]) {
    const int W = filtered.width, H = filtered.height;
    const size_t n = filtered.pixels();
    Image guide = filtered;
    Buffer light(n), lit(n);
    for (int c = 0; c < 3; ++c) {
        const float* in = input.plane(c);
        float* g = guide.plane(c);
        const double broken = broken_at[c];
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

// What blur3 (or blur_taps, `taps`) sums along a line of n ones at half width r: the
// kernel's weight at each position, less near the ends.
std::vector<double> line_weights(int n, int r, bool taps) {
    std::vector<double> ones(static_cast<size_t>(n), 1.0), a(static_cast<size_t>(n)), b(static_cast<size_t>(n));
    if (taps) {
        const std::vector<double> k = three_box_kernel(r);
        for (int x = 0; x < n; ++x) {
            double w = 0.0;
            for (int j = 0; j < int(k.size()); ++j)
                if (const int at = x + j - 3 * r; at >= 0 && at < n) w += k[size_t(j)];
            ones[size_t(x)] = w;
        }
        return ones;
    }
    box_line(ones.data(), a.data(), n, 1, r);
    box_line(a.data(), b.data(), n, 1, r);
    box_line(b.data(), ones.data(), n, 1, r);
    return ones;
}

// One scale of the return: each pixel's residual res (per channel, n each), or the part
// `share` gives of it (one per pixel; all of it if null), goes to the pixels around it in
// proportion to their weights t (the normalised scatter t * K (res / K t), K symmetric):
// back where light is, never lighting up what is black. At the radius and wider, t is the
// guide's light: what goes back there is mostly noise (a bright sample's light, a firefly's),
// which belongs where the light is. At a fine scale, what goes back is the filters' error,
// which belongs where it was taken: t is the guide's light raised to its own mean over the
// scale's kernel, where it is lit, so that a dim pixel beside a bright edge gets back what the
// filters took from it rather than giving it to the bright side. No pixel's return at one
// scale raises (or lowers) any pixel around it by more than kMaxGain / kScales times its
// light, the light being the guide's; what it does not return is left in res for a wider
// scale. Adds the light returned.
void return_at(Image& denoised, const Image& guide, Doubles& res, int radius, std::vector<double>& returned,
               const Buffer* share = nullptr) {
    const int W = denoised.width, H = denoised.height;
    // A fine scale (one given a share) blurs with blur_taps, as its statistics did.
    auto blur = [&](Doubles& p) { share ? blur_taps(p, W, H, radius) : blur3(p, W, H, radius); };
    const double peak = centre_weight(radius);
    const size_t n = denoised.pixels(), chunk = size_t(W) * 16, chunks = (n + chunk - 1) / chunk;
    // Each written in full before it is read: the guide's light (then its K sum), the residual
    // each pixel returns over the K sum of the weights (then its K sum); at a fine scale the
    // weights t and their K sum.
    Doubles light(n), r(n), t(share ? n : 0), t_sum(share ? n : 0);
    const std::vector<double> wx = share ? line_weights(W, radius, true) : std::vector<double>(),
                              wy = share ? line_weights(H, radius, true) : std::vector<double>();
    for (int c = 0; c < 3; ++c) {
        float* out = denoised.plane(c);
        const float* base = guide.plane(c);
        double* rc = res.data() + size_t(c) * n;
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) light[i] = std::max(0.0, double(base[i]));
        });
        blur(light);
        if (share) {
            tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
                for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) {
                    const double mean = light[i] / (wx[i % size_t(W)] * wy[i / size_t(W)]);
                    t[i] = t_sum[i] = base[i] > 0.0f ? std::max(double(base[i]), mean) : 0.0;
                }
            });
            blur(t_sum);
        }
        const double* spread = share ? t_sum.data() : light.data();
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) {
                const double cap = kMaxGain / kScales * light[i] / peak,
                             back = std::clamp(share ? (*share)[i] * rc[i] : rc[i], -cap, cap);
                rc[i] -= back;
                r[i] = spread[i] > 0.0 ? back / spread[i] : 0.0;
            }
        });
        blur(r);
        tbb::parallel_for(size_t(0), chunks, [&](size_t k) {
            for (size_t i = k * chunk; i < std::min(n, (k + 1) * chunk); ++i) {
                const double add = (share ? t[i] : std::max(0.0, double(base[i]))) * r[i];
                out[i] = float(double(out[i]) + add);
                returned[size_t(c) * chunks + k] += add;
            }
        });
    }
}

// The fine scales: radius / 4 and radius / 2, those of at least a pixel.
std::vector<int> fine_scales(int radius) {
    std::vector<int> out;
    for (int r = std::max(1, radius / 4); r < radius; r *= 2) out.push_back(r);
    return out;
}

// A fine scale returns the share of a pixel's residual that is the filters' error rather than
// the input's noise, 1 - kNoiseMargin * noise / (error + noise): the noise counted a quarter
// more than its estimate, so that the share is 0 until the mean's square exceeds 1.25 times it.
constexpr double kNoiseMargin = 1.25;
// ... and only where the input's noise is at most this share of the output's light: where it
// is more (sparse bright samples, a volume at a few samples), one bright sample stands out as
// much as the filters' error does.
constexpr double kMaxRelativeNoise = 0.5;

// The sum of squares of the kernel of three boxes of half width r in x and y, normalised, away
// from the borders: the variance of a K-weighted mean of unit-variance independent noise.
double kernel_energy(int r) {
    double sum = 0.0, sq = 0.0;
    for (double v : three_box_kernel(r)) sum += v, sq += v * v;
    const double line = sq / (sum * sum);
    return line * line;
}

// Per pixel, the share of the residual at scale r that is the filters' error: a Wiener
// estimate (kNoiseMargin) from the residual s (over RGB) around the pixel. Its
// K-weighted mean m holds the error and the input's noise; the noise's variance is half the
// K-weighted mean square of s's differences to its neighbours to the right and below (the
// residual is mostly the input's noise, independent from pixel to pixel), times
// kernel_energy(r). An error of the filters that is smooth over a few pixels (light taken
// from one side of an edge) hardly reaches those differences, where it would make most of
// s's local variance. m^2 is averaged over `wide` (the return's radius), so that one
// noise-made mean is not taken for an error. 0 where the pixel's noise exceeds
// kMaxRelativeNoise of the output's light there. The same for any thread count.
Buffer filter_error_share(const Doubles& res, const Image& output, int r, int wide) {
    const int W = output.width, H = output.height;
    const size_t n = output.pixels();
    auto residual = [&](size_t i) { return res[i] + res[n + i] + res[2 * n + i]; };
    // In float: planes of the image's size, which the buffer pool holds from the filters.
    Buffer mean(n), square(n), light(n), evidence(n);
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        for (int y = rg.begin(); y < rg.end(); ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * W + x;
                const double v = residual(i);
                double sq = 0.0;
                int pairs = 0;
                if (x + 1 < W) sq += (v - residual(i + 1)) * (v - residual(i + 1)), ++pairs;
                if (y + 1 < H) sq += (v - residual(i + size_t(W))) * (v - residual(i + size_t(W))), ++pairs;
                mean[i] = float(v), square[i] = pairs > 0 ? float(sq / (2.0 * pairs)) : 0.0f;
                float l = 0.0f;
                for (int c = 0; c < 3; ++c) l += std::max(0.0f, output.plane(c)[i]);
                light[i] = l;
            }
    });
    blur_taps(mean, W, H, r);
    blur_taps(square, W, H, r);
    blur_taps(light, W, H, r);
    const std::vector<double> wx = line_weights(W, r, true), wy = line_weights(H, r, true);
    const double energy = kernel_energy(r);
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        for (int y = rg.begin(); y < rg.end(); ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * W + x;
                const double w = wx[size_t(x)] * wy[size_t(y)], m = mean[i] / w;
                evidence[i] = float(m * m);
                square[i] = float(square[i] / w);  // from here on, the pixel's noise variance
                light[i] = float(light[i] / w);
            }
    });
    blur3(evidence, W, H, wide);
    const std::vector<double> vx = line_weights(W, wide, false), vy = line_weights(H, wide, false);
    Buffer& share = mean;
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        for (int y = rg.begin(); y < rg.end(); ++y)
            for (int x = 0; x < W; ++x) {
                const size_t i = size_t(y) * W + x;
                const double e = evidence[i] / (vx[size_t(x)] * vy[size_t(y)]), noise = square[i] * energy;
                const bool quiet = std::sqrt(square[i]) < kMaxRelativeNoise * light[i];
                share[i] = quiet && e > 0.0 ? float(std::clamp(1.0 - kNoiseMargin * noise / e, 0.0, 1.0)) : 0.0f;
            }
    });
    return share;
}

}  // namespace

LightReturn return_light(Image& denoised, const Image& input, int radius, bool fine) {
    LightReturn lr;
    lr.input_total = total(input);
    const int W = denoised.width, H = denoised.height;
    if (radius > 0 && W > 0 && H > 0) {
        // Light goes back as near to where it was taken as the noise and the bound allow.
        const size_t n = denoised.pixels(), chunks = (n + size_t(W) * 16 - 1) / (size_t(W) * 16);
        Doubles res(3 * n);
        std::vector<double> returned(3 * chunks, 0.0);  // per chunk: the same sum for any thread count
        // The residual, but none of a broken sample's: it is held back whole, where the wider
        // scales would take it to whatever light they reach.
        double broken[3];
        for (int c = 0; c < 3; ++c) {
            broken[c] = broken_value(denoised, c);
            for (size_t i = 0; i < n; ++i) {
                const double in = input.plane(c)[i], r = in - double(denoised.plane(c)[i]);
                const bool keep = in < broken[c];
                res[size_t(c) * n + i] = keep ? r : 0.0;
                if (!keep && std::isfinite(r)) lr.held_back += r;
            }
        }
        const Image guide = return_guide(denoised, input, broken);
        // First the fine scales, each the share of the residual that is the filters' error;
        // then all that is left at the radius, and what that could not return wider.
        for (int scale : fine ? fine_scales(radius) : std::vector<int>()) {
            const Buffer share = filter_error_share(res, denoised, scale, radius);
            return_at(denoised, guide, res, scale, returned, &share);
        }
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
