// Numerical hard cases: every filter keeps the output finite and bounded, and nothing spreads.
#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>

#include "filters/bilateral.h"
#include "pipeline/view_layer_denoiser.h"
#include "quality/metrics.h"
#include "support/filter_one.h"
#include "support/synthetic.h"

using namespace lf;
namespace fs = std::filesystem;

namespace {
const std::vector<const char*> kTypes = lf::test::every_filter();
std::string fixture(const std::string& n) { return std::string(LF_FIXTURES) + "/" + n; }

Guides guides(int w, int h, unsigned seed) { return lf::test::random_guides(w, h, seed, 0.2f, 0.8f, 1.0f); }
Image noisy(int w, int h, unsigned seed) { return lf::test::noise_image(w, h, seed); }
// Runs a filter as the pipeline does: repair, fireflies, filter.
// The image through the pipeline the C API's image form runs: Combined (RGB, alpha 1) with
// whatever guides are given, as a view layer.
Image pipeline(const std::string& type, const Image& in, const Guides& g, FilterSettings s = {}) {
    s.type = type;
    Image combined(in.width, in.height, 4, 1.0f);
    std::copy(in.data.begin(), in.data.begin() + long(3 * in.pixels()), combined.data.begin());
    return process_view_layer(view_layer_from_images(std::move(combined), g.albedo, g.normal, g.depth), s, false).denoised;
}
float max_of(const Image& im) {
    float m = 0;
    for (float v : im.data) m = std::max(m, v);
    return m;
}

// Writes a copy of a real render with some pixels of Combined and of every light pass made
// NaN or Inf.
std::string poisoned_copy(const std::string& src, const std::string& dst, double fraction, unsigned seed) {
    auto in = OIIO::ImageInput::open(src);
    OIIO::ImageSpec spec = in->spec();
    std::vector<float> px(spec.image_pixels() * spec.nchannels);
    EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeFloat, px.data()));
    std::mt19937 rng(seed);
    std::uniform_int_distribution<size_t> pick(0, spec.image_pixels() - 1);
    const size_t n = size_t(double(spec.image_pixels()) * fraction);
    for (int c = 0; c < spec.nchannels; ++c) {
        const std::string& name = spec.channelnames[c];
        if (name.find("Denoising") != std::string::npos || name.find(".A") == name.size() - 2) continue;
        for (size_t k = 0; k < n; ++k)
            px[pick(rng) * spec.nchannels + c] = k % 2 ? std::numeric_limits<float>::quiet_NaN()
                                                       : std::numeric_limits<float>::infinity();
    }
    auto out = OIIO::ImageOutput::create(dst);
    EXPECT_TRUE(out->open(dst, spec));
    EXPECT_TRUE(out->write_image(OIIO::TypeFloat, px.data()));
    out->close();
    return dst;
}
}  // namespace

class HardCase : public ::testing::TestWithParam<const char*> {};
INSTANTIATE_TEST_SUITE_P(Filters, HardCase, ::testing::ValuesIn(kTypes));

TEST_P(HardCase, NanAndInfDoNotSpread) {
    Image in = noisy(40, 30, 1);
    in.at(0, 10, 10) = NAN;
    in.at(1, 20, 5) = INFINITY;
    in.at(2, 0, 0) = -INFINITY;
    const Image out = pipeline(GetParam(), in, guides(40, 30, 2));
    for (float v : out.data) ASSERT_TRUE(std::isfinite(v));
    EXPECT_LT(max_of(out), 2 * max_of(noisy(40, 30, 1)));
}

TEST_P(HardCase, ZeroAndTinyAlbedo) {
    Guides g = guides(32, 32, 3);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 32; ++x)
            for (int c = 0; c < 3; ++c) g.albedo.at(c, x, y) = y < 8 ? 0.0f : 1e-8f;
    // Demodulate as the albedo path does; noise must not blow up where albedo is ~0.
    PassImages px;
    px[Pass::Combined] = noisy(32, 32, 4);
    px[Pass::DenoisingAlbedo] = g.albedo;
    const Term t{Pass::Combined, Pass::DenoisingAlbedo, true, true};
    Image illum = term_illumination(t, px);
    EXPECT_LT(max_of(illum), 1e3f);  // 1e-8 is below the epsilon: not divided
    const Image est = pipeline(GetParam(), illum, g);
    const Image out = recombine({t}, {est}, px);
    for (float v : out.data) ASSERT_TRUE(std::isfinite(v));
    EXPECT_LT(max_of(out), 2 * max_of(px[Pass::Combined]));
}

TEST_P(HardCase, ExtremeRangeAndASinglePixelAt1e30) {
    Image in = noisy(48, 48, 5);
    for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x)
            for (int c = 0; c < 3; ++c) in.at(c, x, y) *= std::pow(10.0f, -8.0f + 14.0f * float(x) / 47.0f);
    const Image base = pipeline(GetParam(), in, guides(48, 48, 6));
    for (float v : base.data) ASSERT_TRUE(std::isfinite(v));
    // The light the return follows where the filters darkened a lit pixel, or one whose 3x3
    // window is mostly lit: 0.2 of the input's 3x3 mean (light_return.h); the spike is no
    // light to follow.
    auto followed = [&, before = in](int x, int y) {
        float s = 0.0f;
        int lit = 0;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                const float v = before.at(1, x + dx, y + dy);
                s += std::max(0.0f, v), lit += v > 0.0f;
            }
        if (!(before.at(1, x, y) > 0.0f) && lit < 5) return base.at(1, x, y);
        return std::max(base.at(1, x, y), 0.2f * s / 9.0f);
    };
    in.at(0, 24, 24) = in.at(1, 24, 24) = in.at(2, 24, 24) = 1e30f;
    const Image out = pipeline(GetParam(), in, guides(48, 48, 6));
    for (float v : out.data) ASSERT_TRUE(std::isfinite(v));
    // No blob: no pixel, the spike's own included, ends up brighter than the 1e6 end of the range
    // by more than a small factor.
    EXPECT_LT(max_of(out), 1e7f) << GetParam();
    // Its neighbours get at most the light return's bound (8 times the light it follows) more:
    // a broken sample is not light to give back.
    for (int y = 20; y < 29; ++y)
        for (int x = 20; x < 29; ++x)
            if (!(x == 24 && y == 24)) {
                EXPECT_LE(out.at(1, x, y), base.at(1, x, y) + 8.5f * followed(x, y) + 1e-3f)
                    << GetParam() << " " << x << "," << y;
            }
}

TEST_P(HardCase, DegenerateFeatures) {
    Image in = noisy(30, 20, 7);
    Guides zero;  // normals of length 0 and NaN, depth 0 and 1e10, albedo 0
    zero.albedo = Image(30, 20, 3, 0.0f);
    zero.normal = Image(30, 20, 3, 0.0f);
    zero.depth = Image(30, 20, 1, 0.0f);
    for (int x = 0; x < 30; ++x) zero.normal.at(1, x, 3) = NAN, zero.depth.at(0, x, 5) = 1e10f;
    Guides pure_noise = guides(30, 20, 8);
    for (float& v : pure_noise.depth.data) v = v * 1e3f;
    for (const Guides& g : {zero, pure_noise, Guides{}}) {
        const Image out = pipeline(GetParam(), in, g);
        for (float v : out.data) ASSERT_TRUE(std::isfinite(v));
        // Nothing blows up; the light stage may give the brightest pixel a little of what the
        // filters took from around it.
        EXPECT_LE(max_of(out), max_of(in) * 1.001f);
    }
}

TEST_P(HardCase, TinyAndOddShapesWithHugeRadii) {
    for (auto [w, h] : {std::pair{1, 1}, {1, 17}, {17, 1}, {3, 3}, {5, 7}, {2, 2}}) {
        FilterSettings s;
        s.bilateral.radius = 40;
        s.atrous.levels = 8;
        const Image out = pipeline(GetParam(), noisy(w, h, 9), guides(w, h, 10), s);
        ASSERT_EQ(out.width, w);
        ASSERT_EQ(out.height, h);
        for (float v : out.data) ASSERT_TRUE(std::isfinite(v)) << w << "x" << h;
    }
}

TEST_P(HardCase, UnderflowingWeightsFallBackToTheCentre) {
    // regression's sample weights come from the variance, not from the bandwidths: there the
    // bandwidths only set the features' units (its ridge), and nothing underflows.
    if (std::string(GetParam()) == "regression") GTEST_SKIP() << "no weight of regression depends on a bandwidth";
    FilterSettings s;  // bandwidths so small that every weight but the centre's underflows
    s.bilateral.sigmas = {1e-6f, 1e-6f, 1e-6f, 1e-6f};
    s.atrous.sigma_albedo = s.atrous.sigma_normal = s.atrous.sigma_luminance = 1e-6f;
    s.fireflies.mode = FireflyMode::Off;
    const Image in = noisy(24, 24, 11);
    const Image out = pipeline(GetParam(), in, guides(24, 24, 12), s);
    double worst = 0;
    for (size_t i = 0; i < in.data.size(); ++i)
        worst = std::max(worst, double(std::abs(out.data[i] - in.data[i])) / (in.data[i] + 1e-6));
    EXPECT_LT(worst, 1e-3) << GetParam();
}

TEST(HardCases, CompensatedSumsMatchDouble) {
    // A 129x129 window: the full bilateral's Kahan sums against a double-precision reference,
    // and against the plain float sums they replace.
    const int W = 129, H = 3, r = 64;
    Image in(W, H, 3);
    std::mt19937 rng(13);
    std::uniform_real_distribution<float> u(0.5f, 1.5f);
    for (float& v : in.data) v = 1000.0f * u(rng);
    BilateralParams p;
    p.radius = r;
    p.sigma_spatial = 1e4f;  // flat weights: a plain average of 129 x 3 values
    p.sigmas = {0, 0, 0, 0};
    const Image out = bilateral(in, Guides{}, p);
    double worst_kahan = 0, worst_naive = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            double sd = 0, wd = 0;
            float sf = 0, wf = 0;
            for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
                for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) {
                    const float w = fast_exp_neg(-float((xx - x) * (xx - x) + (yy - y) * (yy - y)) / (2e8f));
                    sd += double(w) * in.at(0, xx, yy), wd += w;
                    sf += w * in.at(0, xx, yy), wf += w;
                }
            const double ref = sd / wd;
            worst_kahan = std::max(worst_kahan, std::abs(out.at(0, x, y) - ref) / ref);
            worst_naive = std::max(worst_naive, std::abs(sf / wf - ref) / ref);
        }
    EXPECT_LT(worst_kahan, 2e-7);
    EXPECT_GT(worst_naive, 2 * worst_kahan) << worst_naive << " " << worst_kahan;  // it matters
    RecordProperty("worst_naive", std::to_string(worst_naive));
    RecordProperty("worst_kahan", std::to_string(worst_kahan));
}

TEST(HardCases, PoisonedRenderStaysFiniteAndClose) {
    const fs::path dir = fs::temp_directory_path() / ("lf_robust_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string bad = poisoned_copy(fixture("box_16spp.exr"), (dir / "poisoned.exr").string(), 0.001, 14);
    ExrFile clean = open_exr(fixture("box_16spp.exr")), poisoned = open_exr(bad), ref = open_exr(fixture("box_reference.exr"));
    const Image r = load_pass(ref, ref.layers().at(0), Pass::Combined, 3);
    for (const char* type : kTypes) {
        FilterSettings s;
        s.type = type;
        const ViewLayerResult a = denoise_view_layer(clean, clean.layers().at(0), s, false);
        const ViewLayerResult b = denoise_view_layer(poisoned, poisoned.layers().at(0), s, false);
        for (float v : b.denoised.data) ASSERT_TRUE(std::isfinite(v)) << type;
        EXPECT_GT(b.nonfinite_repaired, 0);
        EXPECT_LT(relmse(b.denoised, r), 1.15 * relmse(a.denoised, r)) << type;
    }
    fs::remove_all(dir);
}
