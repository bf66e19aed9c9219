// The light return (pipeline/light_return.h), and the pipeline keeping the light of sparse
// bright samples over black.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "pipeline/light_return.h"
#include "quality/metrics.h"
#include "pipeline/view_layer_denoiser.h"
#include "support/filter_one.h"

using namespace lf;

namespace {

double mean_rgb(const Image& im) {
    double s = 0;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < im.pixels(); ++i) s += im.plane(c)[i];
    return s / (3.0 * double(im.pixels()));
}

// Black, with one pixel in a hundred at `value`: light that arrives in rare, bright samples.
Image sparse_samples(int w, int h, float value, unsigned seed) {
    Image im(w, h, 3, 0.0f);
    std::mt19937 rng(seed);
    std::uniform_int_distribution<int> px(0, w * h - 1);
    for (int k = 0; k < w * h / 100; ++k) {
        const int i = px(rng);
        for (int c = 0; c < 3; ++c) im.plane(c)[i] = value;
    }
    return im;
}

}  // namespace

TEST(LightReturn, GivesBackWhatTheOutputLostWhereLightIs) {
    Image input(40, 30, 3, 0.0f);
    for (int y = 0; y < 30; ++y)
        for (int x = 20; x < 40; ++x)
            for (int c = 0; c < 3; ++c) input.at(c, x, y) = 1.0f + 0.1f * float((x * 7 + y * 3) % 5);
    Image out = input;
    for (float& v : out.data) v *= 0.9f;  // a filter that lost a tenth of the light
    const LightReturn lr = return_light(out, input, 4);
    EXPECT_NEAR(lr.balance, 0.0, 1e-6);
    EXPECT_NEAR(lr.returned / lr.input_total, 0.1, 1e-6);
    EXPECT_EQ(lr.held_back, 0.0);
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 20; ++x) ASSERT_EQ(out.at(1, x, y), 0.0f) << x << "," << y;  // black stays black
    Image same = input;
    const LightReturn none = return_light(same, input, 0);
    EXPECT_EQ(none.returned, 0.0);
    EXPECT_EQ(same.data, input.data);
}

// A filter's blotches on a render of many samples: its output is 3% too bright or too dark in
// blocks of 8x8, where the input's noise makes each block's mean wrong by 0.1%. The light
// return at its radius alone leaves about half of their error in the blocks' means (a blur of
// sigma 4.5 passes a fifth of a pattern of 16 px period); the fine scales find them standing
// out of the noise and give the input's light back there, but for what their kernels carry
// across the blocks' edges.
TEST(LightReturn, BlotchesOverTheInputsNoiseGoBackAtTheFineScales) {
    constexpr int kSize = 64;
    Image clean(kSize, kSize, 3, 0.5f), input(kSize, kSize, 3), blotched(kSize, kSize, 3);
    std::mt19937 rng(3);
    std::normal_distribution<float> noise(0.0f, 0.01f);
    std::vector<float> sign(64);
    for (float& v : sign) v = rng() % 2 ? 1.0f : -1.0f;
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                input.at(c, x, y) = 0.5f + noise(rng);
                blotched.at(c, x, y) = 0.5f * (1.0f + 0.03f * sign[size_t(y / 8 * 8 + x / 8)]);
            }
    const double input_lf = relmse_low_frequency(input, clean), blotched_lf = relmse_low_frequency(blotched, clean);
    ASSERT_GT(blotched_lf, 10 * input_lf);
    Image out = blotched;
    const LightReturn lr = return_light(out, input, 4);
    EXPECT_NEAR(lr.balance, 0.0, 1e-6);
    EXPECT_LT(relmse_low_frequency(out, clean), 0.15 * blotched_lf);
    EXPECT_LT(relmse(out, clean), 0.5 * relmse(blotched, clean));
    EXPECT_LT(relmse(out, clean), 0.5 * relmse(input, clean));  // the noise is not given back
}

// A mean over frames fetched bilinearly holds noise shared between neighbouring pixels. The
// fine scales, which take the pixels to be independent, give part of it back to an output
// that has none; the radius alone does not, so a window's light stage leaves them out.
TEST(LightReturn, TheFineScalesLeftOutGiveBackNoNoiseSharedBetweenPixels) {
    constexpr int kSize = 64;
    Image clean(kSize, kSize, 3, 0.5f), white(kSize, kSize, 3), input(kSize, kSize, 3);
    std::mt19937 rng(5);
    std::normal_distribution<float> noise(0.0f, 0.04f);
    for (float& v : white.data) v = noise(rng);
    for (int c = 0; c < 3; ++c)  // each pixel the mean of a 2x2 block of the white noise
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                const int x1 = std::min(x + 1, kSize - 1), y1 = std::min(y + 1, kSize - 1);
                input.at(c, x, y) = 0.5f + 0.25f * (white.at(c, x, y) + white.at(c, x1, y) + white.at(c, x, y1) +
                                                    white.at(c, x1, y1));
            }
    Image with_fine = clean, without = clean;  // a filter that took all the noise out
    return_light(with_fine, input, 4);
    const LightReturn lr = return_light(without, input, 4, false);
    EXPECT_NEAR(lr.balance, 0.0, 1e-6);
    RecordProperty("relmse_with_fine", std::to_string(relmse(with_fine, clean)));
    RecordProperty("relmse_without", std::to_string(relmse(without, clean)));
    RecordProperty("relmse_input", std::to_string(relmse(input, clean)));
    EXPECT_LT(relmse(without, clean), 0.5 * relmse(with_fine, clean));
    EXPECT_LT(relmse(without, clean), 0.1 * relmse(input, clean));
}

TEST(LightReturn, HoldsBackABrokenSample) {
    Image input(32, 32, 3, 1.0f);
    for (int c = 0; c < 3; ++c) input.at(c, 16, 16) = 1e30f;
    Image out(32, 32, 3, 1.0f);  // the filter removed the spike
    const LightReturn lr = return_light(out, input, 4);
    EXPECT_GT(lr.held_back, 0.99 * 3e30);
    for (float v : out.data) ASSERT_LE(v, 1.0f + 8.0f + 1e-3f);  // at most 8 times a pixel's light more
}

TEST(LightReturn, EveryFilterKeepsTheLightOfSparseSamplesOverBlack) {
    const Image samples = sparse_samples(64, 64, 50.0f, 7);
    const double expected = mean_rgb(samples);
    ASSERT_GT(expected, 0.3);
    for (const char* type : lf::test::every_filter()) {
        FilterSettings s;
        s.type = type;
        s.fireflies.mode = FireflyMode::Off;  // every sample here is a lone bright pixel
        Image combined(64, 64, 4, 1.0f);
        std::copy(samples.data.begin(), samples.data.end(), combined.data.begin());
        const Image flat_albedo(64, 64, 3, 0.5f), normal(64, 64, 3, 0.0f), depth(64, 64, 1, 2.0f);
        Image n = normal;
        for (size_t i = 0; i < n.pixels(); ++i) n.plane(2)[i] = 1.0f;
        const ViewLayerResult r = process_view_layer(view_layer_from_images(combined, flat_albedo, n, depth), s, false);
        EXPECT_NEAR(mean_rgb(r.denoised) / expected, 1.0, 0.005) << type;
        FilterSettings off = s;
        off.light_radius = 0;
        const ViewLayerResult lost = process_view_layer(view_layer_from_images(combined, flat_albedo, n, depth), off, false);
        EXPECT_LT(std::abs(mean_rgb(r.denoised) / expected - 1.0), std::abs(mean_rgb(lost.denoised) / expected - 1.0) + 1e-9)
            << type << ": the return does not make it worse";
    }
}
