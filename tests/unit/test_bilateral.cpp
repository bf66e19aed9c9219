// The full cross-bilateral filter and its exp; the invariants every filter keeps are in
// test_filters.cpp.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>
#include <random>

#include "filters/bilateral.h"
#include "filters/run_filter.h"
#include "pipeline/shared_guides.h"
#include "pipeline/view_layer_denoiser.h"
#include "support/synthetic.h"
#include "simd/vec.h"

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

// The colour term from a per-pixel variance (two halves): each pixel's bandwidth follows its
// own relative noise, shared out around the term's noise figure.
namespace {

constexpr int kW = 64, kH = 64;

// Luminance 1 with a horizontal edge up to 2 at y = 32 in the clean columns x < 16;
// Gaussian noise of standard deviation 0.2 in the others, which are the most of the image.
Image edge_and_noise(unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> n(0.0f, 0.2f);
    Image im(kW, kH, 3);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
            const float v = x < 16 ? (y < 32 ? 1.0f : 2.0f) : std::max(0.0f, 1.0f + n(rng));
            for (int c = 0; c < 3; ++c) im.at(c, x, y) = v;
        }
    return im;
}
// The variance those pixels have, in the a-trous form a term's variance comes in (twice a
// pixel's: half_variance.h); a little in the clean columns, as a render has.
Buffer edge_and_noise_variance() {
    Buffer v(size_t(kW) * kH);
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) v[size_t(y) * kW + x] = 2.0f * (x < 16 ? 0.002f * 0.002f : 0.2f * 0.2f);
    return v;
}

}  // namespace

TEST(ColourFeatures, APixelsBandwidthFollowsItsOwnNoiseWithinAFactorOfTwo) {
    const Image in = edge_and_noise(3);
    Buffer var = edge_and_noise_variance();
    var[size_t(40) * kW + 40] = std::numeric_limits<float>::quiet_NaN();
    const float sigma = 3.0f, noise = 0.2f;
    const ColourFeatures plain = color_features(in, sigma, {noise});
    const ColourFeatures per_pixel = color_features(in, sigma, {noise}, {var.data()});
    ASSERT_EQ(plain.planes.size(), 1u);
    EXPECT_EQ(plain.scale_of(0), nullptr);  // the bandwidth is in the plane
    const float* s = per_pixel.scale_of(0);
    ASSERT_NE(s, nullptr);
    const float term = 1.0f / (sigma * noise);  // the term's own bandwidth, as a scale
    // Far inside the noisy columns, about the term's bandwidth (the median pixel's; each
    // pixel's relative noise is over its own box mean, which the noise moves); far inside the
    // clean ones, whose noise is a hundredth of it, half the width, no narrower.
    EXPECT_NEAR(s[size_t(20) * kW + 50], term, 0.15f * term);
    EXPECT_NEAR(s[size_t(20) * kW + 4], 2.0f * term, 1e-3f * term);
    // The plane with a scale is the plain plane with its bandwidth taken out.
    const size_t i = size_t(20) * kW + 50;
    EXPECT_NEAR(per_pixel.planes[0][i] * term, plain.planes[0][i], 1e-5f * std::abs(plain.planes[0][i]) + 1e-6f);
    for (size_t j = 0; j < var.size(); ++j) ASSERT_TRUE(std::isfinite(s[j])) << j;  // a NaN variance too
}

TEST(ColourFeatures, TheHalvesVarianceKeepsACleanEdgeThatTheTermsNoiseFigureBlurs) {
    // Every filter of the bilateral family: one noise figure per term (the noisy columns')
    // makes the colour term wide enough to blur the clean edge; each pixel's own variance
    // narrows it there, and leaves the noisy part as smooth.
    const Image in = edge_and_noise(5);
    const Buffer var = edge_and_noise_variance();
    Guides flat{Image(kW, kH, 3, 0.5f), Image(kW, kH, 3, 0.0f), Image(kW, kH, 1, 2.0f)};
    for (const char* type : {"bilateral", "separable", "manifold"}) {
        FilterSettings s;
        s.type = type;
        const SharedGuides g = make_shared_guides(flat, s, kW, kH);
        const Image by_figure = run_filter(s, {{Pass::DiffInd, 0.2}}, in, g).out;
        const Image by_pixel = run_filter(s, {{Pass::DiffInd, 0.2, nullptr, var.data()}}, in, g).out;
        // The edge: the clean columns' error against the step itself.
        auto edge_error = [&](const Image& out) {
            double e = 0;
            for (int y = 24; y < 40; ++y)
                for (int x = 2; x < 14; ++x) e += std::pow(out.at(0, x, y) - (y < 32 ? 1.0 : 2.0), 2);
            return e;
        };
        // What is left of the noise, far from the clean columns.
        auto residual = [&](const Image& out) {
            double e = 0;
            for (int y = 8; y < 56; ++y)
                for (int x = 32; x < 60; ++x) e += std::pow(out.at(0, x, y) - 1.0, 2);
            return e;
        };
        EXPECT_LT(edge_error(by_pixel), 0.7 * edge_error(by_figure)) << type;
        EXPECT_GT(edge_error(by_figure), 0.0) << type;
        EXPECT_LT(residual(by_pixel), 1.1 * residual(by_figure)) << type;
        EXPECT_LT(residual(by_pixel), 0.5 * residual(in)) << type;
    }
}
