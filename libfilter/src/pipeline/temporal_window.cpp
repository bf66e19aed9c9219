#include "pipeline/temporal_window.h"

#include <algorithm>
#include <cmath>

#include "core/parallel.h"
#include "pipeline/statistics.h"

namespace lf {

LightBounds light_bounds(const Image& stack, int radius) {
    LightBounds b;
    b.radius = radius;
    const int W = stack.width, H = stack.height;
    for (int k = 0; 3 * k + 2 < stack.channels; ++k) {
        const Buffer l = term_luminance(stack, k);
        Buffer mean = box_mean(l, W, H, radius), sd = box_variance(l, mean, W, H, radius);
        parallel_chunks(l.size(), size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) sd[i] = std::sqrt(sd[i]);
        });
        b.mean.push_back(std::move(mean));
        b.sd.push_back(std::move(sd));
    }
    return b;
}

long long reject_changed_light(Reprojected& r, const LightBounds& bounds, float gamma) {
    const int W = r.planes.width, H = r.planes.height;
    const size_t N = r.valid.size();
    const int rad = bounds.radius;
    auto span = [rad](int at, int size) { return std::min(size - 1, at + rad) - std::max(0, at - rad) + 1; };
    Buffer kept(N);
    parallel_chunks(N, size_t(W), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) kept[i] = r.valid[i];
    });
    const Buffer kept_share = box_mean(kept, W, H, bounds.radius);
    std::vector<unsigned char> changed(N, 0);
    for (int k = 0; k < bounds.terms(); ++k) {
        Buffer l = term_luminance(r.planes, k), sq(N);
        parallel_chunks(N, size_t(W), [&](size_t b, size_t e) {
            for (size_t i = b; i < e; ++i) l[i] *= kept[i], sq[i] = l[i] * l[i];
        });
        const Buffer sum_share = box_mean(l, W, H, bounds.radius), sq_share = box_mean(sq, W, H, bounds.radius);
        const Buffer& mean = bounds.mean[size_t(k)];
        const Buffer& sd = bounds.sd[size_t(k)];
        parallel_chunks(N, size_t(W), [&](size_t b, size_t e) {  // whole rows
            for (size_t row = b; row < e; row += size_t(W)) {
                const int y = int(row / size_t(W));
                const float rows = float(span(y, H));
                for (int x = 0; x < W; ++x) {
                    const size_t i = row + size_t(x);
                    const float n = kept_share[i] * (float(span(x, W)) * rows);  // the neighbour's samples around it
                    if (!r.valid[i] || n < 2.0f) continue;
                    const float there = sum_share[i] / kept_share[i];
                    const float there_var = std::max(0.0f, sq_share[i] / kept_share[i] - there * there);
                    // Two means of about n samples each, each with its own spread: the brighter side
                    // is the noisier one, and a tolerance from one side alone would reject more of
                    // the neighbours brighter than this frame than of those darker.
                    if (std::abs(there - mean[i]) > gamma * std::sqrt((sd[i] * sd[i] + there_var) / n)) changed[i] = 1;
                }
            }
        });
    }
    long long rejected = 0;
    for (size_t i = 0; i < N; ++i)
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
