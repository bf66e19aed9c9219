// Motion from the camera alone, where a render has no Vector pass (Cycles writes none with
// motion blur on): each pixel's surface point, from its depth, seen by the camera of another
// frame. Right for a still scene under a moving camera; a moving object's samples land on
// what was behind it, and the guides' test rejects them (reprojection.h).
#pragma once

#include <array>
#include <optional>

#include "core/image.h"

namespace lf {

/// A frame's camera as Blender gives it (row-major 4x4): `world`, camera to world
/// (Object.matrix_world); `projection`, camera to clip space (Object.calc_matrix_camera at the
/// render's resolution), OpenGL's convention: the camera looks down -z, y up.
struct Camera {
    std::array<double, 16> world{}, projection{};
    /// The frame was rendered with motion blur: Blender 3.4 then writes a Vector pass of
    /// zeros, which is no motion and must not be read as one.
    bool motion_blur = false;
    /// A panoramic camera (Blender's PANO): its projection matrix is a perspective one's, which
    /// is not how it sees. Only an equirectangular one is followed, by the range below; the
    /// matrix still gives the near clip plane.
    bool panoramic = false;
    /// Cycles' equirectangular panorama: the longitudes and latitudes (radians) that the image
    /// spans, left to right and bottom to top, in the camera's own frame: longitude 0 and
    /// latitude 0 look down its -z, longitude grows towards its +x, latitude towards its +y.
    struct Equirectangular {
        double longitude_min, longitude_max, latitude_min, latitude_max;
    };
    std::optional<Equirectangular> equirectangular;
    /// Cycles' fisheye panoramas, looking down the camera's -z, the image's right towards its
    /// +x and its top towards its +y. A pixel at (a, b) from the image's centre sees at the
    /// angle theta from the axis, towards (a, b): equidistant, a and b over half the image's
    /// width and height (in [-1, 1]), theta = r fov / 2 with r = |(a, b)|, up to r = 1;
    /// equisolid, a and b in millimetres on a sensor of sensor_width x sensor_height across
    /// the image, theta = 2 asin(r / (2 lens)), up to theta = fov / 2. Beyond, nothing is seen.
    struct Fisheye {
        bool equisolid = false;
        double fov = 0.0, lens = 0.0, sensor_width = 0.0, sensor_height = 0.0;
    };
    std::optional<Fisheye> fisheye;
    /// Perspective: the projection's last row is (0, 0, -1, 0).
    bool perspective() const;
    /// Orthographic: the projection's last row is (0, 0, 0, 1).
    bool orthographic() const;
    /// A panoramic camera whose range is given, as a span of each angle greater than 0.
    bool equirectangular_panorama() const;
    /// A panoramic camera whose fisheye is given: a field of view above 0, and an equisolid
    /// one's lens and sensor.
    bool fisheye_panorama() const;
    /// The cameras camera_vectors follows: perspective, orthographic, equirectangular or fisheye.
    bool projects() const { return perspective() || orthographic() || equirectangular_panorama() || fisheye_panorama(); }
};

/// What a depth plane measures. Cycles' Denoising Depth (0 where nothing was hit) is the
/// length of the pixel's ray from where it starts, on the near clip plane (checked against
/// the Vector pass of a Blender 3.4 render: docs/temporal.md); its Depth (Z) pass is the
/// distance from the camera along its axis (a panoramic camera's: from its origin, along the
/// ray).
enum class DepthKind { RayFromNearPlane, AlongAxis };

/// A Vector pass (4 planes, the convention of reprojection.h) for a still scene: per pixel of
/// this frame (`here`, the size of `depth`), where its surface point lies in the frame before
/// (`previous`: X and Y) and after (`next`: Z and W). A half whose camera is not given, and a
/// pixel with no depth, or whose point lies behind the other camera, are NaN: not a motion;
/// all of it where `here` does not project. A perspective camera's pixel looks along its ray
/// from the centre of projection; an orthographic one's along the camera's axis, from its
/// place on the near plane; an equirectangular one's from the camera's origin along the
/// direction of its longitude and latitude at the pixel's centre, its ray starting at the near
/// plane's distance; a fisheye one's the same along its direction (Camera::Fisheye). Rows run
/// in parallel.
Image camera_vectors(const Camera& here, const Camera* previous, const Camera* next, const Image& depth, DepthKind kind);

/// The Vector pass of a frame seen by `camera` as the image's motion, in place: Blender 3.4
/// writes a fisheye camera's with its x components (X and Z) negated. Cycles renders a fisheye
/// pixel along fisheye_to_direction's direction, but places a point for the motion pass with
/// direction_to_fisheye, whose image is that one mirrored left to right (checked against the
/// cameras on renders of both fisheyes: docs/temporal.md). Other cameras' pass is left as is.
void cycles_vector_motion(Image& vector, const std::optional<Camera>& camera);

}  // namespace lf
