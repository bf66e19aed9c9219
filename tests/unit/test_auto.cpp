// auto's choice per light term (filters/auto.h), and the noise figure it is made from.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "filters/auto.h"
#include "filters/run_filter.h"
#include "pipeline/noise.h"
#include "pipeline/shared_guides.h"

using namespace lf;

TEST(Auto, DirectLightGetsOneLevelLessAtTheSameNoise) {
    for (double noise : {0.05, 0.2, 0.4}) {  // below the clamp at 5 levels
        const AutoChoice direct = choose_auto(Pass::DiffDir, noise), indirect = choose_auto(Pass::DiffInd, noise);
        ASSERT_TRUE(direct.filter && indirect.filter) << noise;
        EXPECT_EQ(direct.levels, indirect.levels - 1) << noise;
    }
    for (double noise : {0.1, 0.4}) {  // a volume, which the guides do not see: one level less again
        EXPECT_EQ(choose_auto(Pass::VolumeInd, noise).levels, choose_auto(Pass::DiffInd, noise).levels - 1) << noise;
        EXPECT_EQ(choose_auto(Pass::VolumeDir, noise).levels, choose_auto(Pass::DiffInd, noise).levels - 2) << noise;
    }
    EXPECT_LT(choose_auto(Pass::DiffInd, 0.05).levels, choose_auto(Pass::DiffInd, 0.4).levels);  // grows with the noise
    // Below the noise-free level: one level, bounded at least as if at that level; strength
    // scales the noise the levels go by, and 0 leaves the term as it is.
    for (const AutoChoice& clean : {choose_auto(Pass::DiffInd, 0.5 * kNoiseFreeLevel), choose_auto(Pass::DiffInd, 0.1, 0.1f)}) {
        EXPECT_TRUE(clean.filter);
        EXPECT_EQ(clean.levels, 1);
    }
    EXPECT_EQ(choose_auto(Pass::DiffInd, 0.5 * kNoiseFreeLevel).bound_noise, kNoiseFreeLevel);
    EXPECT_EQ(choose_auto(Pass::DiffInd, 0.1, 0.1f).bound_noise, 0.1);
    EXPECT_EQ(choose_auto(Pass::DiffInd, 0.2).bound_noise, 0.2);
    EXPECT_FALSE(choose_auto(Pass::DiffInd, 0.1, 0.0f).filter);
    EXPECT_FALSE(choose_auto(Pass::DiffInd, 0.0).filter);
}

// The noise figure auto sizes each term's filter from (pipeline/noise.h), where the pixels
// flat in the guides are not where the term's light is.
namespace {

constexpr int kW = 96, kH = 96;

// A beam of light with noise of relative standard deviation 0.4 in the columns x >= 48 and no
// light elsewhere, and the flat pixels of its guides where there is none (a volume's guides
// are the surfaces behind it), or only `few` of them.
struct Beam {
    Image light{kW, kH, 3};
    std::vector<unsigned char> flat;
};
Beam beam(size_t few = 0) {
    Beam b;
    std::mt19937 rng(7);
    std::normal_distribution<float> n(0.0f, 0.4f);
    for (int y = 0; y < kH; ++y)
        for (int x = 48; x < kW; ++x) {
            const float v = std::max(0.0f, 1.0f + n(rng));
            for (int c = 0; c < 3; ++c) b.light.at(c, x, y) = v;
        }
    FeatureStack none;  // no guide planes: every sampled pixel is flat
    none.width = kW, none.height = kH;
    const std::vector<unsigned char> sampled = flat_pixels(none, Buffer(), kW, kH);
    b.flat.assign(sampled.size(), 0);
    size_t kept = 0;
    for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
            const size_t i = size_t(y) * kW + x;
            if (sampled[i] && (few ? kept < few : x < 40)) b.flat[i] = 1, ++kept;
        }
    return b;
}

}  // namespace

TEST(NoiseFigure, AVolumesNoiseIsMeasuredWhereItsLightIsNotWhereItsGuidesAreFlat) {
    const Beam b = beam();
    const double everywhere = relative_noise(b.light);  // every sampled pixel: the true figure, diluted by the dark
    const double lit = relative_noise(b.light, b.flat, 0, true);
    EXPECT_NEAR(lit, 0.4, 0.1);
    EXPECT_GT(lit, everywhere);
    EXPECT_TRUE(choose_auto(Pass::VolumeDir, lit).filter);
    const Beam few = beam(kMinNoiseSamples - 1);  // too few flat pixels to give a figure
    EXPECT_NEAR(relative_noise(few.light, few.flat, 0, true), 0.4, 0.1);
}

// A surface seen through a volume or glass: none of the pixels it lights is flat in the
// guides. Its noise is measured where it is lit.
TEST(NoiseFigure, ASurfaceWithNoFlatPixelIsMeasuredWhereItIsLit) {
    const Beam b = beam();
    const double lit = relative_noise(b.light, b.flat, 0, false);
    EXPECT_NEAR(lit, 0.4, 0.1);  // not 0, which left such a surface's light as it was
    EXPECT_TRUE(choose_auto(Pass::DiffDir, lit).filter);
    const Beam few = beam(kMinNoiseSamples - 1);  // too few flat pixels to give a figure
    EXPECT_NEAR(relative_noise(few.light, few.flat, 0, false), lit, 1e-12);
}

namespace {
// A flat, lit surface rendered at a few samples per pixel: most pixels hold none of the light
// and a few hold a bright sample (mean 1, relative noise about 3).
Image sparse_light(int S, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    Image im(S, S, 3);
    for (size_t i = 0; i < im.pixels(); ++i) {
        const float v = u(rng) < 0.1f ? 10.0f * (0.5f + u(rng)) : 0.0f;
        for (int c = 0; c < 3; ++c) im.plane(c)[i] = v;
    }
    return im;
}
}  // namespace

TEST(Auto, ANoisyPassIsSmoothedNotLeftInBlotches) {
    // A pass this noisy: a 3x3 window's variance is mostly far below the pass's, and the
    // luminance term would take the noise for edges and leave blotches. With its estimate
    // held to at least half the cap, little of the input's error is left, and no 8x8 block
    // is far from the light's mean (both bounds fail without the floor).
    constexpr int S = 96;
    const Image in = sparse_light(S, 5);
    Guides flat{Image(S, S, 3, 0.5f), Image(S, S, 3, 0.0f), Image(S, S, 1, 2.0f)};
    FilterSettings s;
    const SharedGuides g = make_shared_guides(flat, s, S, S);
    const double noise = relative_noise(in, g.flat);
    ASSERT_GT(noise, 0.5);
    const StackResult r = run_filter(s, {{Pass::DiffInd, noise}}, in, g);
    double err_in = 0, err_out = 0, worst_block = 0;
    for (size_t i = 0; i < in.pixels(); ++i)
        err_in += std::pow(in.plane(1)[i] - 1.0, 2), err_out += std::pow(r.out.plane(1)[i] - 1.0, 2);
    for (int by = 0; by < S; by += 8)
        for (int bx = 0; bx < S; bx += 8) {
            double m = 0;
            for (int y = by; y < by + 8; ++y)
                for (int x = bx; x < bx + 8; ++x) m += r.out.at(1, x, y);
            worst_block = std::max(worst_block, std::abs(m / 64.0 - 1.0));
        }
    EXPECT_LT(err_out, 0.012 * err_in) << err_out / err_in;
    EXPECT_LT(worst_block, 0.75) << worst_block;
}
