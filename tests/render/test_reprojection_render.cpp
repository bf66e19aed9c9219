// Reprojection on a real Blender animation (samples/scenes.py "moving": a cube sliding in the
// Cornell box while the camera pans), and the Vector pass's convention it relies on.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>

#include "cycles/header_note.h"
#include "cycles/exr_io.h"
#include "pipeline/camera_motion.h"
#include "pipeline/reprojection.h"
#include "pipeline/temporal_window.h"
#include "pipeline/view_layer_denoiser.h"
#include "pipeline/view_layer_loader.h"

namespace lf {
namespace {

struct Frame {
    Image albedo, vector, combined;
    Guides guides;
};

// Frame n (1-9) of a fixture sequence `name`####.exr.
ExrFile fixture(const std::string& name, int n) {
    return open_exr(std::string(LF_FIXTURES) + "/" + name + "000" + std::to_string(n) + ".exr");
}

// The cameras of frames 1, 2 and 3 of a fixture sequence, from their headers' notes.
std::array<std::optional<Camera>, 3> cameras(const std::string& name) {
    return {camera_of(fixture(name, 1)), camera_of(fixture(name, 2)), camera_of(fixture(name, 3))};
}

Frame frame(int n, const std::string& name = "moving_") {
    const ExrFile f = fixture(name, n);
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

TEST(ReprojectionOnARender, FrameOneFetchedIntoFrameThreeThroughFrameTwo) {
    // Two frames back: frame 3's vectors to frame 2, then frame 2's from where the point is.
    const Frame one = frame(1), two = frame(2), three = frame(3);
    const Reprojected r = reproject(one.albedo, {&three.vector, &two.vector}, Towards::Previous, three.guides, one.guides);
    EXPECT_GT(r.counts.kept, static_cast<long long>(0.7 * double(three.albedo.pixels()))) << r.counts.kept;
    const double chained = mean_error(r.planes, three.albedo, r.valid);
    const double still = mean_error(one.albedo, three.albedo, r.valid);
    // Frame 3's vectors alone take the point to frame 2, not frame 1: half the motion.
    const Reprojected once = reproject(one.albedo, three.vector, Towards::Previous, three.guides, one.guides);
    const double half_way = mean_error(once.planes, three.albedo, r.valid);
    // One step from frame 2 to frame 1 is as good as the chain's.
    const Reprojected step = reproject(one.albedo, two.vector, Towards::Previous, two.guides, one.guides);
    const double one_step = mean_error(step.planes, two.albedo, step.valid);
    EXPECT_LT(chained, 0.6 * still) << "chained " << chained << ", not moved " << still;
    EXPECT_LT(chained, half_way) << "chained " << chained << ", frame 3's vectors alone " << half_way;
    EXPECT_LT(chained, 1.5 * one_step) << "chained " << chained << ", one step " << one_step;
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

// The sorted |a - b| of every Vector pass value at the pixels where `depth` has a hit.
std::vector<double> vector_errors(const Image& a, const Image& b, const Image& depth) {
    std::vector<double> err;
    for (size_t i = 0; i < a.pixels(); ++i)
        if (depth.plane(0)[i] != 0.0f)
            for (int c = 0; c < 4; ++c) err.push_back(std::abs(double(a.plane(c)[i]) - b.plane(c)[i]));
    std::sort(err.begin(), err.end());
    return err;
}

// Frame 2 of a fixture sequence whose frames carry their cameras and a Vector pass: the
// motion its camera gives its still surfaces towards frames 1 and 3, against the pass.
struct CameraOnARender {
    std::array<std::optional<Camera>, 3> cams;
    Frame here;
    Image z;  // its Depth (Z) pass, the background a miss

    explicit CameraOnARender(const std::string& name) : cams(cameras(name)), here(frame(2, name)) {
        const ExrFile two = fixture(name, 2);
        Guides g;
        g.depth = load_pass(two, two.layers().at(0), Pass::Depth, 1);
        sanitize_guides(g);  // the background's 1e10 becomes a miss
        z = std::move(g.depth);
    }
    bool whole() const { return cams[0] && cams[1] && cams[2] && cams[0]->world != cams[1]->world; }
    const Camera& camera() const { return *cams[1]; }
    // The sorted |camera - Vector pass| of camera c's motion from depth d (what `kind` measures).
    std::vector<double> errors(const Camera& c, const Image& d, DepthKind kind) const {
        return vector_errors(camera_vectors(c, &*cams[0], &*cams[2], d, kind), as_rendered(here.vector), d);
    }
    // The Vector pass as the image's motion (cycles_vector_motion: a fisheye's, Blender 3.4
    // writes with its x components negated).
    Image as_rendered(const Image& vector) const {
        Image v = vector;
        cycles_vector_motion(v, cams[1]);
        return v;
    }
    // The median error from the Denoising Depth, recorded as `what`.
    double median(const Camera& c, DepthKind kind, const char* what) const {
        const std::vector<double> e = errors(c, here.guides.depth, kind);
        const double m = e.empty() ? 0.0 : e[e.size() / 2];
        testing::Test::RecordProperty(what, std::to_string(m));
        return m;
    }
};

// The camera's own motion from the Denoising Depth (taken from the near plane) is within
// `median` px of the Vector pass at the median and `p80` at the 80th percentile, over at
// least `pixels` pixels with a hit; and from the Z pass (from the camera, as `z_kind`)
// within `z_median` at the median. Returns the median.
double expect_matches_the_vector_pass(const CameraOnARender& r, size_t pixels, double median, double p80,
                                      DepthKind z_kind, double z_median) {
    const std::vector<double> err = r.errors(r.camera(), r.here.guides.depth, DepthKind::RayFromNearPlane);
    EXPECT_GT(err.size(), 4 * pixels);
    if (err.empty()) return 0.0;
    const double m = err[err.size() / 2], p = err[err.size() * 8 / 10];
    testing::Test::RecordProperty("median_px", std::to_string(m));
    testing::Test::RecordProperty("p80_px", std::to_string(p));
    EXPECT_LT(m, median) << "median |camera - Vector pass| " << m << " px";
    EXPECT_LT(p, p80) << "80th percentile " << p << " px";
    const std::vector<double> z_err = r.errors(r.camera(), r.z, z_kind);
    EXPECT_FALSE(z_err.empty()) << "no hit in the Z pass";
    if (z_err.empty()) return m;
    testing::Test::RecordProperty("median_px_z_pass", std::to_string(z_err[z_err.size() / 2]));
    EXPECT_LT(z_err[z_err.size() / 2], z_median);
    return m;
}

// The camera alone (the add-on's note in each header, samples/render.py --frames) gives the
// still surfaces the motion Cycles' Vector pass gives them: frame 2 of "moving" towards frames
// 1 and 3. The cube slides, so its pixels differ; the rest is the box, which stands still.
TEST(CameraMotionOnARender, MatchesTheVectorPassWhereNothingMoves) {
    const CameraOnARender r("moving_");
    ASSERT_TRUE(r.whole()) << "the fixtures carry no camera note, or it does not move";
    EXPECT_TRUE(r.camera().perspective());
    const Image& depth = r.here.guides.depth;
    const Image v = camera_vectors(r.camera(), &*r.cams[0], &*r.cams[2], depth, DepthKind::RayFromNearPlane);
    long long misses = 0;
    for (size_t i = 0; i < v.pixels(); ++i)
        if (depth.plane(0)[i] == 0.0f) {
            ++misses;
            for (int c = 0; c < 4; ++c) EXPECT_TRUE(std::isnan(v.plane(c)[i]));  // no surface, no motion
        }
    EXPECT_GT(misses, 0);  // the world around the box
    // Cycles' Depth (Z) pass is the distance along the camera's axis.
    const double median = expect_matches_the_vector_pass(r, 2000, 0.005, 0.01, DepthKind::AlongAxis, 0.005);
    // The same depths taken along the camera's axis put the points elsewhere.
    EXPECT_GT(r.median(r.camera(), DepthKind::AlongAxis, "median_px_along_axis"), 10 * median);
}

// The same through an orthographic camera that also turns (render.py --camera orthographic
// --turn 6): each pixel looks along the camera's axis from its own place on the near plane, and
// its Denoising Depth runs from there; its Depth (Z) pass from the camera's origin.
TEST(CameraMotionOnARender, AnOrthographicCameraMatchesTheVectorPassWhereNothingMoves) {
    const CameraOnARender r("moving_ortho_");
    ASSERT_TRUE(r.whole()) << "the fixtures carry no camera note, or it does not move";
    EXPECT_TRUE(r.camera().orthographic());
    const double median = expect_matches_the_vector_pass(r, 1000, 0.005, 0.01, DepthKind::AlongAxis, 0.005);
    // The same depths from the camera's origin put the points elsewhere, and so does the
    // matrix taken as a perspective one's.
    EXPECT_GT(r.median(r.camera(), DepthKind::AlongAxis, "median_px_along_axis"), 10 * median);
    Camera as_perspective = r.camera();
    as_perspective.projection[14] = -1.0, as_perspective.projection[15] = 0.0;
    EXPECT_GT(r.median(as_perspective, DepthKind::RayFromNearPlane, "median_px_as_perspective"), 10 * median);
}

// The same through an equirectangular camera that turns (render.py --camera panoramic --turn
// 6): each pixel looks along the direction of its longitude and latitude, its Denoising Depth
// running from the near plane's distance and its Depth (Z) pass from the camera's origin.
TEST(CameraMotionOnARender, AnEquirectangularCameraMatchesTheVectorPassWhereNothingMoves) {
    const CameraOnARender r("moving_pano_");
    ASSERT_TRUE(r.whole()) << "the fixtures carry no camera note, or it does not move";
    ASSERT_TRUE(r.camera().equirectangular_panorama());
    EXPECT_FALSE(r.camera().perspective());
    const double median = expect_matches_the_vector_pass(r, 1000, 0.005, 0.015, DepthKind::AlongAxis, 0.01);
    // From the camera's origin the points lie elsewhere; so they do through the perspective
    // matrix Blender gives the camera, and through a wider range than the render's.
    EXPECT_GT(r.median(r.camera(), DepthKind::AlongAxis, "median_px_from_origin"), 5 * median);
    Camera as_perspective = r.camera();
    as_perspective.panoramic = false;
    EXPECT_GT(r.median(as_perspective, DepthKind::RayFromNearPlane, "median_px_as_perspective"), 10 * median);
    Camera wider = r.camera();
    wider.equirectangular->longitude_min *= 1.2, wider.equirectangular->longitude_max *= 1.2;
    EXPECT_GT(r.median(wider, DepthKind::RayFromNearPlane, "median_px_wider_range"), 10 * median);
}

// The same through fisheye cameras that turn (render.py --camera fisheye, equisolid --turn 6):
// each pixel looks along the direction its place in the image circle gives, its Denoising
// Depth running from the near plane's distance and its Depth (Z) pass from the camera's origin.
TEST(CameraMotionOnARender, FisheyeCamerasMatchTheVectorPassWhereNothingMoves) {
    for (const char* name : {"moving_fisheye_", "moving_equisolid_"}) {
        SCOPED_TRACE(name);
        const CameraOnARender r(name);
        ASSERT_TRUE(r.whole()) << "the fixtures carry no camera note, or it does not move";
        ASSERT_TRUE(r.camera().fisheye_panorama());
        EXPECT_EQ(r.camera().fisheye->equisolid, std::string(name) == "moving_equisolid_");
        const double median = expect_matches_the_vector_pass(r, 500, 0.005, 0.015, DepthKind::AlongAxis, 0.01);
        // Through the perspective matrix Blender gives the camera, and through a wider field of
        // view than the render's, the points lie elsewhere.
        Camera as_perspective = r.camera();
        as_perspective.panoramic = false;
        EXPECT_GT(r.median(as_perspective, DepthKind::RayFromNearPlane, "median_px_as_perspective"), 10 * median);
        Camera wider = r.camera();
        if (wider.fisheye->equisolid) wider.fisheye->lens *= 0.8;
        else wider.fisheye->fov *= 1.2;
        EXPECT_GT(r.median(wider, DepthKind::RayFromNearPlane, "median_px_wider_view"), 10 * median);
    }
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

// The pixels of `here` that frame `there` cannot lend a sample by its guides, silhouettes
// against the background tested as any other edge (ReprojectionTests::silhouettes off): those
// the cube uncovered or that entered the view, and the silhouette pixels whose coverage
// changed, where a hit is taken for a miss. The ghosts' place, taken wide.
Reprojected strictly_reprojected(const Frame& there, const Frame& here) {
    ReprojectionTests strict;
    strict.silhouettes = false;
    return reproject(there.albedo, here.vector, Towards::Previous, here.guides, there.guides, strict);
}

// One view layer of a fixture frame, loaded with its Vector pass.
LoadedViewLayer loaded(const std::string& name) {
    const ExrFile f = open_exr(std::string(LF_FIXTURES) + "/" + name);
    return load_view_layer(f, f.layers().at(0), true);
}

TEST(WindowOnARender, UncoveredPixelsAreNoWorseThanFrameByFrame) {
    // Frame 2 of "moving" denoised with frames 1 and 3 either side, against frame 2 alone. The
    // pixels frame 1 cannot lend a sample (the cube uncovered them, or they entered the view)
    // are the ghosts' place: there the window must not be worse.
    const FilterSettings s;
    FrameWindow w;
    w.frames[-1] = std::make_shared<const TemporalFrame>(temporal_frame(loaded("moving_0001.exr"), s));
    w.frames[1] = std::make_shared<const TemporalFrame>(temporal_frame(loaded("moving_0003.exr"), s));
    const ViewLayerResult windowed = process_view_layer(loaded("moving_0002.exr"), s, false, {}, &w);
    const ViewLayerResult alone = process_view_layer(loaded("moving_0002.exr"), s, false);
    ASSERT_TRUE(windowed.window.used);
    ASSERT_EQ(windowed.window.neighbours.size(), 2u);
    EXPECT_FALSE(alone.window.used);

    const Frame one = frame(1), two = frame(2), ref = frame(2, "moving_ref_");
    const Reprojected from_one = strictly_reprojected(one, two);
    auto uncovered = [&](size_t i) { return from_one.valid[i] == 0; };
    auto everywhere = [](size_t) { return true; };
    long long n = 0;
    for (unsigned char v : from_one.valid) n += v == 0;
    ASSERT_GT(n, 40) << "the cube uncovers too few pixels to judge";
    const double ghost = relmse(windowed.denoised, ref.combined, uncovered);
    const double own = relmse(alone.denoised, ref.combined, uncovered);
    RecordProperty("uncovered_pixels", int(n));
    RecordProperty("uncovered_relmse_window", std::to_string(ghost));
    RecordProperty("uncovered_relmse_alone", std::to_string(own));
    EXPECT_LE(ghost, 1.05 * own) << "uncovered: window " << ghost << ", frame by frame " << own;
    EXPECT_LT(relmse(windowed.denoised, ref.combined, everywhere), relmse(alone.denoised, ref.combined, everywhere));
    EXPECT_NEAR(windowed.light.balance, 0.0, 1e-3);  // the window's light kept
}

// An orthographic camera that turns 6 degrees a frame: the box's silhouettes against the
// background move by pixels from frame to frame, and a silhouette pixel's colour is its
// coverage times the surface's. Frame 3 with frames 1-5 around it: with its samples per pixel
// known, the window keeps neighbours' colours of another coverage out (EdgeColours);
// with them unknown every colour counts, and the silhouettes take the colour of their
// neighbours' fuller coverage.
TEST(WindowOnARender, ASilhouetteTakesNoColourOfAnotherCoverage) {
    const FilterSettings s;
    const Frame ref = frame(3, "turning_ref_");
    auto windowed = [&](bool samples_known) {
        FrameWindow w;
        for (int d : {-2, -1, 1, 2}) {
            LoadedViewLayer n = loaded("turning_000" + std::to_string(3 + d) + ".exr");
            w.frames[d] = std::make_shared<const TemporalFrame>(temporal_frame(std::move(n), s));
        }
        LoadedViewLayer here = loaded("turning_0003.exr");
        EXPECT_EQ(here.samples, 16);  // Cycles' header says so
        if (!samples_known) here.samples = 0;
        const ViewLayerResult r = process_view_layer(std::move(here), s, false, {}, &w);
        EXPECT_TRUE(r.window.used);
        return r;
    };
    const ViewLayerResult known = windowed(true), unknown = windowed(false);
    const ViewLayerResult alone = process_view_layer(loaded("turning_0003.exr"), s, false);
    auto everywhere = [](size_t) { return true; };
    const double with_test = relmse(known.denoised, ref.combined, everywhere),
                 without = relmse(unknown.denoised, ref.combined, everywhere),
                 own = relmse(alone.denoised, ref.combined, everywhere);
    RecordProperty("relmse_window", std::to_string(with_test));
    RecordProperty("relmse_window_every_colour", std::to_string(without));
    RecordProperty("relmse_alone", std::to_string(own));
    EXPECT_LT(with_test, 0.5 * without);
    EXPECT_LE(with_test, own);
}

// Online: frame 1 denoised with a history of its own (none before it), then frame 2 with that
// history, against frame 2 alone; the same ghosts' place as above.
ViewLayerResult online_frame_two(const FilterSettings& s) {
    FrameWindow w;
    w.history = 2;
    const ViewLayerResult first = process_view_layer(loaded("moving_0001.exr"), s, false, {}, &w);
    EXPECT_FALSE(first.window.used);
    EXPECT_TRUE(first.history && first.history->history.empty());  // its own samples: n = 1 everywhere
    w.frames[-1] = first.history;
    return process_view_layer(loaded("moving_0002.exr"), s, false, {}, &w);
}

TEST(OnlineOnARender, UncoveredPixelsAreNoWorseThanFrameByFrame) {
    const FilterSettings s;
    const ViewLayerResult online = online_frame_two(s);
    const ViewLayerResult alone = process_view_layer(loaded("moving_0002.exr"), s, false);
    ASSERT_TRUE(online.window.used);
    ASSERT_EQ(online.window.neighbours.size(), 1u);
    EXPECT_EQ(online.window.neighbours[0].offset, -1);
    // Frame 2's history for frame 3: two frames where frame 1's samples were kept, else one.
    ASSERT_TRUE(online.history);
    const Image& length = online.history->history;
    ASSERT_EQ(length.channels, 2);
    long long two = 0;
    for (size_t i = 0; i < length.pixels(); ++i) {
        const float n = length.plane(0)[i];
        EXPECT_TRUE(n == 1.0f || n == 2.0f) << n;
        two += n == 2.0f;
        EXPECT_NEAR(length.plane(1)[i], n == 2.0f ? 0.5f : 1.0f, 1e-6f);  // the mean's variance, in frames
    }
    EXPECT_EQ(two, online.window.neighbours[0].counts.kept);

    const Frame one = frame(1), here = frame(2), ref = frame(2, "moving_ref_");
    const Reprojected from_one = strictly_reprojected(one, here);
    auto uncovered = [&](size_t i) { return from_one.valid[i] == 0; };
    const double ghost = relmse(online.denoised, ref.combined, uncovered);
    const double own = relmse(alone.denoised, ref.combined, uncovered);
    RecordProperty("uncovered_relmse_online", std::to_string(ghost));
    RecordProperty("uncovered_relmse_alone", std::to_string(own));
    EXPECT_LE(ghost, 1.05 * own) << "uncovered: online " << ghost << ", frame by frame " << own;
    EXPECT_NEAR(online.light.balance, 0.0, 1e-3);
}

TEST(OnlineOnARender, TheSameForAnyThreadCount) {
    const FilterSettings s;
    ViewLayerResult one;
    tbb::task_arena(1).execute([&] { one = online_frame_two(s); });
    const ViewLayerResult all = online_frame_two(s);
    ASSERT_TRUE(all.window.used);
    EXPECT_EQ(one.denoised.data, all.denoised.data);
    EXPECT_EQ(one.history->stack.data, all.history->stack.data);
}

TEST(WindowOnARender, TheSameForAnyThreadCount) {
    const FilterSettings s;
    auto run = [&] {
        FrameWindow w;
        w.frames[-1] = std::make_shared<const TemporalFrame>(temporal_frame(loaded("moving_0001.exr"), s));
        w.frames[1] = std::make_shared<const TemporalFrame>(temporal_frame(loaded("moving_0003.exr"), s));
        return process_view_layer(loaded("moving_0002.exr"), s, false, {}, &w);
    };
    ViewLayerResult one;
    tbb::task_arena(1).execute([&] { one = run(); });
    const ViewLayerResult all = run();
    ASSERT_TRUE(all.window.used);
    EXPECT_EQ(one.denoised.data, all.denoised.data);
    EXPECT_EQ(one.window.neighbours[0].counts.kept, all.window.neighbours[0].counts.kept);
}

TEST(WindowOnARender, WithoutAVectorPassTheFrameIsAlone) {
    const FilterSettings s;
    FrameWindow w;
    w.frames[-1] = std::make_shared<const TemporalFrame>(temporal_frame(loaded("box_4spp.exr"), s));
    const ViewLayerResult r = process_view_layer(loaded("box_4spp.exr"), s, false, {}, &w);
    const ViewLayerResult alone = process_view_layer(loaded("box_4spp.exr"), s, false);
    EXPECT_FALSE(r.window.used);
    ASSERT_EQ(r.window.warnings.size(), 1u);
    EXPECT_NE(r.window.warnings[0].find("no Vector pass"), std::string::npos);
    EXPECT_EQ(r.denoised.data, alone.denoised.data);
}

}  // namespace
}  // namespace lf
