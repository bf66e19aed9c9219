// The full cross-bilateral filter and its exp; the invariants every filter keeps are in
// test_filters.cpp.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <random>

#include "bilateral.h"
#include "denoise.h"
#include "synthetic.h"

using namespace lf;

using lf::test::noise_image;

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

TEST(Bilateral, FastLogMatchesLog) {
    // Every normal float magnitude, and the mantissas around the sqrt(2) switch.
    for (float x = 1.2e-38f; x < 3e38f; x *= 1.37f) ASSERT_NEAR(fast_log(x), std::log(x), 2e-6f + 1e-6f * std::abs(std::log(x))) << x;
    for (float m = 1.40f; m < 1.43f; m += 1e-4f) ASSERT_NEAR(fast_log(m), std::log(m), 3e-7f) << m;
    for (float m = 0.99f; m < 1.01f; m += 1e-5f) ASSERT_NEAR(fast_log(m), std::log(m), 3e-7f) << m;
}

TEST(Bilateral, FastExpMatchesExp) {
    for (float x = -90.0f; x <= 0.0f; x += 0.01f) {
        const float e = std::exp(x), f = fast_exp_neg(x);
        ASSERT_GE(f, 1e-38f) << x;  // never a denormal, never 0
        if (x > -87.0f) ASSERT_NEAR(f, e, 4e-5f * e) << x;
        else ASSERT_LE(f, 2e-38f) << x;
    }
}

