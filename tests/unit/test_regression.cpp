// The first-order regression filter on synthetic planes: what a linear model of the features
// must do (recover light that is linear in them, keep an edge the features see), how the
// per-pixel variance weighs samples, masks, and the window's size from the noise.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/parallel.h"
#include "filters/auto.h"
#include "filters/regression.h"
#include "filters/run_filter.h"
#include "pipeline/shared_guides.h"
#include "pipeline/guides.h"

using namespace lf;

namespace {

constexpr int W = 48, H = 150;  // three bands of rows

// Normals that turn across the image (a curved surface), one albedo, depth growing down.
Guides curved_surface() {
    Guides g{Image(W, H, 3, 0.5f), Image(W, H, 3), Image(W, H, 1)};
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const float a = 1.2f * (float(x) / W - 0.5f);
            g.normal.at(0, x, y) = std::sin(a), g.normal.at(2, x, y) = std::cos(a);
            g.depth.at(0, x, y) = 2.0f + 0.02f * float(y);
        }
    return g;
}

// The feature planes the filter takes, and the log depth.
struct Features {
    FeatureStack fs;
    Buffer log_depth;
};
Features features_of(const Guides& g) {
    return {make_guide_features(g, FeatureSigmas{0.1f, 0.3f, 0.0f, 0.0f}, W, H), log_depth_plane(g.depth)};
}

// Light that is a linear function of the normal's x and the log depth, the same in R, G, B.
Image linear_light(const Guides& g) {
    Image im(W, H, 3);
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x)
                im.at(c, x, y) = 0.6f + 0.4f * g.normal.at(0, x, y) + 0.3f * std::log(g.depth.at(0, x, y));
    return im;
}

Image with_noise(const Image& clean, float sigma, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> n(0.0f, sigma);
    Image im = clean;
    for (float& v : im.data) v = std::max(0.0f, v + n(rng));
    return im;
}

double rmse(const Image& a, const Image& b) {
    double s = 0;
    for (size_t i = 0; i < a.data.size(); ++i) s += double(a.data[i] - b.data[i]) * (a.data[i] - b.data[i]);
    return std::sqrt(s / double(a.data.size()));
}

Image run(const Image& in, const Features& f, int radius, const unsigned char* mask = nullptr,
          const float* variance = nullptr, const float* difference = nullptr,
          std::vector<RegressionChoice>* chosen = nullptr) {
    Image out;
    const std::vector<RegressionChoice> c = regression(in, f.fs, f.log_depth, {{radius, mask, variance, difference}}, out);
    if (chosen) *chosen = c;
    return out;
}

}  // namespace

TEST(Regression, RecoversLightThatIsLinearInTheFeatures) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    const Image clean = linear_light(g);
    EXPECT_LT(rmse(run(clean, f, 4), clean), 2e-3);  // the model holds it, but for the ridge's shrinkage
    const Image noisy = with_noise(clean, 0.1f, 1);
    const double before = rmse(noisy, clean), after = rmse(run(noisy, f, 4), clean);
    EXPECT_LT(after, 0.25 * before) << before << " -> " << after;
}

TEST(Regression, KeepsAnEdgeTheAlbedoSees) {
    // Two materials side by side, one lit twice as brightly as the other (a glossy pass
    // keeps its albedo term); a box mean of the window would mix them at the edge.
    Guides g = curved_surface();
    Image clean(W, H, 3);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const bool right = x >= W / 2;
            for (int c = 0; c < 3; ++c) g.albedo.at(c, x, y) = right ? 0.8f : 0.2f, clean.at(c, x, y) = right ? 1.0f : 0.5f;
        }
    const Features f = features_of(g);
    const Image out = run(with_noise(clean, 0.05f, 2), f, 6);
    // Two pixels from the edge, a box of radius 6 would be 4/13 the other material (0.15 off);
    // next to it, the albedo's 3x3 prefilter (features.h) is a mix the model interpolates.
    for (int y = 0; y < H; ++y)
        for (int x : {W / 2 - 3, W / 2 - 2, W / 2 + 1, W / 2 + 2})
            ASSERT_NEAR(out.at(0, x, y), clean.at(0, x, y), 0.05) << x << "," << y;
}

TEST(Regression, TheVarianceWeighsEachSample) {
    // One sample far brighter than its neighbours: with its variance measured (two halves), it
    // weighs little in its neighbours' fits; with no variance given, the 3x3 estimate sees it.
    const Guides g = curved_surface();
    const Features f = features_of(g);
    Image in = with_noise(Image(W, H, 3, 0.5f), 0.02f, 6);
    for (int c = 0; c < 3; ++c) in.at(c, 20, 20) = 50.0f;
    Buffer variance(in.pixels(), 0.01f);
    variance[size_t(20) * W + 20] = 1e4f;
    const Image flat = run(in, f, 3), weighed = run(in, f, 3, nullptr, variance.data());
    Buffer uniform(in.pixels(), 0.01f);
    const Image unweighed = run(in, f, 3, nullptr, uniform.data());
    EXPECT_GT(unweighed.at(0, 22, 20), 0.5f + 0.5f);  // the sample spread over its window
    EXPECT_LT(weighed.at(0, 22, 20), 0.5f + 0.01f);
    EXPECT_LT(flat.at(0, 22, 20), unweighed.at(0, 22, 20));
}

TEST(Regression, OutsideItsMaskATermPassesThroughAndGivesNoSamples) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    const Image noisy = with_noise(linear_light(g), 0.1f, 3);
    Image in = noisy;
    std::vector<unsigned char> mask(in.pixels(), 1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < 10; ++x) {
            mask[size_t(y) * W + x] = 0;
            for (int c = 0; c < 3; ++c) in.at(c, x, y) = 1e6f;  // would ruin every fit it entered
        }
    const Image out = run(in, f, 4, mask.data());
    for (int y = 0; y < H; ++y) {
        EXPECT_EQ(out.at(1, 5, y), 1e6f);
        EXPECT_LT(out.at(1, 12, y), 2.0f);
    }
}

TEST(Regression, NoiseFreeTermsPassThroughAndTheWindowGrowsWithTheNoise) {
    EXPECT_EQ(regression_radius(0.5 * kNoiseFreeLevel, 8), 0);
    EXPECT_EQ(regression_radius(kNoiseFreeLevel, 8), 1);
    EXPECT_LT(regression_radius(0.1, 8), regression_radius(0.3, 8));
    EXPECT_EQ(regression_radius(10.0, 8), 8);
    const Guides g = curved_surface();
    const Features f = features_of(g);
    const Image noisy = with_noise(linear_light(g), 0.1f, 4);
    Image out;
    regression(noisy, f.fs, f.log_depth, {RegressionTerm{}}, out);
    EXPECT_EQ(out.data, noisy.data);
}

TEST(Regression, TheSameForAnyThreadCount) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    Image noisy = with_noise(linear_light(g), 0.2f, 5);
    Image two(W, H, 6);  // two terms: every band of each runs as its own task
    std::copy(noisy.data.begin(), noisy.data.end(), two.data.begin());
    std::copy(noisy.data.begin(), noisy.data.end(), two.data.begin() + long(noisy.data.size()));
    Image one_thread, many;
    const std::vector<RegressionTerm> terms = {{3}, {5}};
    run_on_threads(1, [&] { regression(two, f.fs, f.log_depth, terms, one_thread); });
    run_on_threads(0, [&] { regression(two, f.fs, f.log_depth, terms, many); });
    EXPECT_EQ(one_thread.data, many.data);
}

// Two halves of Gaussian noise around the light, as two renders of half the samples each.
struct Halves {
    Image mean;
    Buffer difference;  // (A - B) / 2, in luminance
};
Halves halves_of(const Image& clean, float sigma, unsigned seed) {
    const Image a = with_noise(clean, sigma, seed), b = with_noise(clean, sigma, seed + 100);
    Halves h{Image(W, H, 3), Buffer(clean.pixels())};
    for (size_t i = 0; i < a.data.size(); ++i) h.mean.data[i] = 0.5f * (a.data[i] + b.data[i]);
    for (size_t i = 0; i < clean.pixels(); ++i) {
        float d = 0;
        for (int c = 0; c < 3; ++c) d += (c == 0 ? 0.2126f : c == 1 ? 0.7152f : 0.0722f) * 0.5f * (a.plane(c)[i] - b.plane(c)[i]);
        h.difference[i] = d;
    }
    return h;
}

TEST(Regression, TheHalvesChooseTheWiderWindowWhereTheModelHolds) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    const Halves h = halves_of(linear_light(g), 0.1f, 8);
    std::vector<RegressionChoice> chosen;
    run(h.mean, f, 8, nullptr, nullptr, h.difference.data(), &chosen);
    ASSERT_EQ(chosen.at(0).radii, (std::vector<int>{8, 4}));
    EXPECT_GT(chosen[0].share[0], 0.6) << chosen[0].share[1];
}

TEST(Regression, TheHalvesChooseTheNarrowerWindowAtAShadowNoFeatureSees) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    Image clean = linear_light(g);
    for (int c = 0; c < 3; ++c)  // the left third is in shadow
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W / 3; ++x) clean.at(c, x, y) *= 0.2f;
    const Halves h = halves_of(clean, 0.1f, 9);
    const Image chosen = run(h.mean, f, 8, nullptr, nullptr, h.difference.data()), wide = run(h.mean, f, 8);
    double err_chosen = 0, err_wide = 0;  // beside the edge
    for (int y = 0; y < H; ++y)
        for (int x = W / 3 - 3; x < W / 3 + 3; ++x) {
            err_chosen += std::pow(chosen.at(1, x, y) - clean.at(1, x, y), 2);
            err_wide += std::pow(wide.at(1, x, y) - clean.at(1, x, y), 2);
        }
    EXPECT_LT(err_chosen, 0.85 * err_wide) << err_chosen << " " << err_wide;
    EXPECT_LT(rmse(chosen, clean), rmse(wide, clean));
}

TEST(Regression, ANonFiniteSampleSpreadsNowhere) {
    const Guides g = curved_surface();
    const Features f = features_of(g);
    Image in = with_noise(linear_light(g), 0.1f, 10);
    in.at(0, 20, 30) = NAN, in.at(1, 21, 30) = INFINITY;
    const Image out = run(in, f, 4);
    size_t bad = 0;
    for (float v : out.data) bad += !std::isfinite(v);
    EXPECT_EQ(bad, 2u);  // the two pixels themselves pass through; no fit takes them
}

TEST(Regression, AVolumesLightGoesToAutosATrous) {
    // A volume's guides are the surfaces behind it: its term is filtered as auto filters it,
    // and a surface's term beside it by the regression.
    const Guides g = curved_surface();
    const Image noisy = with_noise(linear_light(g), 0.2f, 11);
    Image stack(W, H, 6);
    std::copy(noisy.data.begin(), noisy.data.end(), stack.data.begin());
    std::copy(noisy.data.begin(), noisy.data.end(), stack.data.begin() + long(noisy.data.size()));
    const std::vector<StackTerm> terms = {{Pass::VolumeInd, 0.3}, {Pass::DiffInd, 0.3}};
    FilterSettings reg, aut;
    reg.type = "regression";
    const StackResult by_regression = run_filter(reg, terms, stack, make_shared_guides(g, reg, W, H));
    const StackResult by_auto = run_filter(aut, terms, stack, make_shared_guides(g, aut, W, H));
    EXPECT_NE(by_regression.notes[0].find("as auto does"), std::string::npos) << by_regression.notes[0];
    EXPECT_NE(by_regression.notes[1].find("regression, radius"), std::string::npos) << by_regression.notes[1];
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < stack.pixels(); ++i) ASSERT_EQ(by_regression.out.plane(c)[i], by_auto.out.plane(c)[i]);
    EXPECT_NE(rmse(by_regression.out, by_auto.out), 0.0);  // the surface's term is not auto's
}
