#include "quality/metrics.h"

#include "core/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace lf {
namespace {

void check(const Image& x, const Image& r) {
    if (!x.same_size(r) || x.channels < 3 || r.channels < 3)
        throw Error(Error::Kind::InvalidArgument, "metrics need two RGB images of the same size");
}

Image encode(const Image& im) {
    Image out(im.width, im.height, 3);
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < im.pixels(); ++i) out.plane(c)[i] = srgb_encode(im.plane(c)[i]);
    return out;
}

// Separable Gaussian blur with clamped borders, normalised by the weights inside the image.
std::vector<double> blur(const std::vector<double>& in, int W, int H) {
    const int R = 5;
    double g[2 * R + 1];
    for (int i = -R; i <= R; ++i) g[i + R] = std::exp(-double(i * i) / (2.0 * 1.5 * 1.5));
    std::vector<double> tmp(in.size()), out(in.size());
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double s = 0, w = 0;
            for (int i = -R; i <= R; ++i) {
                const int xx = x + i;
                if (xx < 0 || xx >= W) continue;
                s += g[i + R] * in[size_t(y) * W + xx];
                w += g[i + R];
            }
            tmp[size_t(y) * W + x] = s / w;
        }
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double s = 0, w = 0;
            for (int i = -R; i <= R; ++i) {
                const int yy = y + i;
                if (yy < 0 || yy >= H) continue;
                s += g[i + R] * tmp[size_t(yy) * W + x];
                w += g[i + R];
            }
            out[size_t(y) * W + x] = s / w;
        }
    return out;
}

}  // namespace

float srgb_encode(float v) {
    if (!(v > 0.0f)) return 0.0f;  // also NaN
    if (v >= 1.0f) return 1.0f;
    return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

double relmse(const Image& x, const Image& ref, double trim) {
    check(x, ref);
    std::vector<double> per_pixel(x.pixels());
    for (size_t i = 0; i < x.pixels(); ++i) {
        double s = 0;
        for (int c = 0; c < 3; ++c) {
            const double r = ref.plane(c)[i], d = double(x.plane(c)[i]) - r;
            s += d * d / (r * r + 0.01);
        }
        per_pixel[i] = std::isfinite(s) ? s / 3.0 : std::numeric_limits<double>::infinity();
    }
    size_t keep = per_pixel.size();
    if (trim > 0) {
        keep = per_pixel.size() - size_t(std::floor(double(per_pixel.size()) * trim));
        std::nth_element(per_pixel.begin(), per_pixel.begin() + (keep - 1), per_pixel.end());
    }
    double sum = 0;
    for (size_t i = 0; i < keep; ++i) sum += per_pixel[i];
    return keep ? sum / double(keep) : 0.0;
}

double relmse_of_change(const Image& x0, const Image& x1, const Image& r0, const Image& r1) {
    check(x0, r0), check(x1, r1), check(x0, x1);
    double sum = 0;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < x0.pixels(); ++i) {
            const double a = r0.plane(c)[i], b = r1.plane(c)[i], m = 0.5 * (a + b);
            const double d = (double(x1.plane(c)[i]) - x0.plane(c)[i]) - (b - a);
            sum += d * d / (m * m + 0.01);
        }
    const double n = 3.0 * double(x0.pixels());
    return n > 0 ? sum / n : 0.0;
}

namespace {
// The mean of the first 3 channels' finite values, in double.
double mean_rgb(const Image& im) {
    double s = 0;
    size_t n = 0;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < im.pixels(); ++i)
            if (std::isfinite(im.plane(c)[i])) s += im.plane(c)[i], ++n;
    return n ? s / double(n) : 0.0;
}

// The means of block x block tiles (those cut short at the right and bottom edges over their
// own pixels), as an RGB image of one pixel per tile.
Image block_means(const Image& im, int block) {
    const int bw = (im.width + block - 1) / block, bh = (im.height + block - 1) / block;
    Image out(bw, bh, 3);
    for (int c = 0; c < 3; ++c)
        for (int by = 0; by < bh; ++by)
            for (int bx = 0; bx < bw; ++bx) {
                double s = 0;
                int n = 0;
                for (int y = by * block; y < std::min(im.height, (by + 1) * block); ++y)
                    for (int x = bx * block; x < std::min(im.width, (bx + 1) * block); ++x) s += im.at(c, x, y), ++n;
                out.at(c, bx, by) = float(s / n);
            }
    return out;
}
}  // namespace

double bias(const Image& x, const Image& base) {
    check(x, base);
    const double m = mean_rgb(base);
    return m != 0.0 ? mean_rgb(x) / m - 1.0 : 0.0;
}

double relmse_low_frequency(const Image& x, const Image& ref, int block) {
    check(x, ref);
    return relmse(block_means(x, block), block_means(ref, block));
}

double psnr(const Image& x, const Image& ref) {
    check(x, ref);
    const Image a = encode(x), b = encode(ref);
    double se = 0;
    for (size_t i = 0; i < a.data.size(); ++i) {
        const double d = double(a.data[i]) - b.data[i];
        se += d * d;
    }
    const double mse = se / double(a.data.size());
    return mse > 0 ? 10.0 * std::log10(1.0 / mse) : std::numeric_limits<double>::infinity();
}

double ssim(const Image& x, const Image& ref) {
    check(x, ref);
    const Image a = encode(x), b = encode(ref);
    const int W = a.width, H = a.height;
    const double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
    const size_t n = a.pixels();
    double total = 0;
    for (int c = 0; c < 3; ++c) {
        std::vector<double> xa(n), xb(n), xaa(n), xbb(n), xab(n);
        for (size_t i = 0; i < n; ++i) {
            xa[i] = a.plane(c)[i];
            xb[i] = b.plane(c)[i];
            xaa[i] = xa[i] * xa[i];
            xbb[i] = xb[i] * xb[i];
            xab[i] = xa[i] * xb[i];
        }
        const auto ma = blur(xa, W, H), mb = blur(xb, W, H);
        const auto saa = blur(xaa, W, H), sbb = blur(xbb, W, H), sab = blur(xab, W, H);
        double s = 0;
        for (size_t i = 0; i < n; ++i) {
            const double va = saa[i] - ma[i] * ma[i], vb = sbb[i] - mb[i] * mb[i];
            const double cov = sab[i] - ma[i] * mb[i];
            s += ((2 * ma[i] * mb[i] + C1) * (2 * cov + C2)) /
                 ((ma[i] * ma[i] + mb[i] * mb[i] + C1) * (va + vb + C2));
        }
        total += s / double(n);
    }
    return total / 3.0;
}

}  // namespace lf
