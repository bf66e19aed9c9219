// Reprojection through a Vector pass, on synthetic frames whose motion is known.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <limits>

#include <tbb/task_arena.h>

#include "pipeline/camera_motion.h"
#include "pipeline/reprojection.h"
#include "pipeline/statistics.h"
#include "pipeline/temporal_window.h"
#include "simd/dispatch.h"

namespace lf {
namespace {

constexpr int W = 32, H = 24;

// A smooth pattern, so that a bilinear fetch between pixels has a value to check.
float pattern(float x, float y) { return 1.0f + 0.25f * x + 0.5f * y + 0.01f * x * y; }

Image frame_of(float dx = 0, float dy = 0) {
    Image im(W, H, 1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) im.plane(0)[size_t(y) * W + x] = pattern(float(x) + dx, float(y) + dy);
    return im;
}

// A Vector pass moving every pixel by the same (X, Y, Z, W).
Image vectors(float X, float Y, float Z, float Wv) {
    Image v(W, H, 4);
    for (size_t i = 0; i < v.pixels(); ++i) v.plane(0)[i] = X, v.plane(1)[i] = Y, v.plane(2)[i] = Z, v.plane(3)[i] = Wv;
    return v;
}

Guides flat_depth(float d) {
    Guides g;
    g.depth = Image(W, H, 1);
    for (float& v : g.depth.data) v = d;
    return g;
}

TEST(Reprojection, FollowsTheVectorsToThePreviousAndNextFrame) {
    // (X, Y) = (-3, +2): each point was 3 px left and 2 px up (y up) in the previous frame,
    // so pixel (x, row) was at (x - 3, row - 2). The neighbour's pixel (x', row') holds
    // pattern(x', row').
    const Image there = frame_of();
    const Guides g = flat_depth(5.0f);
    const Reprojected r = reproject(there, vectors(-3.0f, 2.0f, 0, 0), Towards::Previous, g, g);
    long long outside = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            if (x < 3 || y < 2) {
                ++outside;
                EXPECT_EQ(r.valid[i], 0) << x << "," << y;
                EXPECT_EQ(r.planes.plane(0)[i], 0.0f);
            } else {
                ASSERT_EQ(r.valid[i], 1) << x << "," << y;
                EXPECT_NEAR(r.planes.plane(0)[i], pattern(float(x - 3), float(y - 2)), 1e-4f);
            }
        }
    EXPECT_EQ(r.counts.outside, outside);
    EXPECT_EQ(r.counts.kept, W * H - outside);

    // Towards the next frame the point moves by -(Z, W): (Z, W) = (1.5, -0.5) puts pixel
    // (x, row) at (x - 1.5, row - 0.5), between pixels: the bilinear mean of four.
    const Reprojected n = reproject(there, vectors(0, 0, 1.5f, -0.5f), Towards::Next, g, g);
    const size_t i = size_t(10) * W + 10;
    ASSERT_EQ(n.valid[i], 1);
    const float* p = there.plane(0);  // (8.5, 9.5): columns 8 and 9 of rows 9 and 10
    const float four = 0.25f * (p[9 * W + 8] + p[9 * W + 9] + p[10 * W + 8] + p[10 * W + 9]);
    EXPECT_NEAR(n.planes.plane(0)[i], four, 1e-5f);
}

// An online history is fetched again every frame. Moved half a pixel right and back ten
// times, bilinear fetches blur a wave of 8 px period to a fifth of its contrast (cos(pi/8)^20);
// Catmull-Rom keeps more than half, and never leaves the range of the pixels it reads.
TEST(Reprojection, CatmullRomKeepsAHistoryFetchedFrameAfterFrame) {
    Image board(W, H, 1);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) board.plane(0)[size_t(y) * W + x] = 0.5f + 0.5f * std::sin(float(M_PI) * float(x) / 4);
    const Guides g = flat_depth(5.0f);
    const GuideBounds bounds = guide_bounds(g, 1);
    auto contrast = [&](Resample how) {
        Image im = board;
        for (int k = 0; k < 20; ++k) {  // (X, Y) = (+-0.5, 0): from half a pixel right, then left
            const Image v = vectors(k % 2 ? -0.5f : 0.5f, 0, 0, 0);
            Reprojected r = reproject({&im}, {&v}, Towards::Previous, g, bounds, g, {}, {how});
            for (size_t i = 0; i < im.pixels(); ++i)
                if (r.valid[i]) im.plane(0)[i] = r.planes.plane(0)[i];
        }
        float lo = 1, hi = 0;
        for (int y = 4; y < H - 4; ++y)
            for (int x = 4; x < W - 4; ++x) {
                const float v = im.plane(0)[size_t(y) * W + x];
                EXPECT_GE(v, 0.0f);
                EXPECT_LE(v, 1.0f);
                lo = std::min(lo, v), hi = std::max(hi, v);
            }
        return hi - lo;
    };
    const float bilinear = contrast(Resample::Bilinear), sharp = contrast(Resample::CatmullRom);
    EXPECT_LT(bilinear, 0.3f);
    EXPECT_GT(sharp, 0.5f);
}

// A still camera sees every surface where it was: zero motion; a camera that is not given
// gives its half of the pass as NaN.
TEST(CameraMotion, AStillCameraGivesNoMotion) {
    Camera c;
    c.world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    c.projection = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, -1.0002, -0.20002, 0, 0, -1, 0};
    Image depth(W, H, 1, 3.0f);
    depth.plane(0)[5] = 0.0f;  // a miss
    const Image v = camera_vectors(c, &c, nullptr, depth, DepthKind::RayFromNearPlane);
    for (size_t i = 0; i < v.pixels(); ++i) {
        if (i == 5) {
            EXPECT_TRUE(std::isnan(v.plane(0)[i]));
            continue;
        }
        EXPECT_NEAR(v.plane(0)[i], 0.0f, 1e-4f);
        EXPECT_NEAR(v.plane(1)[i], 0.0f, 1e-4f);
        EXPECT_TRUE(std::isnan(v.plane(2)[i]) && std::isnan(v.plane(3)[i]));
    }
    // Moved 0.1 right, the camera sees a point 3 units away about 0.1 * 2 / 3 * W / 2 px left.
    Camera moved = c;
    moved.world[3] = 0.1;
    const Image m = camera_vectors(c, &moved, nullptr, depth, DepthKind::AlongAxis);
    const size_t centre = size_t(H / 2) * W + W / 2;
    EXPECT_NEAR(m.plane(0)[centre], -0.1 * 2.0 / 3.0 * W / 2.0, 0.05);
}

// An orthographic camera moved sideways moves every surface alike, however far: by the move
// times P00 * W / 2 px; a panoramic one with no range gives no motion.
TEST(CameraMotion, AnOrthographicCameraMovedSidewaysMovesEverySurfaceAlike) {
    Camera c;
    c.world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    c.projection = {0.5, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, -0.002, -1.0002, 0, 0, 0, 1};  // 4 units wide, near 0.1
    ASSERT_TRUE(c.orthographic());
    EXPECT_FALSE(c.perspective());
    Image depth(W, H, 1, 3.0f);
    for (size_t i = 0; i < depth.pixels(); i += 3) depth.plane(0)[i] = 30.0f;  // a far surface between
    Camera moved = c;
    moved.world[3] = 0.1;
    for (DepthKind kind : {DepthKind::RayFromNearPlane, DepthKind::AlongAxis}) {
        const Image m = camera_vectors(c, &moved, nullptr, depth, kind);
        for (size_t i = 0; i < m.pixels(); ++i) {
            EXPECT_NEAR(m.plane(0)[i], -0.1 * 0.5 * W / 2.0, 1e-4) << i;
            EXPECT_NEAR(m.plane(1)[i], 0.0, 1e-4) << i;
        }
    }
    // Moved along its axis, it sees every surface where it was.
    Camera nearer = c;
    nearer.world[11] = -0.5;
    const Image still = camera_vectors(c, &nearer, nullptr, depth, DepthKind::RayFromNearPlane);
    for (size_t i = 0; i < still.pixels(); ++i) EXPECT_NEAR(still.plane(0)[i], 0.0f, 1e-4f) << i;
    Camera pano = c;
    pano.panoramic = true;
    const Image none = camera_vectors(pano, &moved, nullptr, depth, DepthKind::RayFromNearPlane);
    for (float v : none.data) EXPECT_TRUE(std::isnan(v));
}

// An equirectangular camera turned about its vertical axis moves every surface, however far,
// by the angle over the longitudes the image spans, times its width, and none up or down.
// Tipped up about its x axis instead, it moves them up or down.
TEST(CameraMotion, AnEquirectangularCameraTurnedAboutItsVerticalAxisMovesEverySurfaceAlike) {
    Camera c;
    c.world = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    c.projection = {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, -1.0002, -0.20002, 0, 0, -1, 0};  // near 0.1
    c.panoramic = true;
    c.equirectangular = Camera::Equirectangular{-1.0, 1.0, -0.5, 0.5};
    ASSERT_TRUE(c.projects());
    Image depth(W, H, 1, 3.0f);
    for (size_t i = 0; i < depth.pixels(); i += 3) depth.plane(0)[i] = 30.0f;
    const double a = 0.05;  // radians, turned from +x towards -z (+y the axis, to the left)
    Camera turned = c;
    turned.world = {std::cos(a), 0, std::sin(a), 0, 0, 1, 0, 0, -std::sin(a), 0, std::cos(a), 0, 0, 0, 0, 1};
    for (DepthKind kind : {DepthKind::RayFromNearPlane, DepthKind::AlongAxis}) {
        const Image m = camera_vectors(c, &turned, &turned, depth, kind);
        for (size_t i = 0; i < m.pixels(); ++i) {
            // Turned left, the camera sees everything further right: at a longitude a greater.
            EXPECT_NEAR(m.plane(0)[i], a / 2.0 * W, 1e-3) << i;
            EXPECT_NEAR(m.plane(1)[i], 0.0, 1e-3) << i;
            EXPECT_NEAR(m.plane(2)[i], -a / 2.0 * W, 1e-3) << i;
        }
    }
    // Tipped up about its x axis the latitudes change: a pixel on the centre column moves down
    // the image by the angle over the latitudes it spans.
    Camera tipped = c;
    tipped.world = {1, 0, 0, 0, 0, std::cos(a), -std::sin(a), 0, 0, std::sin(a), std::cos(a), 0, 0, 0, 0, 1};
    const Image t = camera_vectors(c, &tipped, nullptr, depth, DepthKind::AlongAxis);
    const size_t centre = size_t(H / 2) * W + W / 2;
    EXPECT_NEAR(t.plane(1)[centre], -a / 1.0 * H, 0.02);
    EXPECT_NEAR(t.plane(0)[centre], 0.0, 0.02);
}

TEST(Reprojection, RejectsBadVectorsAndOtherSurfaces) {
    const Image there = frame_of();
    Image v = vectors(1.0f, 0.0f, 0, 0);
    const size_t nan_at = size_t(5) * W + 5, huge_at = size_t(6) * W + 6;
    v.plane(0)[nan_at] = std::numeric_limits<float>::quiet_NaN();
    v.plane(1)[huge_at] = 1e30f;
    Guides here = flat_depth(5.0f), before = flat_depth(5.0f);
    // A nearer object covered columns 20-23 in the neighbour frame: here they see the far
    // surface again (a disocclusion), whose history there is the object's.
    for (int y = 0; y < H; ++y)
        for (int x = 20; x < 24; ++x) before.depth.plane(0)[size_t(y) * W + x] = 2.0f;
    // Where the neighbour saw nothing (a miss, depth 0) this pixel's surface did not exist.
    before.depth.plane(0)[size_t(12) * W + 5] = 0.0f;
    const Reprojected r = reproject(there, v, Towards::Previous, here, before);
    EXPECT_EQ(r.valid[nan_at], 0);
    EXPECT_EQ(r.valid[huge_at], 0);
    EXPECT_EQ(r.counts.nonfinite, 2);
    for (int y = 0; y < H; ++y) {
        // x + 1 in [20, 24) reads the object: x in [19, 23) (the shift is whole pixels).
        for (int x = 19; x < 23; ++x) EXPECT_EQ(r.valid[size_t(y) * W + x], 0) << x << "," << y;
        EXPECT_EQ(r.valid[size_t(y) * W + 18], 1) << y;  // reads column 19, the far surface
        EXPECT_EQ(r.valid[size_t(y) * W + W - 1], 0) << y;  // reads column W, outside
    }
    EXPECT_EQ(r.valid[size_t(12) * W + 4], 0);  // reads the miss at (5, 12)
    EXPECT_EQ(r.counts.outside, H);
    EXPECT_EQ(r.counts.disagree, 4 * H + 1);
    EXPECT_EQ(r.counts.kept + r.counts.rejected(), W * H);
    // Nothing rejected reads the neighbour: the planes stay 0 there.
    for (size_t i = 0; i < r.valid.size(); ++i)
        if (!r.valid[i]) {
            EXPECT_EQ(r.planes.plane(0)[i], 0.0f);
        }
}

TEST(Reprojection, TheSameForAnyThreadCount) {
    const Image there = frame_of();
    const Guides g = flat_depth(3.0f);
    const Image v = vectors(-0.3f, 0.7f, 0, 0);
    Reprojected one, all = reproject(there, v, Towards::Previous, g, g);
    tbb::task_arena(1).execute([&] { one = reproject(there, v, Towards::Previous, g, g); });
    EXPECT_EQ(one.planes.data, all.planes.data);
    EXPECT_EQ(one.valid, all.valid);
    EXPECT_GT(all.counts.kept, 0);
}

// The fetches take a row's pixels N at a time where their taps lie close together in the
// neighbour (one motion by the same whole pixels, or one that varies smoothly), one by one
// elsewhere: each gives the bilinear and Catmull-Rom values, here computed pixel by pixel from
// their definitions, at every vector width the machine has.
TEST(Reprojection, AFetchGivesTheSameValuesWhereItsTapsLieSideBySideAndWhereNot) {
    Image there(W, H, 1);
    for (size_t i = 0; i < there.pixels(); ++i) there.plane(0)[i] = float((i * 2654435761u) % 1000) / 1000.0f;
    const Guides g = flat_depth(3.0f);
    const GuideBounds bounds = guide_bounds(g, 1);
    auto bilinear = [&](float x, float y) {
        const int x0 = int(x), y0 = int(y);
        const float ax = x - float(x0), ay = y - float(y0);
        const float* p = there.plane(0);
        auto at = [&](int cx, int cy) { return p[size_t(std::min(cy, H - 1)) * W + size_t(std::min(cx, W - 1))]; };
        return (1 - ax) * (1 - ay) * at(x0, y0) + ax * (1 - ay) * at(x0 + 1, y0) + (1 - ax) * ay * at(x0, y0 + 1) +
               ax * ay * at(x0 + 1, y0 + 1);
    };
    auto catmull_rom = [&](float x, float y) {
        auto weights = [](float t, float w[4]) {
            w[0] = t * (-0.5f + t * (1.0f - 0.5f * t));
            w[1] = 1.0f + t * t * (-2.5f + 1.5f * t);
            w[2] = t * (0.5f + t * (2.0f - 1.5f * t));
            w[3] = t * t * (-0.5f + 0.5f * t);
        };
        const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
        float wx[4], wy[4], v = 0, lo = 1e30f, hi = -1e30f;
        weights(x - float(x0), wx), weights(y - float(y0), wy);
        for (int i = 0; i < 4; ++i)
            for (int j = 0; j < 4; ++j) {
                const int cx = std::clamp(x0 - 1 + i, 0, W - 1), cy = std::clamp(y0 - 1 + j, 0, H - 1);
                const float t = there.plane(0)[size_t(cy) * W + size_t(cx)];
                v += wx[i] * wy[j] * t, lo = std::min(lo, t), hi = std::max(hi, t);
            }
        return std::clamp(v, lo, hi);
    };
    // One motion everywhere (side by side), every third pixel moved a pixel further (not), and
    // a motion that grows across each row and down the image (close together).
    for (int lanes : {16, 8, 4})
    for (int spread : {0, 1, 2}) {
        if (lanes > machine_lanes()) continue;
        limit_machine_lanes(lanes);
        Image v = vectors(-2.3f, 1.6f, 0, 0);
        for (size_t i = 0; i < v.pixels(); ++i) {
            if (spread == 1 && i % 3 == 0) v.plane(0)[i] -= 1.0f;
            if (spread == 2) v.plane(0)[i] += 0.11f * float(i % W), v.plane(1)[i] -= 0.05f * float(i / W);
        }
        for (Resample how : {Resample::Bilinear, Resample::CatmullRom}) {
            const Reprojected r = reproject({&there}, {&v}, Towards::Previous, g, bounds, g, {}, {how});
            int checked = 0;
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const size_t i = size_t(y) * W + x;
                    if (!r.valid[i]) continue;
                    const float px = float(x) + v.plane(0)[i], py = float(y) - v.plane(1)[i];
                    const float want = how == Resample::Bilinear ? bilinear(px, py) : catmull_rom(px, py);
                    EXPECT_NEAR(r.planes.plane(0)[i], want, 1e-5f)
                        << x << "," << y << " spread " << spread << ", " << lanes << " lanes";
                    ++checked;
                }
            EXPECT_GT(checked, W * H / 2);
        }
    }
    limit_machine_lanes(0);
}

TEST(WindowMean, AveragesTheSamplesEachPixelHas) {
    Image here(2, 1, 1);
    here.data = {1.0f, 1.0f};
    Reprojected a, b;
    a.planes = Image(2, 1, 1), b.planes = Image(2, 1, 1);
    a.planes.data = {3.0f, 7.0f}, a.valid = {1, 0};  // pixel 1's history rejected
    b.planes.data = {5.0f, std::numeric_limits<float>::quiet_NaN()}, b.valid = {1, 1};  // a NaN does not count
    const WindowMean w = window_mean(here, {&a, &b});
    EXPECT_EQ(w.samples, (std::vector<unsigned char>{3, 1}));
    EXPECT_FLOAT_EQ(w.planes.data[0], 3.0f);  // (1 + 3 + 5) / 3
    EXPECT_EQ(w.planes.data[1], 1.0f);        // its own value, untouched
}

// A window sums each neighbour as it fetches it, band by band, with no plane of it
// (sum_neighbour): the same sums and counts as its planes fetched (reproject), tested
// (changed_light) and summed (add_to_sum into zeros) in turn, for any thread count. The frame
// is 4 bands of rows high, the last of 5 rows; the motion varies across it, leaves the image
// at its edges and is NaN at some pixels; a NaN in a neighbour's plane keeps the pixels it
// reaches out; the light of the first term changed over a block, and another block's depth
// is another surface.
TEST(WindowMean, ANeighbourSummedAsItIsFetchedIsItsPlanesTestedAndSummed) {
    constexpr int w = 45, h = 3 * kSlidingBand + 5;
    auto noise = [](size_t i, int c) { return float(((i + 977 * size_t(c)) * 2654435761u) % 1000) / 1000.0f; };
    Image here(w, h, 6);
    for (size_t i = 0; i < here.pixels(); ++i)
        for (int c = 0; c < 6; ++c) here.plane(c)[i] = 0.5f + (c < 3 ? 1.0f : 0.2f) * noise(i, c);
    Guides g_here, g_there;
    g_here.depth = Image(w, h, 1), g_there.depth = Image(w, h, 1);
    for (float& d : g_here.depth.data) d = 3.0f;
    g_there.depth = g_here.depth;
    auto neighbour = [&](int seed, Image& stack, Image& colours) {
        stack = Image(w, h, 6), colours = Image(w, h, 3);
        for (size_t i = 0; i < stack.pixels(); ++i) {
            for (int c = 0; c < 6; ++c) stack.plane(c)[i] = 0.5f + (c < 3 ? 1.0f : 0.2f) * noise(i + seed, c);
            for (int c = 0; c < 3; ++c) colours.plane(c)[i] = 0.2f + 0.6f * noise(i + 7 * seed, c + 6);
            const int x = int(i % w), y = int(i / w);
            if (x >= 20 && x < 30 && y >= 30 && y < 50)
                for (int c = 0; c < 3; ++c) stack.plane(c)[i] = 6.0f;  // the first term's light changed
        }
        stack.plane(1)[size_t(60) * w + 10] = std::numeric_limits<float>::quiet_NaN();
    };
    for (int y = 70; y < 80; ++y)
        for (int x = 5; x < 15; ++x) g_there.depth.plane(0)[size_t(y) * w + x] = 9.0f;  // another surface
    Image v(w, h, 4);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            v.plane(0)[i] = -1.3f + 0.07f * float(x), v.plane(1)[i] = 0.6f - 0.03f * float(y);
            v.plane(2)[i] = 0.8f + 0.05f * float(y), v.plane(3)[i] = -0.4f + 0.02f * float(x);
        }
    v.plane(0)[size_t(40) * w + 3] = std::numeric_limits<float>::quiet_NaN();
    const GuideBounds bounds = guide_bounds(g_here, 1);
    const LightBounds light = light_bounds(here, 2, true);
    const std::vector<Resample> how = {Resample::Bilinear, Resample::CatmullRom};
    Image stack[2], colours[2];
    neighbour(11, stack[0], colours[0]), neighbour(23, stack[1], colours[1]);
    const Towards towards[2] = {Towards::Previous, Towards::Next};

    Image want = Image::zeros(w, h, 9);
    std::vector<unsigned char> want_count(here.pixels(), 0);
    TermMasks want_terms(2, std::vector<unsigned char>(here.pixels(), 0));
    std::vector<NeighbourSummed> want_n;
    for (int k = 0; k < 2; ++k) {
        const Reprojected r = reproject({&stack[k], &colours[k]}, {&v}, towards[k], g_here, bounds, g_there, {}, how);
        const TermMasks changed = changed_light(r, light, 2.5f, true);
        add_to_sum(want, want_count, r, &changed, &want_terms);
        NeighbourSummed n{r.counts, {}};
        for (const auto& term : changed) n.light_changed.push_back(changed_where_kept(term, r.valid));
        want_n.push_back(n);
    }
    ASSERT_GT(want_n[0].light_changed[0], 0);
    ASSERT_GT(want_n[0].counts.disagree, 0);
    ASSERT_GT(want_n[0].counts.outside, 0);
    ASSERT_GT(want_n[0].counts.nonfinite, 0);

    for (int threads : {1, 2}) {
        WindowSum sum;
        std::vector<NeighbourSummed> got;
        tbb::task_arena(threads).execute([&] {
            for (int k = 0; k < 2; ++k)
                got.push_back(sum_neighbour(sum, {&stack[k], &colours[k]}, {&v}, towards[k], g_here, bounds, g_there,
                                            {}, how, light, 2.5f));
        });
        EXPECT_EQ(sum.planes.data, want.data) << threads << " threads";
        EXPECT_EQ(sum.count, want_count);
        EXPECT_EQ(sum.term_count, want_terms);
        for (int k = 0; k < 2; ++k) {
            EXPECT_EQ(got[size_t(k)].counts.kept, want_n[size_t(k)].counts.kept);
            EXPECT_EQ(got[size_t(k)].counts.disagree, want_n[size_t(k)].counts.disagree);
            EXPECT_EQ(got[size_t(k)].counts.outside, want_n[size_t(k)].counts.outside);
            EXPECT_EQ(got[size_t(k)].counts.nonfinite, want_n[size_t(k)].counts.nonfinite);
            EXPECT_EQ(got[size_t(k)].light_changed, want_n[size_t(k)].light_changed);
        }
    }
}

TEST(Reprojection, AChainAddsTheMotionOfEachFrameOnTheWay) {
    // This frame moved (-2, +1) (y up) since the previous, which moved (-1, +3) since the one
    // before: pixel (x, row) was at (x - 2, row - 1), and before that at (x - 3, row - 4).
    const Image there = frame_of();
    const Guides g = flat_depth(4.0f);
    const Image here_v = vectors(-2.0f, 1.0f, 0, 0), previous_v = vectors(-1.0f, 3.0f, 0, 0);
    const Reprojected r = reproject(there, {&here_v, &previous_v}, Towards::Previous, g, g);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            ASSERT_EQ(r.valid[i], x >= 3 && y >= 4 ? 1 : 0) << x << "," << y;
            if (r.valid[i]) {
                EXPECT_NEAR(r.planes.plane(0)[i], pattern(float(x - 3), float(y - 4)), 1e-4f);
            }
        }
    // A NaN in the previous frame's vectors, where a point passes, stops that point.
    Image bad = previous_v;
    bad.plane(0)[size_t(10) * W + 10] = std::numeric_limits<float>::quiet_NaN();  // (12, 11) - (2, 1)
    const Reprojected stopped = reproject(there, {&here_v, &bad}, Towards::Previous, g, g);
    EXPECT_EQ(stopped.valid[size_t(11) * W + 12], 0);
    EXPECT_EQ(stopped.counts.nonfinite, 1);
}

TEST(Reprojection, AnEdgeMixesItsSurfacesAndStillPasses) {
    // An edge pixel of this frame mixes depths 2 and 6 (3.0); the neighbour's, with other
    // samples, mixes them otherwise (4.5): the same edge, within its neighbourhood's range.
    // A flat pixel with a depth far from its neighbourhood is still another surface.
    const Image there = frame_of();
    Guides here = flat_depth(2.0f), before = flat_depth(2.0f);
    for (int y = 0; y < H; ++y)
        for (int x = 16; x < W; ++x) here.depth.plane(0)[size_t(y) * W + x] = before.depth.plane(0)[size_t(y) * W + x] = 6.0f;
    const size_t edge = size_t(8) * W + 15, flat = size_t(8) * W + 5;
    here.depth.plane(0)[edge] = 3.0f, before.depth.plane(0)[edge] = 4.5f;
    before.depth.plane(0)[flat] = 4.5f;
    const Image still = vectors(0, 0, 0, 0);
    const Reprojected r = reproject(there, still, Towards::Previous, here, before);
    EXPECT_EQ(r.valid[edge], 1);
    EXPECT_EQ(r.valid[flat], 0);
    ReprojectionTests own_value;
    own_value.neighbourhood = 0;  // tested against the pixel's own depth, the edge fails too
    EXPECT_EQ(reproject(there, still, Towards::Previous, here, before, own_value).valid[edge], 0);
}

TEST(Reprojection, ASilhouetteAgainstTheBackgroundIsOnePartCoveredSurface) {
    // A surface (depth 5, normal +z) on columns 0-15, the background (misses: depth 0, no
    // normal) from 16. Cycles averages the guides over a pixel's samples, a miss adding 0, so
    // a silhouette pixel's depth and normal length are its coverage times the surface's, and
    // the coverage changes with each frame's samples: here column 16 caught no sample of the
    // surface, the neighbour's a quarter; here column 15 half, the neighbour's none. Both are
    // the same surface. A hit deep in the background (column 25, nothing hit around it here)
    // is another surface, and so is column 16 with silhouettes tested as any other edge.
    const Image there = frame_of();
    auto frame_guides = [] {
        Guides g;
        g.depth = Image(W, H, 1);
        g.normal = Image(W, H, 3);
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < 16; ++x) g.depth.plane(0)[size_t(y) * W + x] = 5.0f, g.normal.plane(2)[size_t(y) * W + x] = 1.0f;
        return g;
    };
    Guides here = frame_guides(), before = frame_guides();
    const size_t missed = size_t(8) * W + 16, half = size_t(8) * W + 15, deep = size_t(8) * W + 25;
    before.depth.plane(0)[missed] = 1.25f, before.normal.plane(2)[missed] = 0.25f;
    here.depth.plane(0)[half] = 2.5f, here.normal.plane(2)[half] = 0.5f;
    before.depth.plane(0)[half] = 0.0f, before.normal.plane(2)[half] = 0.0f;
    before.depth.plane(0)[deep] = 5.0f, before.normal.plane(2)[deep] = 1.0f;
    const Image still = vectors(0, 0, 0, 0);
    const Reprojected r = reproject(there, still, Towards::Previous, here, before);
    EXPECT_EQ(r.valid[missed], 1);
    EXPECT_EQ(r.valid[half], 1);
    EXPECT_EQ(r.valid[deep], 0);
    ReprojectionTests as_any_edge;
    as_any_edge.silhouettes = false;
    const Reprojected strict = reproject(there, still, Towards::Previous, here, before, as_any_edge);
    EXPECT_EQ(strict.valid[missed], 0);
    EXPECT_EQ(strict.valid[half], 0);
    EXPECT_EQ(strict.valid[deep], 0);
}

// A still surface of `channels` planes whose light is 1 +- 0.2 here, and a neighbour's
// reprojected planes: the same, but the first term's light (planes 0-2) is 4 on columns 12
// and up (a highlight, or the light beside a shadow, moved there).
constexpr int S = 24;
struct MovedLight {
    Image here;
    Reprojected there;
};
// A neighbour's reprojected planes, every pixel kept.
Reprojected all_kept(Image planes) {
    Reprojected r;
    r.valid.assign(planes.pixels(), 1);
    r.planes = std::move(planes);
    return r;
}

// An S x S light of one term: value(x, y) in each of its three planes.
template <class F>
Image grey(const F& value) {
    Image im(S, S, 3);
    for (int y = 0; y < S; ++y)
        for (int x = 0; x < S; ++x)
            for (int c = 0; c < 3; ++c) im.plane(c)[size_t(y) * S + x] = value(x, y);
    return im;
}

MovedLight moved_light(int channels) {
    MovedLight m;
    m.here = Image(S, S, channels);
    for (size_t i = 0; i < m.here.pixels(); ++i)
        for (int c = 0; c < channels; ++c) m.here.plane(c)[i] = (i % 2) ? 1.2f : 0.8f;
    m.there = all_kept(m.here);
    for (int y = 0; y < S; ++y)
        for (int x = 12; x < S; ++x)
            for (int c = 0; c < 3; ++c) m.there.planes.plane(c)[size_t(y) * S + x] = 4.0f;
    return m;
}

// A neighbour fetched half a pixel across a silhouette against the background: each pixel of
// the surface's last column takes half its taps from the background, a miss, whose
// illumination is 0. Fetched over its hits too (sum_neighbour's `hits`), the column's
// illumination is the surface's; without them it is half of it, or the light test leaves it out.
TEST(WindowMean, ASilhouetteIsFetchedOverItsHits) {
    constexpr int w = 32, h = 24, edge = 16;
    Guides g;
    g.depth = Image(w, h, 1);
    Image here(w, h, 3), stack(w, h, 3), colours(w, h, 3), hits(w, h, 1), v(w, h, 4, 0.0f);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            const bool hit = x < edge;
            g.depth.plane(0)[i] = hit ? 3.0f : 0.0f;
            hits.plane(0)[i] = hit ? 1.0f : 0.0f;
            // A few percent of noise, as any render has: the light test's spread.
            const float noise = 0.03f * float(int((i * 2654435761u) % 201) - 100) / 100.0f;
            for (int c = 0; c < 3; ++c) {
                here.plane(c)[i] = stack.plane(c)[i] = hit ? 1.0f + noise : 0.0f;
                colours.plane(c)[i] = hit ? 0.5f : 0.0f;
            }
            v.plane(0)[i] = 0.5f;  // each point was half a pixel to the right in the previous frame
        }
    const GuideBounds bounds = guide_bounds(g, 1);
    const LightBounds light = light_bounds(here, 2, true);
    const std::vector<Resample> how = {Resample::Bilinear, Resample::CatmullRom, Resample::Bilinear};
    auto summed = [&](bool over_hits) {
        WindowSum sum;
        std::vector<const Image*> there = {&stack, &colours};
        if (over_hits) there.push_back(&hits);
        sum_neighbour(sum, there, {&v}, Towards::Previous, g, bounds, g, {}, how, light, 2.5f, nullptr, over_hits);
        EXPECT_EQ(sum.planes.channels, 6);  // the hits are not summed
        return sum;
    };
    const WindowSum with = summed(true), without = summed(false);
    for (int y = 2; y < h - 2; ++y) {
        const size_t i = size_t(y) * w + edge - 1;
        ASSERT_EQ(with.term_count[0][i], 1) << y;
        EXPECT_NEAR(with.planes.plane(0)[i], 1.0f, 0.05f) << y;  // the surface's two taps, within their noise
        EXPECT_TRUE(without.term_count[0][i] == 0 || std::abs(without.planes.plane(0)[i] - 1.0f) > 0.25f) << y;
    }
}

// A silhouette against the background: hits (depth 3, and 2 in column 13) left of column 16,
// misses from it. Cycles' Vector pass gives a miss the background's motion, 0, and each hit
// its surface's. On the silhouette each pixel takes the front-most hit's vector in its 3x3
// neighbourhood; elsewhere, and without a depth, the pass is as it was.
TEST(Reprojection, ASilhouettesPixelsFollowTheFrontMostSurfaceBesideThem) {
    Guides g;
    g.depth = Image(W, H, 1);
    Image v(W, H, 4, 0.0f);
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(y) * W + x;
            g.depth.plane(0)[i] = x < 16 ? (x == 13 ? 2.0f : 3.0f) : 0.0f;
            const float m = x < 16 ? (x == 13 ? 5.0f : 2.0f) : 0.0f;
            for (int c = 0; c < 4; ++c) v.plane(c)[i] = m + 0.25f * float(c);
        }
    const Image out = silhouette_vectors(v, g.depth, guide_bounds(g, 1).silhouette);
    auto vec = [&](const Image& im, int x, int c) { return im.plane(c)[size_t(5) * W + size_t(x)]; };
    for (int c = 0; c < 4; ++c) {
        EXPECT_EQ(vec(out, 16, c), vec(v, 15, c)) << c;  // a miss beside the hits: their motion
        EXPECT_EQ(vec(out, 17, c), 0.0f + 0.25f * float(c)) << c;  // misses all round: as it was
        EXPECT_EQ(vec(out, 15, c), vec(v, 15, c)) << c;  // a hit beside a miss: the front-most hit near it
        EXPECT_EQ(vec(out, 5, c), vec(v, 5, c)) << c;    // off the silhouette: as it was
    }
    EXPECT_EQ(vec(out, 14, 0), vec(v, 14, 0));  // columns 13-15 around it hold no miss: as it was
    // A hit of a silhouette whose nearer neighbour is column 13's (depth 2) takes its vector.
    Guides g2 = g;
    for (int y = 0; y < H; ++y) g2.depth.plane(0)[size_t(y) * W + 14] = 2.0f, v.plane(0)[size_t(y) * W + 14] = 7.0f;
    const Image out2 = silhouette_vectors(v, g2.depth, guide_bounds(g2, 1).silhouette);
    EXPECT_EQ(vec(out2, 15, 0), 7.0f);  // columns 14-16: the front-most hit is column 14
    EXPECT_EQ(silhouette_vectors(v, Image(), {}).data, v.data);  // no depth: as it is
}

// An edge's colours (EdgeColours) at 16 samples per pixel: between a white surface (left,
// colour 0.8 a channel) and a dark one (right, 0.1), the pixel of column 15 is covered a
// quarter by the white one in this frame; beside it, from column 24, a silhouette against
// the background whose pixel of column 24 all of this frame's samples missed. A neighbour's
// colours there count where they cover these pixels as this frame's do, to within 16
// samples' noise, and not where the edges moved.
TEST(WindowMean, AnEdgesColourCountsOnlyAtThisFramesCoverage) {
    constexpr int w = 32, h = 8, samples = 16;
    auto colour_at = [](int x, float white_edge, float surface_edge) {
        if (x < 15) return 0.8f;
        if (x == 15) return 0.1f + white_edge * 0.7f;  // white_edge of its samples on the white surface
        if (x < 24) return 0.1f;
        if (x == 24) return surface_edge * 0.1f;  // surface_edge of its samples on the dark surface
        return 0.0f;
    };
    Guides g;
    g.depth = Image(w, h, 1), g.normal = Image(w, h, 3, 0.0f);
    Image here(w, h, 3);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const size_t i = size_t(y) * w + x;
            g.depth.plane(0)[i] = x < 24 ? 3.0f : 0.0f;
            g.normal.plane(2)[i] = x < 24 ? 1.0f : 0.0f;
            for (int c = 0; c < 3; ++c) here.plane(c)[i] = colour_at(x, 0.25f, 0.0f);
        }
    const GuideBounds bounds = guide_bounds(g, 1);
    ASSERT_TRUE(bounds.silhouette[size_t(3) * w + 24] && !bounds.silhouette[size_t(3) * w + 15]);
    const EdgeColours ec = edge_colours({here.plane(0), here.plane(1), here.plane(2)}, &bounds.silhouette, g.normal,
                                        samples, w, h);
    // The neighbour's colours, fetched at this frame's pixels, and how many of its pixels are rejected.
    auto rejected = [&](float white_edge, float surface_edge, std::vector<unsigned char>& valid) {
        Reprojected r;
        r.planes = Image(w, h, 3);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                for (int c = 0; c < 3; ++c) r.planes.plane(c)[size_t(y) * w + x] = colour_at(x, white_edge, surface_edge);
        r.valid.assign(size_t(w) * h, 1);
        const long long n = reject_other_coverage(r, ec, 0);
        valid = r.valid;
        return n;
    };
    std::vector<unsigned char> valid;
    EXPECT_EQ(rejected(0.25f, 0.0f, valid), 0);  // the same coverage
    EXPECT_EQ(rejected(0.4f, 0.1f, valid), 0);   // within the noise of 16 samples
    EXPECT_EQ(rejected(0.75f, 0.0f, valid), h);  // the colour edge moved: column 15 of every row
    for (int y = 0; y < h; ++y) EXPECT_FALSE(valid[size_t(y) * w + 15]) << y;
    EXPECT_EQ(rejected(0.25f, 0.6f, valid), h);  // the silhouette moved onto the empty pixel
    for (int y = 0; y < h; ++y) EXPECT_FALSE(valid[size_t(y) * w + 24]) << y;
}

TEST(WindowMean, ANeighbourWhoseLightChangedIsRejected) {
    // In the neighbour a highlight has moved onto columns 12 and up; elsewhere its light is
    // here's, with one bright sample (3), as a few samples per pixel give. The moved light is
    // rejected; the bright sample is not (a test of single samples would take such samples
    // out, and darken).
    auto [here, r] = moved_light(3);
    const size_t bright = size_t(10) * S + 4;
    for (int c = 0; c < 3; ++c) r.planes.plane(c)[bright] = 3.0f;
    const LightBounds b = light_bounds(here, 2);
    ASSERT_EQ(b.terms(), 1);
    const long long rejected = reject_changed_light(r, b, 2.0f);
    EXPECT_EQ(r.valid[bright], 1);
    for (int y = 0; y < S; ++y) {
        for (int x = 0; x < 8; ++x) EXPECT_EQ(r.valid[size_t(y) * S + x], 1) << x << "," << y;
        for (int x = 12; x < S; ++x) EXPECT_EQ(r.valid[size_t(y) * S + x], 0) << x << "," << y;
    }
    long long cleared = 0;
    for (unsigned char v : r.valid) cleared += v == 0;
    EXPECT_EQ(rejected, cleared);
}

TEST(WindowMean, ATermWhoseLightChangedIsLeftOutAloneTheOthersKept) {
    // Two terms: in the neighbour the first one's light has changed on columns 12 and up;
    // the second one's is this frame's. Term by term, only the first is left out there, and
    // only of its own triple; a whole-pixel test takes both out.
    const auto [here, r] = moved_light(6);
    const LightBounds b = light_bounds(here, 2);
    ASSERT_EQ(b.terms(), 2);
    const TermMasks changed = changed_light(r, b, 2.0f, true);
    ASSERT_EQ(changed.size(), 2u);
    const size_t moved = size_t(10) * S + 16, same = size_t(10) * S + 4;
    EXPECT_EQ(changed[0][moved], 1);
    EXPECT_EQ(changed[0][same], 0);
    for (unsigned char c : changed[1]) EXPECT_EQ(c, 0);

    Image sum = Image(S, S, 6);
    std::vector<unsigned char> count(here.pixels(), 0);
    TermMasks terms(2, std::vector<unsigned char>(here.pixels(), 0));
    add_to_sum(sum, count, r, &changed, &terms);
    EXPECT_EQ(count[moved], 1);  // its guides agree: the colours and guides are summed
    EXPECT_EQ(terms[0][moved], 0);
    EXPECT_EQ(terms[1][moved], 1);
    EXPECT_EQ(terms[0][same], 1);
    EXPECT_EQ(sum.plane(0)[moved], 0.0f);
    EXPECT_EQ(sum.plane(3)[moved], r.planes.plane(3)[moved]);

    Reprojected whole = r;
    reject_changed_light(whole, b, 2.0f);
    EXPECT_EQ(whole.valid[moved], 0);
}

TEST(WindowMean, ALightThatDidNotChangeIsNotChangedWhereItIsBlack) {
    // Light on the left and the top, none elsewhere: in this frame an even light, in the
    // neighbour samples of a wide range (1e-5 to 1e5, as a caustic beside a shadow). Where
    // neither has light, both sides' means and spreads must be exactly 0: sums that carry the
    // rounding of the light before them (a running sum, adding and taking away values 10
    // orders apart) leave a mean a little off 0 against a spread of 0, and reject.
    auto light = [](bool wide) {
        return grey([wide](int x, int y) {
            const float lit = wide ? 0.37f * std::pow(10.0f, float((x * 5 + y * 3) % 11 - 5)) : 1.0f;
            return x < 10 || y < 6 ? lit : 0.0f;
        });
    };
    const Image here = light(false), there = light(true);
    for (bool noise : {false, true}) {
        const TermMasks changed = changed_light(all_kept(there), light_bounds(here, 2, noise), 2.0f, noise);
        long long dark_changed = 0;
        for (int y = 9; y < S; ++y)
            for (int x = 13; x < S; ++x) dark_changed += changed[0][size_t(y) * S + x];
        EXPECT_EQ(dark_changed, 0) << (noise ? "term by term" : "whole pixels");
    }
}

// At pixel i, the neighbour whose edge `moved` is another light to the per-term test
// (noise: true), not to the whole-spread one; the one whose edge stayed is kept.
void expect_moved_light_changed(const Reprojected& moved, const Reprojected& stayed, const LightBounds& b, size_t i) {
    EXPECT_EQ(changed_light(moved, b, 2.0f, false)[0][i], 0);
    EXPECT_EQ(changed_light(moved, b, 2.0f, true)[0][i], 1);
    EXPECT_EQ(changed_light(stayed, b, 2.0f, true)[0][i], 0);
}

TEST(WindowMean, AShadowEdgeThatMovedIsChangedLightOffThePlane) {
    // A clean shadow edge: light rising from 0 to 1 over columns 8-16, with a little noise
    // (a checkerboard of +-0.01). In the neighbour it lies half a pixel further right. The
    // spread of a window on the edge is mostly the edge's gradient, and a tolerance from it
    // lets the moved edge through; off the plane, what is left is the noise, and the moved
    // edge is another light. The same edge where it was, with the other half of the noise,
    // is kept either way.
    auto edge = [](float shift, float sign) {
        return grey([&](int x, int y) {
            const float v = std::clamp((float(x) - shift - 8.0f) / 8.0f, 0.0f, 1.0f) + 0.2f;
            return v + sign * ((x + y) % 2 ? 0.01f : -0.01f);
        });
    };
    const LightBounds b = light_bounds(edge(0.0f, 1.0f), 2);
    expect_moved_light_changed(all_kept(edge(0.5f, -1.0f)), all_kept(edge(0.0f, -1.0f)), b, size_t(12) * S + 12);
}

TEST(WindowMean, ASharpShadowThatMovedIsChangedLightByTheTermsTypicalNoise) {
    // A contact shadow's sharp edge, light 0.2 left of column 12 and 1.2 from it, with a
    // little noise (a checkerboard of +-1%); in the neighbour the edge lies half a pixel
    // further left (column 11 half lit). Two pixels from the edge, its window holds one
    // column of the light: a step is no plane, and off the plane the spread there is still
    // mostly the step, which lets the moved edge through; held to kTypicalNoiseCap times the
    // term's typical relative noise (here 1%, the flat pixels'), it is another light. The
    // edge where it was, with the other half of the noise, is kept.
    auto step = [](float at, float sign) {
        return grey([&](int x, int y) {
            const float lit = std::clamp(float(x) + 1.0f - at, 0.0f, 1.0f);  // the share of the pixel right of `at`
            return (0.2f + lit) * (1.0f + sign * ((x + y) % 2 ? 0.01f : -0.01f));
        });
    };
    const LightBounds b = light_bounds(step(12.0f, 1.0f), 2);
    ASSERT_EQ(b.typical_noise.size(), 1u);
    EXPECT_NEAR(b.typical_noise[0], 0.01f, 0.005f);
    expect_moved_light_changed(all_kept(step(11.5f, -1.0f)), all_kept(step(12.0f, -1.0f)), b, size_t(12) * S + 10);
}

TEST(SlidingBoxSums, AreTheWindowsSumsOnEveryBandAndThreadCount) {
    // Bands of kSlidingBand rows, a window wider than the image's last band and its columns,
    // and one whose rows slide a running sum.
    for (auto [W, H, r] : {std::tuple{37, 3 * kSlidingBand + 5, 2}, std::tuple{5, 40, 3}, std::tuple{64, 7, 4},
                           std::tuple{40, 20, 6}}) {
        std::vector<float> v(size_t(W) * H * 2);
        for (size_t i = 0; i < v.size(); ++i) v[i] = float((i * 7919) % 101) / 7.0f - 5.0f;
        auto at = [&](int m, int x, int y) { return v[(size_t(m) * H + size_t(y)) * W + size_t(x)]; };
        auto run = [&](int threads) {
            std::vector<double> out(v.size());
            tbb::task_arena(threads).execute([&] {
                sliding_box_sums(W, H, r, 2, [&](int y, float* const* rows) {
                    for (int m = 0; m < 2; ++m)
                        for (int x = 0; x < W; ++x) rows[m][x] = at(m, x, y);
                }, [&](int y, const double* const* sums) {
                    for (int m = 0; m < 2; ++m)
                        for (int x = 0; x < W; ++x) out[(size_t(m) * H + size_t(y)) * W + size_t(x)] = sums[m][x];
                });
            });
            return out;
        };
        const std::vector<double> one = run(1), two = run(2);
        for (int m = 0; m < 2; ++m)
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    double want = 0;
                    int n = 0;
                    for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
                        for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) want += at(m, xx, yy), ++n;
                    const size_t i = (size_t(m) * H + size_t(y)) * W + size_t(x);
                    ASSERT_NEAR(one[i], want, 1e-9) << W << "x" << H << " r " << r << " at " << x << "," << y;
                    ASSERT_EQ(one[i], two[i]);
                    ASSERT_EQ(n, window_span(x, r, W) * window_span(y, r, H));
                }
    }
}

}  // namespace
}  // namespace lf
