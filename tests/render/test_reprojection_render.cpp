// Reprojection on a real Blender animation (samples/scenes.py "moving": a cube sliding in the
// Cornell box while the camera pans), and the Vector pass's convention it relies on.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "cycles/exr_io.h"
#include "pipeline/reprojection.h"
#include "pipeline/view_layer_loader.h"

namespace lf {
namespace {

struct Frame {
    Image albedo, vector;
    Guides guides;
};

Frame frame(int n) {
    const ExrFile f = open_exr(std::string(LF_FIXTURES) + "/moving_000" + std::to_string(n) + ".exr");
    const ViewLayerPasses layer = f.layers().at(0);
    Frame fr;
    fr.vector = load_pass(f, layer, Pass::Vector, 4);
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

}  // namespace
}  // namespace lf
