#include "guides.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace lf {

void sanitize_guides(Guides& g) {
    for (Image* im : {&g.albedo, &g.normal, &g.depth})
        for (float& v : im->data)
            if (!std::isfinite(v)) v = 0.0f;
    for (float& d : g.depth.data)
        if (d >= 1e9f || d < 0.0f) d = 0.0f;
}

double mean_luminance(const Image& rgb) {
    double sum = 0.0;
    size_t n = 0;
    for (size_t i = 0; i < rgb.pixels(); ++i) {
        const double l = 0.2126 * rgb.plane(0)[i] + 0.7152 * rgb.plane(1)[i] + 0.0722 * rgb.plane(2)[i];
        if (std::isfinite(l)) {
            sum += std::abs(l);
            ++n;
        }
    }
    return n ? sum / double(n) : 0.0;
}

FeatureStack make_guide_features(const Guides& g, const FeatureSigmas& s, int width, int height) {
    FeatureStack fs;
    fs.width = width;
    fs.height = height;
    const size_t n = size_t(width) * height;
    const float k = 1.0f / std::sqrt(2.0f);
    auto add_scaled = [&](const Image& im, int c, float sigma) {
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / sigma;
        for (size_t i = 0; i < n; ++i) (*p)[i] = im.plane(c)[i] * scale;
        fs.planes.push_back(std::move(p));
    };
    if (s.albedo > 0 && !g.albedo.empty())
        for (int c = 0; c < 3; ++c) add_scaled(g.albedo, c, s.albedo);
    if (s.normal > 0 && !g.normal.empty())
        for (int c = 0; c < 3; ++c) add_scaled(g.normal, c, s.normal);
    if (s.depth > 0 && !g.depth.empty()) {
        // log depth: differences are relative. Misses get a value far from every hit, and equal
        // to each other, so background and foreground never mix.
        auto p = std::make_shared<Buffer>(n);
        const float scale = k / s.depth;
        for (size_t i = 0; i < n; ++i) {
            const float d = g.depth.plane(0)[i];
            (*p)[i] = d > 0.0f ? std::log(d) * scale : -1e3f;
        }
        fs.planes.push_back(std::move(p));
    }
    return fs;
}

FeatureStack add_color_feature(FeatureStack fs, const Image& illum, float sigma_color) {
    if (sigma_color <= 0) return fs;
    // Luminance of the illumination, box-prefiltered 3x3 to tame its own noise, as a log with
    // an offset of 1% of the mean: relative, and exposure invariant.
    const int W = illum.width, H = illum.height;
    const size_t n = illum.pixels();
    const float k = 1.0f / std::sqrt(2.0f);
    Buffer lum(n);
    auto p = std::make_shared<Buffer>(n);
    for (size_t i = 0; i < n; ++i) {
        const float l = 0.2126f * illum.plane(0)[i] + 0.7152f * illum.plane(1)[i] +
                        0.0722f * illum.plane(2)[i];
        lum[i] = std::isfinite(l) ? std::max(l, 0.0f) : 0.0f;
    }
    const float offset = float(std::max(0.01 * mean_luminance(illum), 1e-30));
    const float scale = k / sigma_color;
    tbb::parallel_for(0, H, [&](int y) {
        for (int x = 0; x < W; ++x) {
            float sum = 0.0f;
            int cnt = 0;
            for (int yy = std::max(0, y - 1); yy <= std::min(H - 1, y + 1); ++yy)
                for (int xx = std::max(0, x - 1); xx <= std::min(W - 1, x + 1); ++xx) {
                    sum += lum[size_t(yy) * W + xx];
                    ++cnt;
                }
            (*p)[size_t(y) * W + x] = std::log(sum / float(cnt) + offset) * scale;
        }
    });
    fs.planes.push_back(std::move(p));
    return fs;
}

FeatureStack make_features(const Guides& g, const Image& illum, const FeatureSigmas& s) {
    return add_color_feature(make_guide_features(g, s, illum.width, illum.height), illum, s.color);
}

}  // namespace lf
