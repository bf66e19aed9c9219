#include "fireflies.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "guides.h"

namespace lf {

FireflyStats suppress_fireflies(Image& im, const FireflyParams& p, int c0) {
    FireflyStats st;
    if (p.mode == FireflyMode::Off || im.channels < c0 + 3) return st;
    const int W = im.width, H = im.height;
    const size_t n = im.pixels();
    float* rgb[3] = {im.plane(c0), im.plane(c0 + 1), im.plane(c0 + 2)};
    Buffer l(n);
    // Per-row sums added in row order: the same total for any thread count.
    std::vector<double> row_total(size_t(H), 0.0);
    tbb::parallel_for(0, H, [&](int y) {
        double t = 0;
        for (size_t i = size_t(y) * W; i < size_t(y + 1) * W; ++i) {
            l[i] = std::max(0.0f, 0.2126f * rgb[0][i] + 0.7152f * rgb[1][i] + 0.0722f * rgb[2][i]);
            t += l[i];
        }
        row_total[size_t(y)] = t;
    });
    double total = 0;
    for (double t : row_total) total += t;
    if (total <= 0) return st;
    // The floor is relative to a trimmed mean (the brightest 0.1% left out), so that one pixel
    // at 1e30 cannot lift the floor above itself; estimated on every 7th pixel (plenty for a
    // mean, and 7 is prime to any row length that matters).
    std::vector<float> sample;
    for (size_t i = 0; i < n; i += 7) sample.push_back(l[i]);
    const size_t drop = std::max<size_t>(1, sample.size() / 1000);
    double trimmed = 0;
    if (sample.size() > drop) {
        // The sum of the smallest size - drop: those below the cut, and the cut for the rest.
        const size_t keep = sample.size() - drop;
        const float cut = kth_smallest(sample, keep);
        size_t below = 0;
        for (float v : sample)
            if (v < cut) trimmed += v, ++below;
        trimmed += double(keep - below) * cut;
        trimmed /= double(keep);
    }
    const float floor = float(p.floor * (trimmed > 0 ? trimmed : total / double(n)));
    // Fireflies are rare: find them all first (detection reads the input only), then apply.
    struct Hit { int x, y; float cut[3]; double removed; };
    std::vector<std::vector<Hit>> row_hits(static_cast<size_t>(H));
    tbb::parallel_for(0, H, [&](int y) {
        std::vector<Hit>& hits = row_hits[size_t(y)];
        float nb[8], dev[8];
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            const float li = l[i];
            if (li <= floor) continue;
            int m = 0;
            float sum = 0;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    if (!dx && !dy) continue;
                    const int xx = std::clamp(x + dx, 0, W - 1), yy = std::clamp(y + dy, 0, H - 1);
                    nb[m] = l[size_t(yy) * W + xx];
                    sum += nb[m++];
                }
            if (li <= 2.0f * sum / 8.0f) continue;  // cheap rejection: not an outlier at all
            // A firefly stands alone: two or more bright neighbours make it a feature (a small
            // light's highlight, a caustic), which is kept.
            int bright = 0;
            for (int k = 0; k < 8; ++k) bright += nb[k] > 0.25f * li;
            if (bright >= 2) continue;
            std::sort(nb, nb + 8);
            const float med = 0.5f * (nb[3] + nb[4]);
            for (int k = 0; k < 8; ++k) dev[k] = std::abs(nb[k] - med);
            std::sort(dev, dev + 8);
            const float mad = 0.5f * (dev[3] + dev[4]);
            const float t = std::max(floor, med + p.k * 1.4826f * mad);
            if (li <= t) continue;
            const float keep = t / li;
            Hit h{x, y, {}, double(li - t)};
            for (int c = 0; c < 3; ++c) h.cut[c] = rgb[c][i] * (1.0f - keep);
            hits.push_back(h);
        }
    });
    std::vector<Hit> hits;
    double removed = 0;
    for (const auto& r : row_hits)
        for (const Hit& h : r) hits.push_back(h), removed += h.removed;
    st.pixels = (long long)hits.size();
    for (const Hit& h : hits) {
        for (int c = 0; c < 3; ++c) im.at(c0 + c, h.x, h.y) -= h.cut[c];
        if (p.mode != FireflyMode::Spread) continue;
        // Spread over the neighbours inside the image, in equal parts.
        int cnt = 0;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
                cnt += (dx || dy) && h.x + dx >= 0 && h.x + dx < W && h.y + dy >= 0 && h.y + dy < H;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
                if ((dx || dy) && h.x + dx >= 0 && h.x + dx < W && h.y + dy >= 0 && h.y + dy < H)
                    for (int c = 0; c < 3; ++c) im.at(c0 + c, h.x + dx, h.y + dy) += h.cut[c] / float(cnt);
    }
    st.energy_removed = p.mode == FireflyMode::Spread ? 0.0 : removed / total;
    return st;
}

}  // namespace lf
