// The note the add-on writes into a render's EXR header (blender_addon/cycles_filter/
// header_note.py): the frame's camera, for reprojection where a render has no Vector pass
// (camera_motion.h), and which of the frame's samples the render holds, for two halves of one
// budget (half_renders.h).
#pragma once

#include <optional>
#include <string>

#include "cycles/exr_io.h"
#include "pipeline/camera_motion.h"

namespace lf {

/// The prefix of the header's Note that the add-on writes: a JSON object follows.
constexpr const char* kHeaderNotePrefix = "cycles_filter ";
/// The same, as earlier versions wrote it (a camera alone).
constexpr const char* kCameraNotePrefix = "cycles_filter.camera ";

/// The file's camera from its note: the row-major "world" and "projection" matrices (16
/// numbers each), "motion_blur" (true or false; absent: false), "type", Blender's camera type
/// (PERSP, ORTHO or PANO; absent: the projection tells), and for a PANO camera "panorama":
/// Cycles' "type" (EQUIRECTANGULAR, FISHEYE_EQUISOLID, ...) and, for an equirectangular one,
/// its "longitude" and "latitude" ranges ([min, max] in radians; Camera::Equirectangular), for
/// a fisheye its "fov" (radians) and an equisolid one's "lens" (mm) and "sensor" ([width,
/// height] in mm across the image; Camera::Fisheye; a fisheye without "fov" is not followed).
/// None where there is no such note, it does not parse, or it holds no camera.
std::optional<Camera> camera_of(const ExrFile& file);

/// Which of its frame's samples a render holds: `count` samples from `offset` of the sequence
/// that `seed` gives (animated: Cycles varies it by frame).
struct SampleRange {
    long long seed = 0;
    bool animated_seed = false;
    long long offset = 0, count = 0;
};

/// The file's samples from its note: "samples", an object of "seed", "animated_seed",
/// "offset" and "count". None where there is no such note, it does not parse, or it does not
/// say.
std::optional<SampleRange> samples_of(const ExrFile& file);

/// The file's note with its samples set to `r` (its other fields kept), in the add-on's form;
/// empty where the file has no note of the add-on's.
std::string note_with_samples(const ExrFile& file, const SampleRange& r);

}  // namespace lf
