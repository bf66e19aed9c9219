#include "pipeline/fireflies.h"

#include "core/parallel.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "pipeline/features.h"

namespace lf {

namespace {
// Row luminance max(0, Y) of pixels [i0, i0 + W) into l, and its sum (16 float lanes, added
// in double), vectorised.
LF_ROW_KERNEL
double luminance_row(float* const* rgb, size_t i0, int W, float* l) {
    const float *r = rgb[0] + i0, *g = rgb[1] + i0, *b = rgb[2] + i0;
    float* o = l + i0;
    float lane[16] = {};
    int x = 0;
    for (; x + 16 <= W; x += 16)
        for (int j = 0; j < 16; ++j) {
            o[x + j] = std::max(0.0f, rec709(r[x + j], g[x + j], b[x + j]));
            lane[j] += o[x + j];
        }
    for (; x < W; ++x) {
        o[x] = std::max(0.0f, rec709(r[x], g[x], b[x]));
        lane[0] += o[x];
    }
    double t = 0.0;
    for (float v : lane) t += v;
    return t;
}

// The pixels of row y worth a closer look: above the floor, and above twice the mean of their
// 8 neighbours (clamped at the borders), as the scalar test below them reads them.
LF_ROW_KERNEL
void candidates_row(const float* l, int W, int H, int y, float floor, unsigned char* cand) {
    const float* m = l + size_t(y) * W;
    const float* u = l + size_t(std::max(0, y - 1)) * W;
    const float* d = l + size_t(std::min(H - 1, y + 1)) * W;
    auto at = [&](const float* row, int x) { return row[std::clamp(x, 0, W - 1)]; };
    const float* rows[3] = {u, m, d};
    auto edge = [&](int x) {
        float sum = 0;
        for (int dy = 0; dy < 3; ++dy)
            for (int dx = -1; dx <= 1; ++dx)
                if (dy != 1 || dx) sum += at(rows[dy], x + dx);
        return m[x] > floor && m[x] > 2.0f * sum / 8.0f;
    };
    if (W < 3) {
        for (int x = 0; x < W; ++x) cand[x] = edge(x);
        return;
    }
    cand[0] = edge(0);
    for (int x = 1; x < W - 1; ++x) {
        // The neighbours in the order the scalar test adds them.
        float sum = 0;
        sum += u[x - 1], sum += u[x], sum += u[x + 1];
        sum += m[x - 1], sum += m[x + 1];
        sum += d[x - 1], sum += d[x], sum += d[x + 1];
        cand[x] = m[x] > floor && m[x] > 2.0f * sum / 8.0f;
    }
    cand[W - 1] = edge(W - 1);
}
}  // namespace

namespace {

// A pixel found to be a firefly: where, what is cut from each channel, and the luminance removed.
struct Hit {
    int x, y;
    float cut[3];
    double removed;
};

// The luminance floor below which nothing is a firefly: `factor` times a trimmed mean (the
// brightest 0.1% left out), so that one pixel at 1e30 cannot lift the floor above itself;
// estimated on every 7th pixel (plenty for a mean, and 7 is prime to any row length that
// matters), every 29th above 2.5 Mpixels (a mean needs a number of samples, not a share of
// the image). The untrimmed mean where the trimmed one is 0.
float firefly_floor(const Buffer& l, double total, float factor) {
    const size_t n = l.size();
    std::vector<float> sample;
    const size_t stride = n > 2500000 ? 29 : 7;
    sample.reserve(n / stride + 1);
    for (size_t i = 0; i < n; i += stride) sample.push_back(l[i]);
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
    return float(factor * (trimmed > 0 ? trimmed : total / double(n)));
}

// Whether the candidate at (x, y) is a firefly, and if so its hit: above median + k * 1.4826 *
// MAD of its 8 neighbours (and the floor), with at most one bright neighbour.
bool firefly_at(const Buffer& l, float* const* rgb, int W, int H, int x, int y, float floor, float k, Hit& hit) {
    const size_t i = size_t(y) * W + x;
    const float li = l[i];
    float nb[8], dev[8];
    int m = 0;
    float sum = 0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            if (!dx && !dy) continue;
            const int xx = std::clamp(x + dx, 0, W - 1), yy = std::clamp(y + dy, 0, H - 1);
            nb[m] = l[size_t(yy) * W + xx];
            sum += nb[m++];
        }
    if (li <= 2.0f * sum / 8.0f) return false;  // cheap rejection: not an outlier at all
    // A firefly stands alone: two or more bright neighbours make it a feature (a small light's
    // highlight, a caustic), which is kept.
    int bright = 0;
    for (int j = 0; j < 8; ++j) bright += nb[j] > 0.25f * li;
    if (bright >= 2) return false;
    std::sort(nb, nb + 8);
    const float med = 0.5f * (nb[3] + nb[4]);
    for (int j = 0; j < 8; ++j) dev[j] = std::abs(nb[j] - med);
    std::sort(dev, dev + 8);
    const float mad = 0.5f * (dev[3] + dev[4]);
    const float t = std::max(floor, med + k * 1.4826f * mad);
    if (li <= t) return false;
    const float keep = t / li;
    hit = Hit{x, y, {}, double(li - t)};
    for (int c = 0; c < 3; ++c) hit.cut[c] = rgb[c][i] * (1.0f - keep);
    return true;
}

// Every firefly, in row order. Detection reads the input only, so the rows run in parallel.
std::vector<Hit> find_fireflies(const Buffer& l, float* const* rgb, int W, int H, float floor, float k) {
    std::vector<std::vector<Hit>> row_hits(static_cast<size_t>(H));
    tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rg) {
        std::vector<unsigned char> cand(static_cast<size_t>(W));
        for (int y = rg.begin(); y < rg.end(); ++y) {
            candidates_row(l.data(), W, H, y, floor, cand.data());
            Hit h;
            for (int x = 0; x < W; ++x)
                if (cand[size_t(x)] && firefly_at(l, rgb, W, H, x, y, floor, k, h)) row_hits[size_t(y)].push_back(h);
        }
    });
    std::vector<Hit> hits;
    for (const auto& r : row_hits) hits.insert(hits.end(), r.begin(), r.end());
    return hits;
}

// Takes the cut from a hit's pixel; with `spread`, gives it to the neighbours inside the
// image in equal parts.
void apply_hit(Image& im, int c0, const Hit& h, bool spread) {
    const int W = im.width, H = im.height;
    for (int c = 0; c < 3; ++c) im.at(c0 + c, h.x, h.y) -= h.cut[c];
    if (!spread) return;
    auto inside = [&](int dx, int dy) { return (dx || dy) && h.x + dx >= 0 && h.x + dx < W && h.y + dy >= 0 && h.y + dy < H; };
    int cnt = 0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) cnt += inside(dx, dy);
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
            if (inside(dx, dy))
                for (int c = 0; c < 3; ++c) im.at(c0 + c, h.x + dx, h.y + dy) += h.cut[c] / float(cnt);
}

}  // namespace

FireflyStats suppress_fireflies(Image& im, const FireflyParams& p, int c0) {
    FireflyStats st;
    if (p.mode == FireflyMode::Off || im.channels < c0 + 3) return st;
    const int W = im.width, H = im.height;
    float* rgb[3] = {im.plane(c0), im.plane(c0 + 1), im.plane(c0 + 2)};
    Buffer l(im.pixels());
    // Per-row sums added in row order: the same total for any thread count.
    std::vector<double> row_total(size_t(H), 0.0);
    tbb::parallel_for(0, H, [&](int y) { row_total[size_t(y)] = luminance_row(rgb, size_t(y) * W, W, l.data()); });
    double total = 0;
    for (double t : row_total) total += t;
    if (total <= 0) return st;
    const float floor = firefly_floor(l, total, p.floor);
    const std::vector<Hit> hits = find_fireflies(l, rgb, W, H, floor, p.k);
    double removed = 0;
    for (const Hit& h : hits) removed += h.removed;
    if (p.mode == FireflyMode::Clamp && removed / total > p.max_clipped) return st;
    st.pixels = (long long)hits.size();
    for (const Hit& h : hits) apply_hit(im, c0, h, p.mode == FireflyMode::Spread);
    st.energy_removed = p.mode == FireflyMode::Spread ? 0.0 : removed / total;
    return st;
}

}  // namespace lf
