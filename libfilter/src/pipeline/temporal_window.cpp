#include "pipeline/temporal_window.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "pipeline/statistics.h"

namespace lf {

LightBounds light_bounds(const Image& stack, int radius) {
    LightBounds b;
    b.radius = radius;
    const int W = stack.width, H = stack.height, L = stack.channels / 3;
    for (int k = 0; k < L; ++k) b.mean.emplace_back(stack.pixels()), b.sd.emplace_back(stack.pixels());
    // Per term its luminance and its square, summed over the neighbourhood.
    sliding_box_sums(W, H, radius, 2 * L, [&](int y, float* const* rows) {
        for (int k = 0; k < L; ++k) {
            float *l = rows[2 * k], *sq = rows[2 * k + 1];
            term_luminance_row(stack, k, y, l);
            for (int x = 0; x < W; ++x) sq[x] = l[x] * l[x];
        }
    }, [&](int y, const double* const* sums) {
        const double rows = window_span(y, radius, H);
        for (int k = 0; k < L; ++k) {
            float* mean = b.mean[size_t(k)].data() + size_t(y) * W;
            float* sd = b.sd[size_t(k)].data() + size_t(y) * W;
            for (int x = 0; x < W; ++x) {
                const double n = rows * window_span(x, radius, W), m = sums[2 * k][x] / n;
                mean[x] = float(m);
                sd[x] = float(std::sqrt(std::max(0.0, sums[2 * k + 1][x] / n - m * m)));
            }
        }
    });
    return b;
}

long long reject_changed_light(Reprojected& r, const LightBounds& bounds, float gamma) {
    const int W = r.planes.width, H = r.planes.height, L = bounds.terms();
    std::vector<unsigned char> changed(r.valid.size(), 0);
    // The neighbour's kept samples around each pixel: their count, then per term the sum of
    // their luminance and of its square.
    sliding_box_sums(W, H, bounds.radius, 1 + 2 * L, [&](int y, float* const* rows) {
        const unsigned char* valid = r.valid.data() + size_t(y) * W;
        for (int x = 0; x < W; ++x) rows[0][x] = valid[x] ? 1.0f : 0.0f;
        for (int k = 0; k < L; ++k) {
            float *l = rows[1 + 2 * k], *sq = rows[2 + 2 * k];
            term_luminance_row(r.planes, k, y, l);
            for (int x = 0; x < W; ++x) l[x] *= rows[0][x], sq[x] = l[x] * l[x];
        }
    }, [&](int y, const double* const* sums) {
        const size_t row = size_t(y) * W;
        for (int k = 0; k < L; ++k) {
            const float* mean = bounds.mean[size_t(k)].data() + row;
            const float* sd = bounds.sd[size_t(k)].data() + row;
            for (int x = 0; x < W; ++x) {
                const double n = sums[0][x];  // the neighbour's samples around it
                if (!r.valid[row + size_t(x)] || n < 2.0) continue;
                const double there = sums[1 + 2 * k][x] / n;
                const double there_var = std::max(0.0, sums[2 + 2 * k][x] / n - there * there);
                // Two means of about n samples each, each with its own spread: the brighter side
                // is the noisier one, and a tolerance from one side alone would reject more of
                // the neighbours brighter than this frame than of those darker.
                if (std::abs(there - mean[x]) > gamma * std::sqrt((double(sd[x]) * sd[x] + there_var) / n))
                    changed[row + size_t(x)] = 1;
            }
        }
    });
    long long rejected = 0;
    for (size_t i = 0; i < changed.size(); ++i)
        if (changed[i]) r.valid[i] = 0, ++rejected;
    return rejected;
}

WindowMean begin_window(Image here) {
    WindowMean w;
    w.samples.assign(here.pixels(), 1);
    w.planes = std::move(here);
    return w;
}

void add_to_window(WindowMean& w, const Reprojected& n) { add_to_sum(w.planes, w.samples, n); }

std::vector<unsigned char> counted(const std::vector<unsigned char>& valid, const Image& planes, size_t b, size_t e) {
    std::vector<unsigned char> ok(valid.begin() + long(b), valid.begin() + long(e));
    for (int c = 0; c < planes.channels; ++c) {
        const float* v = planes.plane(c);
        for (size_t i = b; i < e; ++i) ok[i - b] &= std::isfinite(v[i]) ? 1 : 0;
    }
    return ok;
}

void add_to_sum(Image& sum, std::vector<unsigned char>& count, const Reprojected& n) {
    // Plane by plane over each chunk: first which pixels count, then their values.
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        const std::vector<unsigned char> ok = counted(n.valid, n.planes, b, e);
        for (int c = 0; c < sum.channels; ++c) {
            const float* v = n.planes.plane(c);
            float* s = sum.plane(c);
            for (size_t i = b; i < e; ++i)
                if (ok[i - b]) s[i] += v[i];
        }
        for (size_t i = b; i < e; ++i) count[i] += ok[i - b];
    });
}

void start_sum(Image& sum, std::vector<unsigned char>& count, Reprojected&& n) {
    sum = std::move(n.planes);
    count.assign(n.valid.size(), 0);
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        const std::vector<unsigned char> ok = counted(n.valid, sum, b, e);
        for (int c = 0; c < sum.channels; ++c) {
            float* v = sum.plane(c);
            for (size_t i = b; i < e; ++i)
                if (!ok[i - b]) v[i] = 0.0f;
        }
        for (size_t i = b; i < e; ++i) count[i] = ok[i - b];
    });
}

void finish_window(WindowMean& w) {
    Image& sum = w.planes;
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i)
            if (w.samples[i] > 1)
                for (int c = 0; c < sum.channels; ++c) sum.plane(c)[i] /= float(w.samples[i]);
    });
}

WindowMean window_mean(const Image& here, const std::vector<const Reprojected*>& neighbours) {
    WindowMean w = begin_window(here);
    for (const Reprojected* n : neighbours) add_to_window(w, *n);
    finish_window(w);
    return w;
}

}  // namespace lf
