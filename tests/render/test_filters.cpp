// Invariants every filter keeps, accuracy on real renders, and the firefly behaviour.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <random>

#include "pipeline/view_layer_denoiser.h"
#include "filters/albedo_policy.h"
#include "filters/auto.h"
#include "support/filter_one.h"
#include "pipeline/fireflies.h"
#include "filters/manifold.h"
#include "quality/metrics.h"
#include "pipeline/noise.h"
#include "support/synthetic.h"
#include "simd/vec.h"

using namespace lf;
using lf::test::noise_image;
using lf::test::random_guides;

namespace {
const std::vector<const char*> kTypes = lf::test::every_filter();

std::string fixture(const std::string& n) { return std::string(LF_FIXTURES) + "/" + n; }
// The file's first view layer denoised by filter `type` at its defaults.
ViewLayerResult denoised_by(ExrFile& f, const char* type) {
    FilterSettings s;
    s.type = type;
    return denoise_view_layer(f, f.layers().at(0), s, false);
}

Image filter(const std::string& type, const Image& in, const Guides& g) {
    FilterSettings s;
    s.type = type;
    s.fireflies.mode = FireflyMode::Off;
    Image out = lf::test::filter_one(s, Pass::DiffInd, in, make_shared_guides(g, s, in.width, in.height));
    return out.empty() ? in : out;
}

struct Scores { double in, out, ssim_in, ssim_out; };
Scores score(const FilterSettings& s, const std::string& render, const std::string& reference) {
    ExrFile f = open_exr(fixture(render)), r = open_exr(fixture(reference));
    const ViewLayerResult res = denoise_view_layer(f, f.layers().at(0), s, false);
    const Image ref = load_pass(r, r.layers().at(0), Pass::Combined, 3);
    Image noisy(f.width, f.height, 3);
    std::copy(res.noisy.data.begin(), res.noisy.data.begin() + long(noisy.data.size()), noisy.data.begin());
    return {relmse(noisy, ref), relmse(res.denoised, ref), ssim(noisy, ref), ssim(res.denoised, ref)};
}
Scores score(const std::string& type, const std::string& render, const std::string& reference) {
    FilterSettings s;
    s.type = type;
    return score(s, render, reference);
}
}  // namespace

class EveryFilter : public ::testing::TestWithParam<const char*> {};
INSTANTIATE_TEST_SUITE_P(Filters, EveryFilter, ::testing::ValuesIn(kTypes));

TEST_P(EveryFilter, ConstantImageIsUnchanged) {
    Image c(41, 29, 3);
    for (int ch = 0; ch < 3; ++ch) std::fill(c.plane(ch), c.plane(ch) + c.pixels(), 0.3f + 0.2f * ch);
    const Image out = filter(GetParam(), c, random_guides(41, 29, 1));
    for (size_t i = 0; i < c.data.size(); ++i) ASSERT_NEAR(out.data[i], c.data[i], 1e-5f * c.data[i]);
}

TEST_P(EveryFilter, StackOfLayersEqualsEachLayerAlone) {
    // The light layers are filtered as one stack (one feature weight per tap for all); each
    // layer must come out as if it had been filtered on its own. A second layer 100x brighter
    // and of other noise would change the first if their weights or sums were mixed.
    // Guides of small variations, so that auto finds flat pixels to measure the noise on.
    Guides g = random_guides(53, 37, 11, 0.5f, 0.55f, 0.02f);
    for (size_t i = 0; i < g.normal.pixels(); ++i) {
        g.normal.plane(0)[i] *= 0.05f, g.normal.plane(1)[i] *= 0.05f;
        g.normal.plane(2)[i] = 1.0f;
    }
    const Image a = noise_image(53, 37, 12), b = noise_image(53, 37, 13, 100.0f);
    Image stack(53, 37, 6);
    std::copy(a.data.begin(), a.data.end(), stack.data.begin());
    std::copy(b.data.begin(), b.data.end(), stack.data.begin() + long(a.data.size()));
    FilterSettings s;
    s.type = GetParam();
    const SharedGuides sg = make_shared_guides(g, s, 53, 37);
    const StackResult r = run_filter(s, {StackTerm{Pass::DiffInd}, StackTerm{Pass::GlossInd}}, stack, sg);
    ASSERT_EQ(r.out.channels, 6);
    const Image fa = lf::test::filter_one(s, Pass::DiffInd, a, sg), fb = lf::test::filter_one(s, Pass::GlossInd, b, sg);
    ASSERT_FALSE(fa.empty());
    ASSERT_FALSE(fb.empty());
    for (size_t i = 0; i < fa.data.size(); ++i) {
        ASSERT_NEAR(r.out.data[i], fa.data[i], 1e-5f * (std::abs(fa.data[i]) + 1e-3f)) << i;
        ASSERT_NEAR(r.out.data[fa.data.size() + i], fb.data[i], 1e-5f * (std::abs(fb.data[i]) + 1e-1f)) << i;
    }
}

TEST_P(EveryFilter, ExposureInvariant) {
    const Guides g = random_guides(48, 40, 5);
    const Image in = noise_image(48, 40, 6);
    const Image a = filter(GetParam(), in, g);
    for (float k : {1e-3f, 1e3f}) {
        Image scaled = in;
        for (float& v : scaled.data) v *= k;
        const Image b = filter(GetParam(), scaled, g);
        for (size_t i = 0; i < a.data.size(); ++i)
            ASSERT_NEAR(b.data[i] / k, a.data[i], 1e-4f * std::abs(a.data[i]) + 1e-7f) << "k " << k;
    }
}

TEST_P(EveryFilter, FiniteWhereFeaturesAreDegenerate) {
    const int w = 33, h = 21;
    Guides g = random_guides(w, h, 3);
    for (int x = 0; x < w; ++x) {
        for (int c = 0; c < 3; ++c) g.normal.at(c, x, 0) = 0, g.albedo.at(c, x, 0) = 0, g.albedo.at(c, x, 2) = 1e-8f;
        g.depth.at(0, x, 0) = 0;      // nothing hit
        g.depth.at(0, x, 1) = 1e10f;  // the Depth pass's background
        g.normal.at(0, x, 3) = NAN;
    }
    sanitize_guides(g);
    Image in = noise_image(w, h, 4);
    for (int y = 0; y < h; ++y) in.at(1, 5, y) = 0.0f;
    const Image out = filter(GetParam(), in, g);
    for (float v : out.data) ASSERT_TRUE(std::isfinite(v));
    // Features identical everywhere, and features that are pure noise.
    Guides flat;
    flat.albedo = Image(w, h, 3, 0.5f);
    flat.normal = Image(w, h, 3, 0.0f);
    flat.depth = Image(w, h, 1, 3.0f);
    for (const Guides& gg : {flat, random_guides(w, h, 9)})
        for (float v : filter(GetParam(), in, gg).data) ASSERT_TRUE(std::isfinite(v));
}

TEST_P(EveryFilter, SameBitsWithOneAndTwoThreads) {
    ExrFile f = open_exr(fixture("box_4spp.exr"));
    const ViewLayerPasses lp = f.layers().at(0);
    FilterSettings s;
    s.type = GetParam();
    ViewLayerResult one, two;
    tbb::task_arena(1).execute([&] { one = denoise_view_layer(f, lp, s, false); });
    tbb::task_arena(2).execute([&] { two = denoise_view_layer(f, lp, s, false); });
    ASSERT_EQ(one.denoised.data.size(), two.denoised.data.size());
    EXPECT_EQ(std::memcmp(one.denoised.data.data(), two.denoised.data.data(), one.denoised.data.size() * 4), 0);
}

TEST_P(EveryFilter, EveryVectorWidthGivesTheSameImage) {
    // The kernels run at 16, 8 or 4 lanes, whichever the machine has (vec.h); those of the
    // narrower widths run here too. They sum the same taps in the same order; the widths
    // differ only in rounding (fused multiply-adds at 16 and 8 lanes, none at 4).
    ExrFile f = open_exr(fixture("box_4spp.exr"));
    const ViewLayerPasses lp = f.layers().at(0);
    FilterSettings s;
    s.type = GetParam();
    std::vector<std::pair<int, Image>> results;
    for (int lanes : {16, 8, 4}) {
        if (lanes > machine_lanes()) continue;
        limit_machine_lanes(lanes);
        results.emplace_back(lanes, denoise_view_layer(f, lp, s, false).denoised);
    }
    limit_machine_lanes(0);
    ASSERT_FALSE(results.empty());
    const Image& a = results.front().second;
    double mean = 0.0;
    for (float v : a.data) mean += std::abs(v);
    mean /= double(a.data.size());
    for (size_t k = 1; k < results.size(); ++k) {
        const Image& b = results[k].second;
        ASSERT_EQ(a.data.size(), b.data.size());
        double worst = 0.0;
        for (size_t i = 0; i < a.data.size(); ++i) worst = std::max(worst, double(std::abs(a.data[i] - b.data[i])));
        EXPECT_LT(worst, 1e-4 * mean) << results.front().first << " against " << results[k].first << " lanes";
        RecordProperty("worst_difference_" + std::to_string(results[k].first) + "_lanes", std::to_string(worst / mean));
    }
}

TEST_P(EveryFilter, NeverWorseThanTheNoisyRender) {
    // At 4 and 16 spp on the diffuse box, the textured scene and the depth-of-field scene: the
    // last two are where a fixed-strength filter over-blurs real detail once the noise is low
    // (with a fixed colour bandwidth, dof at 16 spp came out at 0.64x the input's relMSE).
    for (const char* scene : {"box", "textured", "dof"})
        for (const char* spp : {"4", "16"}) {
            const Scores s = score(GetParam(), std::string(scene) + "_" + spp + "spp.exr",
                                   std::string(scene) + "_reference.exr");
            EXPECT_LT(s.out, 0.9 * s.in) << scene << " " << spp;
            EXPECT_GT(s.ssim_out, s.ssim_in) << scene << " " << spp;
        }
}

TEST(Accuracy, FastFiltersOnTheDiffuseBox) {
    // Issue targets are 8x at 4 spp and 5x at 16 spp on 128 px against 4096 spp; these 96 px
    // renders have a 1024-spp reference whose own noise lowers the figures, hence the margin.
    for (const char* type : {"atrous", "manifold", "auto"}) {
        const Scores s4 = score(type, "box_4spp.exr", "box_reference.exr");
        const Scores s16 = score(type, "box_16spp.exr", "box_reference.exr");
        EXPECT_GT(s4.in / s4.out, 6.0) << type;
        EXPECT_GT(s16.in / s16.out, 3.5) << type;
        const Scores t = score(type, "textured_4spp.exr", "textured_reference.exr");
        EXPECT_GT(t.in / t.out, 1.2) << type;  // 1.5x at 128 px against 4096 spp (README)
    }
}

TEST(Accuracy, ManifoldLayersKeepDepthsApartBetterThanAPerPixelDepthTerm) {
    // The dof scene blurs near spheres over a sharp wall: there a pixel's depth is a noisy mix
    // over the lens. Separating depths by soft layers (the default) beats the same filter with
    // a narrow per-pixel depth term, and beats separable, which has that term and no layers.
    for (const char* spp : {"4", "16"}) {
        const std::string render = std::string("dof_") + spp + "spp.exr";
        FilterSettings with_term;
        with_term.type = "manifold";
        with_term.manifold_sigma_depth = 0.05f;
        const Scores layers = score("manifold", render, "dof_reference.exr");
        const Scores term = score(with_term, render, "dof_reference.exr");
        const Scores sep = score("separable", render, "dof_reference.exr");
        // (96 px against 1024 spp: 0.96x at 4 spp, 0.90x at 16; 128 px against 4096: README)
        EXPECT_LT(layers.out, 0.98 * term.out) << spp;
        EXPECT_LT(layers.out, 0.98 * sep.out) << spp;
        EXPECT_LT(layers.out, layers.in) << spp;
        EXPECT_GT(layers.ssim_out, layers.ssim_in) << spp;
        // And the full bilateral at 4 spp (96 px: 0.92x; at 16 spp manifold is 6% behind it).
        if (std::string(spp) == "4") {
            EXPECT_LT(layers.out, 0.97 * score("bilateral", render, "dof_reference.exr").out);
        }
    }
}

TEST(Accuracy, DiffusePassesAreFilteredWithoutTheAlbedoTerm) {
    // DiffDir and DiffInd hold no albedo (it is DiffCol, divided out), so the default leaves
    // their albedo term off; an albedo bandwidth of 0.1 everywhere only adds the albedo's
    // 4-spp noise to their weights.
    for (const char* type : {"bilateral", "manifold", "auto"})
        for (const char* scene : {"textured", "dof"}) {
            const std::string render = std::string(scene) + "_4spp.exr", ref = std::string(scene) + "_reference.exr";
            FilterSettings everywhere;
            everywhere.type = type;
            everywhere.bilateral.sigmas.albedo = everywhere.atrous.sigma_albedo = kAlbedoSigma;
            const Scores by_pass = score(type, render, ref), with_albedo = score(everywhere, render, ref);
            EXPECT_LT(by_pass.out, 0.99 * with_albedo.out) << type << " " << scene;
            RecordProperty(std::string(type) + "_" + scene, std::to_string(by_pass.out / with_albedo.out));
        }
    // What the report says: the diffuse passes without it, the others at 0.1; Combined divided
    // by the albedo (no light passes) keeps it.
    ExrFile f = open_exr(fixture("glass_4spp.exr"));
    FilterSettings s;
    s.type = "separable";
    const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), s, false);
    EXPECT_TRUE(r.diffuse_without_albedo);
    EXPECT_FLOAT_EQ(r.sigma_albedo, kAlbedoSigma);
    LoadedViewLayer combined_only = load_view_layer(f, f.layers().at(0));
    combined_only.plan = fallback_plan(combined_only.passes, "test");
    const ViewLayerResult d = process_view_layer(std::move(combined_only), s, false);
    EXPECT_EQ(d.plan.decomposition, Decomposition::Albedo);
    EXPECT_FALSE(d.diffuse_without_albedo);
}

TEST(Accuracy, AutoNeverWorseFrom1To64Spp) {
    for (const char* spp : {"1", "4", "16", "64"}) {
        const Scores s = score("auto", std::string("box_") + spp + "spp.exr", "box_reference.exr");
        EXPECT_LT(s.out, s.in) << spp;
        EXPECT_GT(s.ssim_out, s.ssim_in) << spp;
        if (std::string(spp) == "16") {
            EXPECT_GT(s.ssim_out, 0.9);
        }
    }
}

TEST(Auto, LeavesNoiseFreeLayersAndSaysWhy) {
    ExrFile f = open_exr(fixture("box_16spp.exr"));
    FilterSettings s;
    const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), s, false);
    int filtered = 0;
    for (const auto& t : r.terms) {
        EXPECT_FALSE(t.note.empty()) << t.name;
        filtered += t.filtered;
        if (t.term.light == Pass::TransDir) {
            EXPECT_FALSE(t.filtered);  // no glass in the box
        }
    }
    EXPECT_GE(filtered, 2);
}

TEST(Auto, GivesDirectLightASmallerKernelThanIndirect) {
    // The direct light, which Cycles samples with next-event estimation, is the less noisy,
    // and gets fewer levels (none, where it is below the noise-free level).
    ExrFile f = open_exr(fixture("box_4spp.exr"));
    const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), FilterSettings{}, false);
    auto term = [&](Pass p) -> const TermResult& {
        for (const auto& t : r.terms)
            if (t.term.light == p) return t;
        ADD_FAILURE() << "no term " << pass_name(p);
        return r.terms.at(0);
    };
    ASSERT_TRUE(term(Pass::DiffInd).filtered);
    EXPECT_LT(term(Pass::DiffDir).noise, term(Pass::DiffInd).noise);
    EXPECT_LT(term(Pass::DiffDir).levels, term(Pass::DiffInd).levels);
    EXPECT_EQ(term(Pass::DiffDir).levels == 0, !term(Pass::DiffDir).filtered);
}

TEST(Fireflies, ClampsAnIsolatedSpikeAndKeepsRealHighlights) {
    Image im = noise_image(40, 40, 11, 0.01f);
    for (float& v : im.data) v += 1.0f;
    im.at(0, 10, 10) = im.at(1, 10, 10) = im.at(2, 10, 10) = 500.0f;  // a firefly
    for (int y = 25; y < 28; ++y)                                      // a 3x3 highlight
        for (int x = 25; x < 28; ++x)
            for (int c = 0; c < 3; ++c) im.at(c, x, y) = 400.0f;
    Image clamp = im, spread = im;
    const FireflyStats a = suppress_fireflies(clamp, {FireflyMode::Clamp, 8.0f, 8.0f});
    EXPECT_EQ(a.pixels, 1);
    EXPECT_GT(a.energy_removed, 0.0);
    EXPECT_LT(clamp.at(0, 10, 10), 50.0f);
    EXPECT_EQ(clamp.at(0, 26, 26), 400.0f);
    const FireflyStats b = suppress_fireflies(spread, {FireflyMode::Spread, 8.0f, 8.0f});
    EXPECT_EQ(b.pixels, 1);
    double sum_in = 0, sum_out = 0;
    for (size_t i = 0; i < im.data.size(); ++i) sum_in += im.data[i], sum_out += spread.data[i];
    EXPECT_NEAR(sum_out, sum_in, 1e-5 * sum_in);  // energy kept
    EXPECT_GT(spread.at(0, 11, 10), 1.5f);         // moved to the neighbours
    Image off = im;
    EXPECT_EQ(suppress_fireflies(off, {FireflyMode::Off, 8.0f, 8.0f}).pixels, 0);
    EXPECT_EQ(off.data, im.data);
}

TEST(Fireflies, VisibleEmitterInARealRenderIsKept) {
    ExrFile f = open_exr(fixture("glass_4spp.exr"));
    const ViewLayerPasses lp = f.layers().at(0);
    const Image emit = load_pass(f, lp, Pass::Emit, 3);
    FilterSettings s;
    const ViewLayerResult r = denoise_view_layer(f, lp, s, false);
    int lamp = 0;
    for (size_t i = 0; i < emit.pixels(); ++i) {
        if (emit.plane(0)[i] < 4.0f) continue;  // the lamp sphere's pixels
        ++lamp;
        EXPECT_GE(r.denoised.plane(0)[i], 0.99f * emit.plane(0)[i]);
    }
    EXPECT_GT(lamp, 0) << "the glossy_glass scene has a visible lamp";
}

TEST(Manifold, AssignmentIsSoftAndSumsToOne) {
    Image depth(64, 1, 1);
    for (int x = 0; x < 64; ++x) depth.at(0, x, 0) = x < 4 ? 0.0f : (x < 34 ? 1.0f : 10.0f);
    const auto a = manifold_assignment(depth, 4);
    ASSERT_GE(a.size(), 3u);  // near, far, misses
    for (int x = 0; x < 64; ++x) {
        double sum = 0;
        for (const auto& p : a) sum += p[size_t(x)];
        EXPECT_NEAR(sum, 1.0, 1e-5);
    }
    EXPECT_FLOAT_EQ(a.back()[0], 1.0f);  // misses are a layer of their own
}

TEST(Guides, PrefilteredAlbedoIsTheBinomialMeanOverItsSurface) {
    // prefilter_albedo runs N pixels at a time, and pixel by pixel at the borders: at every
    // width it is the 3x3 binomial mean over the neighbours with normals within dot 0.9 and
    // depths within 5%, as written out here. 37 px: blocks and borders both.
    const int w = 37, h = 9;
    Guides g = random_guides(w, h, 5, 0.0f, 1.0f, 0.2f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if ((x / 5 + y) % 3 != 0)  // most pixels share a normal, some do not
                for (int c = 0; c < 3; ++c) g.normal.at(c, x, y) = c == 2 ? 1.0f : 0.0f;
    Image want(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            double ws = 0, sum[3] = {};
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int xx = x + dx, yy = y + dy;
                    if (xx < 0 || xx >= w || yy < 0 || yy >= h) continue;
                    double dot = 0;
                    for (int c = 0; c < 3; ++c) dot += double(g.normal.at(c, x, y)) * g.normal.at(c, xx, yy);
                    const float di = g.depth.at(0, x, y), dj = g.depth.at(0, xx, yy);
                    if (dot < 0.9 || std::abs(di - dj) > 0.05f * std::max(di, dj)) continue;
                    const double wt = (2 - std::abs(dx)) * (2 - std::abs(dy));
                    ws += wt;
                    for (int c = 0; c < 3; ++c) sum[c] += wt * g.albedo.at(c, xx, yy);
                }
            for (int c = 0; c < 3; ++c) want.at(c, x, y) = ws > 0 ? float(sum[c] / ws) : g.albedo.at(c, x, y);
        }
    for (int lanes : {16, 8, 4}) {
        if (lanes > machine_lanes()) continue;
        limit_machine_lanes(lanes);
        const Image got = prefilter_albedo(g);
        for (size_t i = 0; i < want.data.size(); ++i) ASSERT_NEAR(got.data[i], want.data[i], 1e-5f) << lanes << " lanes, " << i;
    }
    limit_machine_lanes(0);
}

TEST(Noise, GrowsWithNoiseAndIgnoresScale) {
    Image clean(64, 64, 3, 1.0f);
    Image a = noise_image(64, 64, 1, 0.05f), b = noise_image(64, 64, 2, 0.5f);
    for (float& v : a.data) v += 1.0f;
    for (float& v : b.data) v += 1.0f;
    EXPECT_EQ(relative_noise(clean), 0.0);
    EXPECT_LT(relative_noise(a), relative_noise(b));
    Image a2 = a;
    for (float& v : a2.data) v *= 1000.0f;
    EXPECT_NEAR(relative_noise(a2), relative_noise(a), 1e-3 * relative_noise(a));
}

TEST(Noise, KthSmallestIsWhatNthElementPuts) {
    std::mt19937 rng(5);
    std::exponential_distribution<float> e(3.0f);
    std::vector<float> v(20001);
    for (size_t i = 0; i < v.size(); ++i) v[i] = i % 3 ? e(rng) : 0.0f;  // many ties at 0
    v[7] = 1e30f;
    for (size_t k : {size_t(0), size_t(1), v.size() / 3, v.size() / 2, v.size() - 2, v.size() - 1}) {
        std::vector<float> w = v;
        std::nth_element(w.begin(), w.begin() + long(k), w.end());
        EXPECT_EQ(kth_smallest(v, k), w[k]) << k;
    }
}

// A light term is filtered where its colour pass reaches (atrous.h): its taps off the mask
// must not count, and its values there pass through. 96 px wide, so that the level steps of
// 1 to 16 have both pixels whose taps all lie inside the image (the 16-pixel block kernel)
// and pixels near the borders.
TEST(Atrous, MaskedLayerTakesNothingFromOffTheMask) {
    const int W = 96, H = 40;
    Image in = noise_image(W, H, 21, 0.3f);
    for (float& v : in.data) v += 1.0f;
    const Guides g = random_guides(W, H, 22);
    FilterSettings s;
    s.type = "atrous";
    const SharedGuides sg = make_shared_guides(g, s, W, H);
    std::vector<unsigned char> mask(size_t(W) * H);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) mask[size_t(y) * W + x] = x < 60 && !(x % 7 == 3 && y % 5 == 1);
    auto run = [&](const Image& im, const unsigned char* m) {
        Image out;
        atrous(im, sg.surface, sg.log_depth, s.atrous, out, {}, {}, {}, {m});
        return out;
    };
    const Image a = run(in, mask.data());
    Image changed = in;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < in.pixels(); ++i)
            if (!mask[i]) changed.plane(c)[i] = 1000.0f * float(i % 13);
    const Image b = run(changed, mask.data());
    size_t on = 0;
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < in.pixels(); ++i) {
            if (mask[i]) {
                ASSERT_EQ(a.plane(c)[i], b.plane(c)[i]) << i;  // nothing read off the mask
                ASSERT_TRUE(std::isfinite(a.plane(c)[i]));
                on += a.plane(c)[i] != in.plane(c)[i];
            } else {
                ASSERT_EQ(b.plane(c)[i], changed.plane(c)[i]) << i;  // passes through
            }
        }
    EXPECT_GT(on, in.pixels());  // and it is filtered where the mask is set
    // A mask set everywhere filters as no mask does (up to weights below 1e-38, flushed).
    const std::vector<unsigned char> all(in.pixels(), 1);
    const Image c = run(in, all.data()), d = run(in, nullptr);
    for (size_t i = 0; i < c.data.size(); ++i) ASSERT_NEAR(c.data[i], d.data[i], 1e-5f * std::abs(d.data[i]));
}

// The consuming form writes its levels over its input (atrous.h): what passes through must
// then be the input still, at every level, for layers that stop at different levels (auto),
// layers left as is, masked and unmasked ones.
TEST(Atrous, ConsumingItsInputGivesTheSameBits) {
    const int W = 96, H = 40;
    Image in(W, H, 12);
    for (int k = 0; k < 4; ++k) {
        const Image layer = noise_image(W, H, 30 + k, 0.3f);
        for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < in.pixels(); ++i) in.plane(3 * k + c)[i] = 1.0f + layer.plane(c)[i];
    }
    const Guides g = random_guides(W, H, 23);
    FilterSettings s;
    s.type = "atrous";
    const SharedGuides sg = make_shared_guides(g, s, W, H);
    std::vector<unsigned char> left(in.pixels()), sparse(in.pixels());
    for (size_t i = 0; i < in.pixels(); ++i) left[i] = int(i % W) < 50, sparse[i] = i % 11 < 3;
    const std::vector<const unsigned char*> masks = {left.data(), nullptr, sparse.data(), left.data()};
    // An even number of levels ends in the consumed stack, an odd number in the other one.
    for (const std::vector<int>& levels :
         {std::vector<int>{}, {5, 2, 0, 1}, {1, 1, 1, 1}, {2, 2, 2, 2}, {0, 3, 4, 0}, {0, 0, 0, 0}}) {
        Image a, b, moved = in;
        atrous(in, sg.surface, sg.log_depth, s.atrous, a, {}, levels, {}, masks);
        atrous(std::move(moved), sg.surface, sg.log_depth, s.atrous, b, {}, levels, {}, masks);
        ASSERT_EQ(a.data.size(), in.data.size());
        ASSERT_EQ(b.data.size(), a.data.size());
        size_t changed = 0;
        for (size_t i = 0; i < a.data.size(); ++i) {
            ASSERT_EQ(std::bit_cast<unsigned>(a.data[i]), std::bit_cast<unsigned>(b.data[i])) << i;
            changed += a.data[i] != in.data[i];
        }
        const bool none = !levels.empty() && *std::max_element(levels.begin(), levels.end()) == 0;
        if (none) EXPECT_EQ(changed, 0u);  // passes through
        else EXPECT_GT(changed, in.pixels());  // it did filter
    }
}

TEST(Denoise, ATermTooFaintToSeeIsLeftAsIs) {
    // glossy_glass's direct transmission is a few 1e-6 at most: below 1e-4 of the mean of
    // Combined, no filtering of it can be seen, and it is added back as rendered.
    ExrFile f = open_exr(fixture("glass_4spp.exr"));
    FilterSettings s;
    s.type = "atrous";
    const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), s, true);
    bool seen = false;
    for (const auto& t : r.terms) {
        if (t.term.light == Pass::TransDir) {
            seen = true;
            EXPECT_FALSE(t.filtered);
            EXPECT_NE(t.note.find("1e-4"), std::string::npos) << t.note;
            const Image raw = load_pass(f, f.layers().at(0), Pass::TransDir, 3);
            EXPECT_EQ(t.estimate.data, raw.data);  // as rendered
        }
        if (t.term.light == Pass::DiffInd || t.term.light == Pass::TransInd) {
            EXPECT_TRUE(t.filtered) << t.name;  // a faint term is not a small one
        }
    }
    EXPECT_TRUE(seen);
}

// A volume's in-scatter at a few samples is sparse bright samples over black, which the
// firefly test would take for fireflies: where the clamp would take more than a tenth of its
// light, the a-trous filters (and regression, whose volume light auto filters) leave it
// unclipped, and the bilateral family clips it (term_fireflies, FireflyParams::max_clipped).
TEST(Fireflies, TheAtrousFiltersLeaveAVolumesSparseLightUnclipped) {
    ExrFile f = open_exr(fixture("fog_4spp.exr"));
    for (const char* type : kTypes) {
        FilterSettings s;
        s.type = type;
        const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), s, false);
        bool seen = false;
        for (const auto& t : r.terms)
            if (t.term.light == Pass::VolumeDir && t.filtered) {
                seen = true;
                if (s.surface_guided()) EXPECT_EQ(t.fireflies.pixels, 0) << type;
                else EXPECT_GT(t.fireflies.energy_removed, 0.1) << type << ": the clamp takes more than a tenth";
            }
        EXPECT_TRUE(seen) << type;
    }
}

// The light the filters take goes back: on a volume and on a dim interior at 4 spp, where
// light arrives in rare, bright samples, every filter keeps the render's mean (docs/design.md).
TEST(Light, EveryFilterKeepsTheMeanOfAVolumeAndAnInterior) {
    auto mean = [](const Image& im) {
        double s = 0;
        for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < im.pixels(); ++i) s += im.plane(c)[i];
        return s / double(3 * im.pixels());
    };
    for (const char* render : {"fog_4spp.exr", "interior_4spp.exr"}) {
        ExrFile f = open_exr(fixture(render));
        for (const char* type : kTypes) {
            FilterSettings s;
            s.type = type;
            const ViewLayerResult r = denoise_view_layer(f, f.layers().at(0), s, false);
            const double in = mean(r.noisy), out = mean(r.denoised);
            ASSERT_GT(in, 0.0) << render;
            EXPECT_NEAR(out / in, 1.0, 1e-4) << render << " " << type;
            EXPECT_NEAR(r.light.balance, out / in - 1.0, 1e-6) << render << " " << type;  // the report says so
            FilterSettings off = s;
            off.light_radius = 0;
            const double lost = mean(denoise_view_layer(f, f.layers().at(0), off, false).denoised) / in - 1.0;
            EXPECT_LT(lost, -0.005) << render << " " << type << ": the filters alone lose light here";
        }
    }
}

// What the filters and the firefly clamp take from a volume at 16 spp all goes back: the
// report's light returned is the residual's total, to 1e-4 of the image's light. Around the
// beam's edge a neighbourhood's light cannot take it all at the radius and twice and four
// times it; at eight times it can.
TEST(Light, EveryFilterGivesAVolumesLightAllBack) {
    ExrFile f = open_exr(fixture("fog128_16spp.exr"));
    for (const char* type : kTypes) {
        const ViewLayerResult r = denoised_by(f, type);
        EXPECT_LT(std::abs(r.light.held_back), 1e-4 * r.light.input_total) << type;
        EXPECT_LT(std::abs(r.light.balance), 1e-4) << type;
        EXPECT_GT(std::abs(r.light.returned), 1e-3 * r.light.input_total) << type << ": the filters moved light here";
    }
}
