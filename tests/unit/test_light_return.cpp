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

// A filter that took light from a dim strip beside a bright edge (a one-sided kernel over the
// strip's gradient, on a render of many samples). The fine scales give more than half of it
// back to the strip it was taken from, though the strip's light is a seventh of the bright
// side's: spread in proportion to each pixel's own light, most of it would go to the bright
// side. Kernels that straddle the edge still give part of it across.
TEST(LightReturn, ADimStripBesideABrightEdgeGetsMostOfItsLightBack) {
    constexpr int kSize = 64, kEdge = 32, kStrip = 4;
    constexpr float kBright = 1.4f, kDim = 0.2f, kTaken = 0.03f;
    Image clean(kSize, kSize, 3), input(kSize, kSize, 3);
    std::mt19937 rng(11);
    std::normal_distribution<float> noise(0.0f, 0.04f);  // relative
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
                const float v = x < kEdge ? kBright : kDim;
                clean.at(c, x, y) = v;
                input.at(c, x, y) = v * (1.0f + noise(rng));
            }
    Image out = clean;  // the filter's output: the noise gone, and light taken from the strip
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < kSize; ++y)
            for (int x = kEdge; x < kEdge + kStrip; ++x) out.at(c, x, y) -= kTaken;
    // What the output gained over the input on columns [x0, x1), per pixel and channel.
    auto gained = [&](int x0, int x1) {
        double s = 0.0;
        for (int c = 0; c < 3; ++c)
            for (int y = 0; y < kSize; ++y)
                for (int x = x0; x < x1; ++x) s += double(out.at(c, x, y)) - input.at(c, x, y);
        return s / (3.0 * kSize * (x1 - x0));
    };
    const LightReturn lr = return_light(out, input, 3);
    EXPECT_NEAR(lr.balance, 0.0, 1e-6);
    const double strip = gained(kEdge, kEdge + kStrip), bright = gained(kEdge - kStrip, kEdge);
    RecordProperty("strip_left_dark", std::to_string(-strip / kTaken));
    RecordProperty("bright_side_raised", std::to_string(bright / kTaken));
    EXPECT_GT(strip, -0.5 * kTaken);  // more than half of what was taken is back in the strip
    EXPECT_LT(bright, 0.375 * kTaken);
}

// A band 4 px wide where the filters kept a fifth of a dim render's light (a render of many
// samples: 2% noise). The band's own edges make most of its residual's local variance, which
// is not the input's noise: its neighbours' differences tell the noise, and the fine scales
// take the band for the filters' error and give most of its light back there. Were the band
// taken for noise, most of its light would stay missing and its blocks' means would be more
// wrong than the input's.
TEST(LightReturn, ABandTheFiltersDarkenedStandsOutOfTheNoise) {
    constexpr int kSize = 64, kBand = 4, kAt = 30;
    constexpr float kDim = 0.05f, kKept = 0.2f;
    Image clean(kSize, kSize, 3, kDim), input(kSize, kSize, 3);
    std::mt19937 rng(13);
    std::normal_distribution<float> noise(0.0f, 0.02f);  // relative
    for (float& v : input.data) v = kDim * (1.0f + noise(rng));
    Image out = clean;
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < kSize; ++y)
            for (int x = kAt; x < kAt + kBand; ++x) out.at(c, x, y) *= kKept;
    const LightReturn lr = return_light(out, input, 3);
    EXPECT_NEAR(lr.balance, 0.0, 1e-6);
    double gained = 0.0;
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < kSize; ++y)
            for (int x = kAt; x < kAt + kBand; ++x) gained += double(out.at(c, x, y)) - input.at(c, x, y);
    const double left_dark = -gained / (3.0 * kSize * kBand) / (kDim * (1.0f - kKept));
    RecordProperty("band_left_dark", std::to_string(left_dark));
    EXPECT_LT(left_dark, 0.7);
    EXPECT_LT(relmse_low_frequency(out, clean), relmse_low_frequency(input, clean));
}
