// Reprojection on a real Blender animation (samples/scenes.py "moving": a cube sliding in the
// Cornell box while the camera pans), and the Vector pass's convention it relies on.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cycles/exr_io.h"
#include "pipeline/reprojection.h"
#include "pipeline/temporal_window.h"
#include "pipeline/view_layer_loader.h"

namespace lf {
namespace {

struct Frame {
    Image albedo, vector, combined;
    Guides guides;
};

Frame frame(int n, const std::string& name = "moving_") {
    const ExrFile f = open_exr(std::string(LF_FIXTURES) + "/" + name + "000" + std::to_string(n) + ".exr");
    const ViewLayerPasses layer = f.layers().at(0);
    Frame fr;
    fr.vector = load_pass(f, layer, Pass::Vector, 4);
    fr.combined = load_pass(f, layer, Pass::Combined, 3);
    fr.guides.albedo = load_pass(f, layer, Pass::DenoisingAlbedo, 3);
    fr.guides.normal = load_pass(f, layer, Pass::DenoisingNormal, 3);
    fr.guides.depth = load_pass(f, layer, Pass::DenoisingDepth, 1);
    sanitize_guides(fr.guides);
    fr.albedo = fr.guides.albedo;  // noise-free enough to tell a right fetch from a wrong one
    return fr;
}

// Mean |a - b| over the first channel where `valid` is set (everywhere if empty).
double mean_error(const Image& a, const Image& b, const std::vector<unsigned char>& valid) {
    double e = 0;
    long long n = 0;
    for (size_t i = 0; i < a.pixels(); ++i)
        if (valid.empty() || valid[i]) e += std::abs(double(a.plane(0)[i]) - b.plane(0)[i]), ++n;
    return n ? e / double(n) : 0.0;
}

Image negated(const Image& v) {
    Image out = v;
    for (float& x : out.data) x = -x;
    return out;
}

// The neighbour's albedo fetched into `here` through here's vectors: most pixels kept, some
// rejected where the cube uncovers what it hid, and the fetched albedo far nearer here's than
// the neighbour's own pixels, or than a fetch along the opposite vectors. What is left is the
// albedo's own noise at 4 spp, on edges.
void expect_reprojects(const Frame& here, const Frame& there, Towards towards) {
    const Reprojected r = reproject(there.albedo, here.vector, towards, here.guides, there.guides);
    EXPECT_GT(r.counts.kept, static_cast<long long>(0.8 * double(here.albedo.pixels()))) << r.counts.kept;
    EXPECT_GT(r.counts.disagree, 0);
    EXPECT_EQ(r.counts.nonfinite, 0);
    const double warped = mean_error(r.planes, here.albedo, r.valid);
    const double still = mean_error(there.albedo, here.albedo, r.valid);
    const Reprojected flipped = reproject(there.albedo, negated(here.vector), towards, here.guides, there.guides);
    const double opposite = mean_error(flipped.planes, here.albedo, r.valid);
    EXPECT_LT(warped, 0.7 * still) << "fetched " << warped << ", not moved " << still;
    EXPECT_LT(warped, 0.2 * opposite) << "fetched " << warped << ", along the opposite vectors " << opposite;
}

TEST(ReprojectionOnARender, FrameOneFetchedIntoFrameTwoTowardsThePrevious) {
    expect_reprojects(frame(2), frame(1), Towards::Previous);
}

TEST(ReprojectionOnARender, FrameThreeFetchedIntoFrameTwoTowardsTheNext) {
    expect_reprojects(frame(2), frame(3), Towards::Next);
}

// relMSE (x - r)^2 / (r^2 + 0.01) over RGB where `where` holds for the pixel.
template <class Where>
double relmse(const Image& x, const Image& r, Where where) {
    double e = 0;
    long long n = 0;
    for (size_t i = 0; i < x.pixels(); ++i) {
        if (!where(i)) continue;
        for (int c = 0; c < 3; ++c) {
            const double d = double(x.plane(c)[i]) - r.plane(c)[i];
            e += d * d / (double(r.plane(c)[i]) * r.plane(c)[i] + 0.01);
        }
        ++n;
    }
    return n ? e / double(3 * n) : 0.0;
}

TEST(WindowOnARender, ThreeFramesHoldMoreSamplesThanOne) {
    // Frame 2 at 4 spp with frames 1 and 3 fetched into it, against frame 2 at 256 spp.
    const Frame one = frame(1), two = frame(2), three = frame(3), ref = frame(2, "moving_ref_");
    const Reprojected before = reproject(one.combined, two.vector, Towards::Previous, two.guides, one.guides);
    const Reprojected after = reproject(three.combined, two.vector, Towards::Next, two.guides, three.guides);
    const WindowMean w = window_mean(two.combined, {&before, &after});
    auto all_three = [&](size_t i) { return w.samples[i] == 3; };
    const double alone = relmse(two.combined, ref.combined, all_three);
    const double window = relmse(w.planes, ref.combined, all_three);
    EXPECT_LT(window, 0.6 * alone) << "window " << window << ", frame 2 alone " << alone;
    // Where both neighbours were rejected the pixel is its own: nothing of another surface.
    long long own = 0;
    for (size_t i = 0; i < w.samples.size(); ++i) {
        EXPECT_EQ(w.samples[i], 1 + before.valid[i] + after.valid[i]);
        if (w.samples[i] == 1) {
            ++own;
            for (int c = 0; c < 3; ++c) EXPECT_EQ(w.planes.plane(c)[i], two.combined.plane(c)[i]);
        }
    }
    EXPECT_LT(own, static_cast<long long>(w.samples.size() / 10));
}

}  // namespace
}  // namespace lf
