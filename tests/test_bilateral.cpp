// Invariants of the full cross-bilateral filter, on synthetic images and on a real render.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <random>

#include "bilateral.h"
#include "denoise.h"

using namespace lf;

namespace {
Guides random_guides(int w, int h, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Guides g;
    g.albedo = Image(w, h, 3);
    g.normal = Image(w, h, 3);
    g.depth = Image(w, h, 1);
    for (float& v : g.albedo.data) v = u(rng);
    for (float& v : g.normal.data) v = 2 * u(rng) - 1;
    for (float& v : g.depth.data) v = 1 + 10 * u(rng);
    return g;
}
Image noise_image(int w, int h, unsigned seed) {
    std::mt19937 rng(seed);
    std::exponential_distribution<float> e(1.0f);
    Image im(w, h, 3);
    for (float& v : im.data) v = e(rng);
    return im;
}
}  // namespace

TEST(Bilateral, ConstantImageIsUnchanged) {
    Image c(37, 23, 3);
    for (int ch = 0; ch < 3; ++ch) std::fill(c.plane(ch), c.plane(ch) + c.pixels(), 0.3f + 0.2f * ch);
    const Image out = bilateral(c, random_guides(37, 23, 1), BilateralParams{});
    for (int ch = 0; ch < 3; ++ch)
        for (size_t i = 0; i < c.pixels(); ++i) ASSERT_NEAR(out.plane(ch)[i], c.plane(ch)[i], 1e-6f);
}

TEST(Bilateral, ReducesNoiseWhereFeaturesAgree) {
    Guides flat;
    flat.albedo = Image(64, 64, 3, 0.5f);
    flat.normal = Image(64, 64, 3, 0.0f);
    flat.depth = Image(64, 64, 1, 2.0f);
    const Image in = noise_image(64, 64, 2);
    const Image out = bilateral(in, flat, BilateralParams{});
    auto var = [](const Image& im) {
        double m = 0, s = 0;
        for (float v : im.data) m += v;
        m /= double(im.data.size());
        for (float v : im.data) s += (v - m) * (v - m);
        return s / double(im.data.size());
    };
    EXPECT_LT(var(out), 0.2 * var(in));
}

TEST(Bilateral, FiniteForFiniteInputWithDegenerateFeatures) {
    const int w = 31, h = 17;
    Guides g = random_guides(w, h, 3);
    for (int x = 0; x < w; ++x) {  // a background row: zero normals, no depth, black albedo
        for (int c = 0; c < 3; ++c) g.normal.at(c, x, 0) = 0, g.albedo.at(c, x, 0) = 0;
        g.depth.at(0, x, 0) = 0;
        g.depth.at(0, x, 1) = 1e10f;
    }
    sanitize_guides(g);
    Image in = noise_image(w, h, 4);
    in.at(0, 3, 3) = 1e30f;  // extreme but finite
    for (int radius : {0, 1, 6, 40}) {
        BilateralParams p;
        p.radius = radius;
        const Image out = bilateral(in, g, p);
        for (float v : out.data) ASSERT_TRUE(std::isfinite(v)) << "radius " << radius;
    }
}

TEST(Bilateral, ExposureDoesNotChangeTheWeights) {
    const Guides g = random_guides(40, 40, 5);
    const Image in = noise_image(40, 40, 6);
    const Image a = bilateral(in, g, BilateralParams{});
    for (float k : {1e-3f, 1e3f}) {
        Image scaled = in;
        for (float& v : scaled.data) v *= k;
        const Image b = bilateral(scaled, g, BilateralParams{});
        for (size_t i = 0; i < a.data.size(); ++i)
            ASSERT_NEAR(b.data[i] / k, a.data[i], 1e-4f * std::abs(a.data[i]) + 1e-6f) << "k " << k;
    }
}

TEST(Bilateral, FastExpMatchesExp) {
    for (float x = -90.0f; x <= 0.0f; x += 0.01f) {
        const float e = std::exp(x), f = fast_exp_neg(x);
        ASSERT_GE(f, 1e-38f) << x;  // never a denormal, never 0
        if (x > -87.0f) ASSERT_NEAR(f, e, 4e-5f * e) << x;
        else ASSERT_LE(f, 2e-38f) << x;
    }
}

TEST(Bilateral, SameBitsWithOneAndTwoThreadsOnARealRender) {
    ExrFile f = open_exr(std::string(LF_FIXTURES) + "/box_4spp.exr");
    const LayerPasses lp = f.layers().at(0);
    FilterSettings s;
    LayerResult one, two;
    tbb::task_arena(1).execute([&] { one = denoise_layer(f, lp, s, false); });
    tbb::task_arena(2).execute([&] { two = denoise_layer(f, lp, s, false); });
    ASSERT_EQ(one.denoised.data.size(), two.denoised.data.size());
    EXPECT_EQ(std::memcmp(one.denoised.data.data(), two.denoised.data.data(), one.denoised.data.size() * 4), 0);
    EXPECT_EQ(one.plan.path, Path::LightPasses);
    EXPECT_LT(one.recombination_error, 1e-5);
    for (float v : one.denoised.data) ASSERT_TRUE(std::isfinite(v));
}
