#include "fireflies.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "guides.h"

namespace lf {

FireflyStats suppress_fireflies(Image& im, const FireflyParams& p) {
    FireflyStats st;
    if (p.mode == FireflyMode::Off || im.channels < 3) return st;
    const int W = im.width, H = im.height;
    const size_t n = im.pixels();
    Buffer l(n);
    double total = 0;
    for (size_t i = 0; i < n; ++i) {
        l[i] = std::max(0.0f, 0.2126f * im.plane(0)[i] + 0.7152f * im.plane(1)[i] + 0.0722f * im.plane(2)[i]);
        total += l[i];
    }
    if (total <= 0) return st;
    // The floor is relative to a trimmed mean (the brightest 0.1% left out), so that one pixel
    // at 1e30 cannot lift the floor above itself.
    Buffer sorted(l);
    const size_t drop = std::max<size_t>(1, n / 1000);
    double trimmed = 0;
    if (n > drop) {
        std::nth_element(sorted.begin(), sorted.end() - long(drop), sorted.end());
        for (size_t i = 0; i + drop < n; ++i) trimmed += sorted[i];
        trimmed /= double(n - drop);
    }
    const float floor = float(p.floor * (trimmed > 0 ? trimmed : total / double(n)));
    Image delta(W, H, 3);  // what is added to each pixel (negative at fireflies)
    double removed = 0;
    float nb[8], dev[8];
    for (int y = 0; y < H; ++y)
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
            ++st.pixels;
            removed += li - t;
            for (int c = 0; c < 3; ++c) {
                const float v = im.plane(c)[i], cut = v * (1.0f - keep);
                delta.plane(c)[i] -= cut;
                if (p.mode != FireflyMode::Spread) continue;
                // Spread over the neighbours inside the image, in equal parts.
                int cnt = 0;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        cnt += (dx || dy) && x + dx >= 0 && x + dx < W && y + dy >= 0 && y + dy < H;
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        if ((dx || dy) && x + dx >= 0 && x + dx < W && y + dy >= 0 && y + dy < H)
                            delta.at(c, x + dx, y + dy) += cut / float(cnt);
            }
        }
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < n; ++i) im.plane(c)[i] += delta.plane(c)[i];
    st.energy_removed = p.mode == FireflyMode::Spread ? 0.0 : removed / total;
    return st;
}

}  // namespace lf
