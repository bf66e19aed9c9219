// The camera the add-on writes into each frame's EXR header (blender_addon/cycles_filter/
// camera_note.py), for reprojection where a render has no Vector pass (camera_motion.h).
#pragma once

#include <optional>

#include "cycles/exr_io.h"
#include "pipeline/camera_motion.h"

namespace lf {

/// The prefix of the header's Note that holds a camera.
constexpr const char* kCameraNotePrefix = "cycles_filter.camera ";

/// The file's camera: its Note attribute, kCameraNotePrefix and a JSON object of the
/// row-major "world" and "projection" matrices (16 numbers each), "motion_blur" (true or
/// false; absent: false), "type", Blender's camera type (PERSP, ORTHO or PANO; absent: the
/// projection tells), and for a PANO camera "panorama": Cycles' "type" (EQUIRECTANGULAR,
/// FISHEYE_EQUISOLID, ...) and, for an equirectangular one, its "longitude" and "latitude"
/// ranges ([min, max] in radians; Camera::Equirectangular). None where there is no such note,
/// or it does not parse.
std::optional<Camera> camera_of(const ExrFile& file);

}  // namespace lf
