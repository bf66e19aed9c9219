// The note the add-on writes into a render's header (header_note.h): the frame's camera and
// which samples the render holds, read where whole and refused otherwise.
#include <gtest/gtest.h>

#include <string>

#include "cycles/header_note.h"

namespace lf {
namespace {

// A file whose header holds `note` alone.
ExrFile file_with(const std::string& note) {
    ExrFile f;
    f.header.emplace_back("Note", note);
    return f;
}

// The camera: the earlier versions' note read as well.
TEST(HeaderNote, TheCameraReadWhereWholeAndRefusedOtherwise) {
    const std::string m16 = "[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]";
    const std::string p16 = "[2,0,0,0, 0,2,0,0, 0,0,-1,-0.2, 0,0,-1,0]";
    const std::string prefix = kHeaderNotePrefix;
    const auto c = camera_of(file_with(prefix + R"({"world": )" + m16 + R"(, "projection": )" + p16 +
                                       R"(, "motion_blur": true})"));
    ASSERT_TRUE(c);
    const auto earlier = camera_of(file_with(std::string(kCameraNotePrefix) + R"({"world": )" + m16 +
                                             R"(, "projection": )" + p16 + "}"));
    ASSERT_TRUE(earlier);
    EXPECT_FALSE(earlier->motion_blur);
    EXPECT_EQ(c->world[0], 1.0);
    EXPECT_EQ(c->projection[11], -0.2);
    EXPECT_TRUE(c->motion_blur);
    EXPECT_TRUE(c->perspective());
    EXPECT_FALSE(c->panoramic);
    // A panoramic camera's note carries a perspective matrix, which is not how it sees: it is
    // followed only as an equirectangular one, by its range.
    const std::string pano_note = prefix + R"({"world": )" + m16 + R"(, "projection": )" + p16 + R"(, "type": "PANO")";
    const auto pano = camera_of(file_with(pano_note + "}"));
    ASSERT_TRUE(pano);
    EXPECT_TRUE(pano->panoramic);
    EXPECT_FALSE(pano->projects());
    // A fisheye is followed by its field of view (and an equisolid one's lens and sensor); a
    // note without them keeps the camera, not followed.
    const auto fisheye = camera_of(file_with(pano_note + R"(, "panorama": {"type": "FISHEYE_EQUIDISTANT"}})"));
    ASSERT_TRUE(fisheye);
    EXPECT_FALSE(fisheye->projects());
    const auto equidistant = camera_of(file_with(pano_note + R"(, "panorama": {"type": "FISHEYE_EQUIDISTANT", "fov": 1.5}})"));
    ASSERT_TRUE(equidistant && equidistant->fisheye);
    EXPECT_TRUE(equidistant->projects());
    EXPECT_FALSE(equidistant->fisheye->equisolid);
    EXPECT_EQ(equidistant->fisheye->fov, 1.5);
    const auto equisolid = camera_of(file_with(
        pano_note + R"(, "panorama": {"type": "FISHEYE_EQUISOLID", "fov": 3.1, "lens": 10.5, "sensor": [36, 24]}})"));
    ASSERT_TRUE(equisolid && equisolid->fisheye);
    EXPECT_TRUE(equisolid->projects());
    EXPECT_TRUE(equisolid->fisheye->equisolid);
    EXPECT_EQ(equisolid->fisheye->lens, 10.5);
    EXPECT_EQ(equisolid->fisheye->sensor_height, 24.0);
    const auto mirror = camera_of(file_with(pano_note + R"(, "panorama": {"type": "MIRRORBALL"}})"));
    ASSERT_TRUE(mirror);
    EXPECT_FALSE(mirror->projects());
    const auto equirect = camera_of(file_with(
        pano_note + R"(, "panorama": {"type": "EQUIRECTANGULAR", "longitude": [-0.5, 0.5], "latitude": [-0.25, 0.3]}})"));
    ASSERT_TRUE(equirect && equirect->equirectangular);
    EXPECT_TRUE(equirect->projects());
    EXPECT_FALSE(equirect->perspective());
    EXPECT_EQ(equirect->equirectangular->longitude_min, -0.5);
    EXPECT_EQ(equirect->equirectangular->latitude_max, 0.3);
    for (const std::string& bad : {
             std::string("a note of the user's own"),
             prefix + "{not json",
             prefix + R"({"world": [1, 2, 3], "projection": )" + p16 + "}",
             prefix + R"({"world": )" + m16 + "}",
             prefix + R"({"world": )" + m16 + R"(, "projection": )" + p16 + R"(, "motion_blur": "yes"})",
             prefix + R"({"world": )" + m16 + R"(, "projection": )" + p16 + R"(, "type": 1})",
             prefix + R"({"world": ["a",0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1], "projection": )" + p16 + "}",
             pano_note + R"(, "panorama": 1})",
             pano_note + R"(, "panorama": {"type": "EQUIRECTANGULAR", "longitude": [-0.5, 0.5]}})",
             pano_note + R"(, "panorama": {"type": "EQUIRECTANGULAR", "longitude": [-0.5], "latitude": [0, 1]}})",
             pano_note + R"(, "panorama": {"type": "EQUIRECTANGULAR", "longitude": ["a", 1], "latitude": [0, 1]}})",
             pano_note + R"(, "panorama": {"type": "FISHEYE_EQUIDISTANT", "fov": "wide"}})",
             pano_note + R"(, "panorama": {"type": "FISHEYE_EQUISOLID", "fov": 3.1, "lens": 10.5}})",
             pano_note + R"(, "panorama": {"type": "FISHEYE_EQUISOLID", "fov": 3.1, "lens": 10.5, "sensor": [36]}})",
             prefix + R"({"samples": {"seed": 0, "animated_seed": false, "offset": 0, "count": 2}})",  // no camera
         })
        EXPECT_FALSE(camera_of(file_with(bad))) << bad;
    EXPECT_FALSE(camera_of(ExrFile{}));
}

// Which samples a render holds: the whole render of two halves gets their run together, the
// note's camera kept.
TEST(HeaderNote, TheSamplesReadWhereWholeAndRefusedOtherwise) {
    const std::string prefix = kHeaderNotePrefix;
    const ExrFile half = file_with(prefix + R"({"type": "PERSP", "samples": {"seed": 7, "animated_seed": true, "offset": 8, "count": 8}})");
    const auto s = samples_of(half);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->seed, 7);
    EXPECT_TRUE(s->animated_seed);
    EXPECT_EQ(s->offset, 8);
    EXPECT_EQ(s->count, 8);
    const std::string whole = note_with_samples(half, SampleRange{7, true, 0, 16});
    const auto w = samples_of(file_with(whole));
    ASSERT_TRUE(w);
    EXPECT_EQ(w->offset, 0);
    EXPECT_EQ(w->count, 16);
    EXPECT_NE(whole.find(R"("type":"PERSP")"), std::string::npos) << whole;
    EXPECT_EQ(note_with_samples(file_with("a note of the user's own"), *w), "");
    for (const std::string& bad : {
             std::string("a note of the user's own"),
             prefix + R"({"type": "PERSP"})",
             prefix + R"({"samples": 3})",
             prefix + R"({"samples": {"seed": 7, "offset": 8, "count": 8}})",
             prefix + R"({"samples": {"seed": 7.5, "animated_seed": true, "offset": 8, "count": 8}})",
             prefix + R"({"samples": {"seed": 7, "animated_seed": 1, "offset": 8, "count": 8}})",
             prefix + R"({"samples": {"seed": 7, "animated_seed": true, "offset": -1, "count": 8}})",
             prefix + R"({"samples": {"seed": 7, "animated_seed": true, "offset": 0, "count": 0}})",
         })
        EXPECT_FALSE(samples_of(file_with(bad))) << bad;
}

}  // namespace
}  // namespace lf
