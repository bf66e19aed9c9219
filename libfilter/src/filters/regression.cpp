#include "filters/regression.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "filters/auto.h"
#include "pipeline/guides.h"
#include "pipeline/statistics.h"
#include "simd/dispatch.h"

namespace lf {
namespace {

constexpr int kBandRows = 64;      // rows per task: the window's first rows are summed once per band
constexpr int kMaxRegressors = 8;  // the constant, 3 albedo, 3 normal, 1 depth
constexpr int kMaxTargets = 4;     // what is fitted: R, G, B and the halves' difference

// What the fit of one term reads: its regressors z_0 = 1, z_1.. (feature planes; the depth
// plane, if any, last), what it fits (the illumination's three planes, and the halves'
// difference where the window is chosen from it) and its sample weights.
struct TermFit {
    int W = 0, H = 0, r = 0;
    int q = 1;                               // regressors, the constant included
    const float* z[kMaxRegressors] = {};     // z[0] unused (the constant)
    bool depth_last = false;                 // z[q - 1] is the log depth (scaled, misses as 0)
    const float* y[kMaxTargets] = {};        // R, G, B, and the halves' difference if given
    int targets = 3;                         // 3, or 4 with the halves' difference
    const float* w = nullptr;                // sample weights (0 outside the mask)
    float* out[kMaxTargets] = {};            // the model's values

    int gram() const { return q * (q + 1) / 2; }           // moments w z_a z_b, a <= b
    int moments() const { return gram() + targets * q; }  // then w z_a y_c
};

// z_a at pixel i of a row, as the fit takes it.
inline double regressor(const TermFit& t, int a, size_t i) {
    if (a == 0) return 1.0;
    const float v = t.z[a][i];
    if (t.depth_last && a == t.q - 1) return v == kMissLogDepth ? 0.0 : double(v) * kRegressionDepthScale;
    return double(v);
}

// Adds (sign +1) or takes away (-1) row y's moments to the column sums `col` (moment-major,
// W per moment).
LF_ROW_KERNEL void add_row_moments(const TermFit& t, int y, double sign, double* zw, double* zr, double* col) {
    const int W = t.W, q = t.q;
    const size_t o = size_t(y) * size_t(W);
    for (int a = 0; a < q; ++a)
        for (int x = 0; x < W; ++x) zr[size_t(a) * W + x] = regressor(t, a, o + size_t(x));
    for (int a = 0; a < q; ++a)
        for (int x = 0; x < W; ++x) zw[size_t(a) * W + x] = sign * double(t.w[o + size_t(x)]) * zr[size_t(a) * W + x];
    double* m = col;
    for (int a = 0; a < q; ++a)
        for (int b = a; b < q; ++b, m += W) {
            const double* wa = zw + size_t(a) * W;
            const double* zb = zr + size_t(b) * W;
            for (int x = 0; x < W; ++x) m[x] += wa[x] * zb[x];
        }
    for (int a = 0; a < q; ++a)
        for (int c = 0; c < t.targets; ++c, m += W) {
            const double* wa = zw + size_t(a) * W;
            const float* yc = t.y[c] + o;
            const float* w = t.w + o;  // a sample of weight 0 (non-finite, outside the mask) adds nothing
            for (int x = 0; x < W; ++x) m[x] += w[x] > 0.0f ? wa[x] * double(yc[x]) : 0.0;
        }
}

// The sums of each moment over the window's columns x - r .. x + r (clipped at the borders):
// a running sum along the row, eight moments side by side so that their chains of additions
// overlap.
LF_ROW_KERNEL void window_sums(const TermFit& t, const double* col, double* sums) {
    const int W = t.W, r = t.r, M = t.moments();
    constexpr int kB = 8;
    for (int m0 = 0; m0 < M; m0 += kB) {
        const int nb = std::min(kB, M - m0);
        const double* c[kB];
        double* s[kB];
        double run[kB] = {};
        for (int j = 0; j < nb; ++j) c[j] = col + size_t(m0 + j) * W, s[j] = sums + size_t(m0 + j) * W;
        for (int j = 0; j < nb; ++j)
            for (int x = 0; x <= std::min(r, W - 1); ++x) run[j] += c[j][x];
        for (int x = 0; x < W; ++x) {
            const int in = x + r + 1, out = x - r;
            for (int j = 0; j < nb; ++j) {
                s[j][x] = run[j];
                if (in < W) run[j] += c[j][in];
                if (out >= 0) run[j] -= c[j][out];
            }
        }
    }
}

constexpr int kChunk = 64;  // pixels whose systems are solved side by side (their arrays stay in cache)

// The working arrays of one band's fit, kept by each thread from band to band.
struct FitScratch {
    std::vector<double> col, sums, zw, zr;
    std::vector<double> L;     // the Cholesky factor's lower triangle, kChunk per entry
    std::vector<double> beta;  // the solution, per regressor and channel, kChunk per entry
    void size_for(const TermFit& t) {
        const size_t W = size_t(t.W), M = size_t(t.moments()), q = size_t(t.q);
        col.assign(M * W, 0.0);
        sums.resize(M * W), zw.resize(q * W), zr.resize(q * W);
        L.resize(q * q * kChunk), beta.resize(kMaxTargets * q * kChunk);
    }
};

// Solves the ridge-regularised normal equations of pixels [x0, x0 + n) of one row side by side
// (each step a loop over the pixels, which vectorises) and writes the model's value at each
// pixel (the light clamped at 0); where the window holds no weight or the system is not positive
// definite, or the pixel itself is not filtered (weight 0), its input.
LF_ROW_KERNEL void solve_chunk(const TermFit& t, const double* sums, const double* zr, size_t row, int x0, int n,
                               double* L, double* beta) {
    const int q = t.q;
    const size_t W = size_t(t.W);
    auto gram = [&](int a, int b) {  // moment index of w z_a z_b, a <= b
        return sums + size_t(a * q - a * (a - 1) / 2 + (b - a)) * W + size_t(x0);
    };
    auto cross = [&](int a, int c) { return sums + size_t(t.gram() + t.targets * a + c) * W + size_t(x0); };
    auto Lij = [&](int i, int j) { return L + size_t(i * q + j) * kChunk; };
    const double* sw = gram(0, 0);
    bool ok[kChunk];
    for (int x = 0; x < n; ++x) ok[x] = sw[x] > 0.0;
    // Cholesky A = L L^T, A the Gram matrix with the ridge on the slopes.
    for (int j = 0; j < q; ++j) {
        double* ljj = Lij(j, j);
        const double* ajj = gram(j, j);
        const double ridge = j > 0 ? kRegressionRidge : 0.0;
        for (int x = 0; x < n; ++x) ljj[x] = ajj[x] + ridge * sw[x];
        for (int k = 0; k < j; ++k) {
            const double* ljk = Lij(j, k);
            for (int x = 0; x < n; ++x) ljj[x] -= ljk[x] * ljk[x];
        }
        for (int x = 0; x < n; ++x) {
            ok[x] = ok[x] && ljj[x] > 1e-12 * sw[x];
            ljj[x] = ok[x] ? std::sqrt(ljj[x]) : 1.0;
        }
        for (int i = j + 1; i < q; ++i) {
            double* lij = Lij(i, j);
            const double* aij = gram(j, i);
            for (int x = 0; x < n; ++x) lij[x] = aij[x];
            for (int k = 0; k < j; ++k) {
                const double *lik = Lij(i, k), *ljk = Lij(j, k);
                for (int x = 0; x < n; ++x) lij[x] -= lik[x] * ljk[x];
            }
            for (int x = 0; x < n; ++x) lij[x] /= ljj[x];
        }
    }
    // L L^T beta = B per target, then the model at the pixel: sum_a beta_a z_a.
    for (int c = 0; c < t.targets; ++c) {
        auto b = [&](int a) { return beta + size_t(kMaxTargets * a + c) * kChunk; };
        for (int i = 0; i < q; ++i) {
            double* bi = b(i);
            const double* rhs = cross(i, c);
            for (int x = 0; x < n; ++x) bi[x] = rhs[x];
            for (int k = 0; k < i; ++k) {
                const double *lik = Lij(i, k), *bk = b(k);
                for (int x = 0; x < n; ++x) bi[x] -= lik[x] * bk[x];
            }
            const double* lii = Lij(i, i);
            for (int x = 0; x < n; ++x) bi[x] /= lii[x];
        }
        for (int i = q - 1; i >= 0; --i) {
            double* bi = b(i);
            for (int k = i + 1; k < q; ++k) {
                const double *lki = Lij(k, i), *bk = b(k);
                for (int x = 0; x < n; ++x) bi[x] -= lki[x] * bk[x];
            }
            const double* lii = Lij(i, i);
            for (int x = 0; x < n; ++x) bi[x] /= lii[x];
        }
        const size_t o = row + size_t(x0);
        float* out = t.out[c] + o;
        const float* in = t.y[c] + o;
        const float* w = t.w + o;
        double pred[kChunk];
        for (int x = 0; x < n; ++x) pred[x] = b(0)[x];
        for (int a = 1; a < q; ++a) {
            const double *ba = b(a), *za = zr + size_t(a) * W + size_t(x0);
            for (int x = 0; x < n; ++x) pred[x] += ba[x] * za[x];
        }
        if (c < 3)  // light: clamped at 0
            for (int x = 0; x < n; ++x) out[x] = ok[x] && w[x] > 0.0f ? std::max(0.0f, float(pred[x])) : in[x];
        else
            for (int x = 0; x < n; ++x) out[x] = ok[x] && w[x] > 0.0f ? float(pred[x]) : in[x];
    }
}

// Row y's regressors into zr (regressor-major, W per regressor).
void row_regressors(const TermFit& t, int y, double* zr) {
    const size_t o = size_t(y) * size_t(t.W);
    for (int a = 0; a < t.q; ++a)
        for (int x = 0; x < t.W; ++x) zr[size_t(a) * t.W + x] = regressor(t, a, o + size_t(x));
}

// Rows [y0, y1) of one term: the column sums of the window's rows, slid down a row at a time.
void fit_band(const TermFit& t, int y0, int y1, FitScratch& s) {
    const int W = t.W, H = t.H, r = t.r;
    s.size_for(t);
    for (int y = std::max(0, y0 - r); y <= std::min(H - 1, y0 + r); ++y)
        add_row_moments(t, y, 1.0, s.zw.data(), s.zr.data(), s.col.data());
    for (int y = y0; y < y1; ++y) {
        if (y > y0) {
            if (y + r < H) add_row_moments(t, y + r, 1.0, s.zw.data(), s.zr.data(), s.col.data());
            if (y - r - 1 >= 0) add_row_moments(t, y - r - 1, -1.0, s.zw.data(), s.zr.data(), s.col.data());
        }
        window_sums(t, s.col.data(), s.sums.data());
        row_regressors(t, y, s.zr.data());
        for (int x0 = 0; x0 < W; x0 += kChunk)
            solve_chunk(t, s.sums.data(), s.zr.data(), size_t(y) * size_t(W), x0, std::min(kChunk, W - x0), s.L.data(),
                        s.beta.data());
    }
}

// Term k's sample weights: mask / (1 + v / median v), the median over the lit pixels of the
// mask; non-finite samples weigh 0.
Buffer sample_weights(const Image& stack, int k, const unsigned char* mask, const float* measured) {
    const int W = stack.width, H = stack.height;
    const size_t n = stack.pixels();
    const Buffer lum = term_luminance(stack, k, mask);
    const Buffer own = measured ? Buffer() : box_variance(lum, box_mean(lum, W, H, 1), W, H, 1);  // its 3x3 variance
    const float* v = measured ? measured : own.data();
    std::vector<float> lit;
    for (size_t i = 0; i < n; ++i)
        if ((!mask || mask[i]) && lum[i] > 0.0f && std::isfinite(v[i])) lit.push_back(v[i]);
    const float median = lit.empty() ? 0.0f : kth_smallest(lit, lit.size() / 2);
    Buffer w(n);
    for (size_t i = 0; i < n; ++i) {
        bool finite = true;
        for (int c = 3 * k; c < 3 * k + 3; ++c) finite = finite && std::isfinite(stack.plane(c)[i]);
        const bool in = (!mask || mask[i]) && finite;
        w[i] = !in ? 0.0f : median > 0.0f && std::isfinite(v[i]) ? 1.0f / (1.0f + v[i] / median) : 1.0f;
    }
    return w;
}

inline float luminance_at(const float* const p[], size_t i) { return rec709(p[0][i], p[1][i], p[2][i]); }

// Each pixel's error counts relative to its light, as relMSE weighs it, the light taken from
// the widest candidate, the smoothest: 1 / (L^2 + (0.01 mean L)^2).
Buffer relative_scale(const TermFit& t) {
    const size_t n = size_t(t.W) * size_t(t.H);
    double sum = 0;
    for (size_t i = 0; i < n; ++i) sum += std::abs(luminance_at(t.out, i));
    const double mean = sum / double(std::max<size_t>(n, 1));
    const float floor = float(1e-4 * mean * mean) + 1e-30f;
    Buffer s(n);
    for (size_t i = 0; i < n; ++i) {
        const float l = luminance_at(t.out, i);
        s[i] = 1.0f / (l * l + floor);
    }
    return s;
}

// One candidate's error at each pixel, estimated from the two halves A = m + d and B = m - d
// (m the whole render's luminance, d the halves' difference / 2): the model is linear in what
// it fits, so the fit of half A is F(m) + F(d), and its error against half B, whose noise is
// independent of A's, averaged with B's against A, is (F(m) - m)^2 + (F(d) + d)^2: what
// Var(B) adds is the same for every candidate (Rousselle et al. 2012; Bitterli et al. 2016).
// Relative (relative_scale), and averaged over the pixel's (2 kSelectRadius + 1)^2
// neighbourhood, where one pixel's estimate is too noisy to act on.
constexpr int kSelectRadius = 8;
Buffer cross_validated_error(const TermFit& t, const Buffer& scale) {
    const size_t n = size_t(t.W) * size_t(t.H);
    Buffer e(n);
    for (size_t i = 0; i < n; ++i) {
        const float fit = luminance_at(t.out, i) - luminance_at(t.y, i), diff = t.out[3][i] + t.y[3][i];
        e[i] = (fit * fit + diff * diff) * scale[i];
    }
    return box_mean(e, t.W, t.H, kSelectRadius);
}

}  // namespace

int regression_radius(double noise, int max_radius) {
    if (!(noise >= kNoiseFreeLevel)) return 0;
    return std::clamp(int(std::ceil((noise / kNoiseFreeLevel - 1.0) / 2.0)), 1, std::max(1, max_radius));
}

std::vector<int> regression_candidates(int radius) {
    std::vector<int> r;
    for (int c = radius; c >= 1 && r.size() < 2; c /= 2) r.push_back(c);
    return r;
}

std::vector<RegressionChoice> regression(const Image& stack, const FeatureStack& fs, const Buffer& log_depth,
                                         const std::vector<RegressionTerm>& terms, Image& dst, const ProgressSink& progress) {
    const int W = stack.width, H = stack.height, K = stack.channels / 3;
    const size_t n = stack.pixels();
    Image out = Image::uninitialized(W, H, stack.channels);
    auto term = [&](int k) { return size_t(k) < terms.size() ? terms[size_t(k)] : RegressionTerm{}; };
    for (int c = 0; c < stack.channels; ++c)
        if (c >= 3 * K || term(c / 3).radius <= 0) std::copy_n(stack.plane(c), n, out.plane(c));
    std::vector<RegressionChoice> chosen(static_cast<size_t>(K));
    std::vector<int> todo;  // the terms fitted
    for (int k = 0; k < K; ++k)
        if (term(k).radius > 0) todo.push_back(k);

    // Per term: its sample weights, its candidates (one without halves), its fit, the kept
    // candidate's error so far and, per pixel, which candidate that is.
    struct Work {
        Buffer weights, scale, best;
        Image candidate;  // its values (R, G, B, and the fit of the halves' difference)
        std::vector<int> radii;
        std::vector<unsigned char> pick;
        TermFit fit;
    };
    std::vector<Work> work(static_cast<size_t>(K));
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t j) {
        const int k = todo[j];
        const RegressionTerm t = term(k);
        Work& wk = work[size_t(k)];
        wk.weights = sample_weights(stack, k, t.mask, t.variance);
        wk.radii = regression_candidates(t.radius);
        if (!t.half_difference) wk.radii.resize(1);
        TermFit& f = wk.fit;
        f.W = W, f.H = H;
        const size_t first = fs.term_without_albedo(size_t(k)) ? fs.albedo_planes : 0;
        for (size_t p = first; p < fs.planes.size() && f.q < kMaxRegressors - 1; ++p) f.z[f.q++] = fs.planes[p]->data();
        if (!log_depth.empty()) f.z[f.q++] = log_depth.data(), f.depth_last = true;
        const bool one = wk.radii.size() == 1;  // the fit goes straight to the output
        f.targets = one ? 3 : 4;
        for (int c = 0; c < 3; ++c) f.y[c] = stack.plane(3 * k + c);
        if (!one) f.y[3] = t.half_difference, wk.candidate = Image::uninitialized(W, H, 4), wk.pick.assign(n, 0);
        for (int c = 0; c < f.targets; ++c) f.out[c] = one && c < 3 ? out.plane(3 * k + c) : wk.candidate.plane(c);
        f.w = wk.weights.data();
    });

    // Each candidate radius, widest first: every term's bands in parallel; then, where its
    // estimated error is the lowest so far, its values are kept.
    size_t most = 0;
    for (int k : todo) most = std::max(most, work[size_t(k)].radii.size());
    const int bands = (H + kBandRows - 1) / kBandRows;
    tbb::enumerable_thread_specific<FitScratch> scratch;
    for (size_t c = 0; c < most; ++c) {
        std::vector<int> now;
        for (int k : todo)
            if (c < work[size_t(k)].radii.size()) now.push_back(k), work[size_t(k)].fit.r = work[size_t(k)].radii[c];
        tbb::parallel_for(0, int(now.size()) * bands, [&](int task) {
            const int k = now[size_t(task / bands)], b = task % bands;
            fit_band(work[size_t(k)].fit, b * kBandRows, std::min(H, (b + 1) * kBandRows), scratch.local());
        });
        tbb::parallel_for(size_t(0), now.size(), [&](size_t j) {
            const int k = now[j];
            Work& wk = work[size_t(k)];
            if (wk.radii.size() == 1) return;
            if (c == 0) wk.scale = relative_scale(wk.fit);
            const Buffer e = cross_validated_error(wk.fit, wk.scale);
            if (c == 0) wk.best = e;
            for (size_t i = 0; i < n; ++i) {
                if (c > 0 && !(e[i] < wk.best[i])) continue;
                wk.best[i] = e[i], wk.pick[i] = static_cast<unsigned char>(c);
                for (int ch = 0; ch < 3; ++ch) out.plane(3 * k + ch)[i] = wk.candidate.plane(ch)[i];
            }
        });
        progress.report(double(c + 1) / double(most));
    }
    for (int k : todo) {
        const Work& wk = work[size_t(k)];
        RegressionChoice& ch = chosen[size_t(k)];
        ch.radii = wk.radii;
        ch.share.assign(wk.radii.size(), 0.0);
        size_t counted = 0;
        for (size_t i = 0; i < n; ++i)
            if (wk.weights[i] > 0.0f) ch.share[wk.pick.empty() ? 0 : size_t(wk.pick[i])] += 1.0, ++counted;
        for (double& v : ch.share) v /= double(std::max<size_t>(counted, 1));
        if (wk.pick.empty()) continue;
        ch.radius = Buffer(n);
        for (size_t i = 0; i < n; ++i) ch.radius[i] = wk.weights[i] > 0.0f ? float(wk.radii[wk.pick[i]]) : 0.0f;
    }
    dst = std::move(out);
    return chosen;
}

}  // namespace lf
