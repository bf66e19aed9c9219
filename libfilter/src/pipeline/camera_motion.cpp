#include "pipeline/camera_motion.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>
#include <optional>
#include <utility>

namespace lf {
namespace {

using Matrix = std::array<double, 16>;  // row-major

// m x (v, 1), the point's first three coordinates and its w.
void transform(const Matrix& m, const double v[3], double out[4]) {
    for (int r = 0; r < 4; ++r) out[r] = m[4 * r] * v[0] + m[4 * r + 1] * v[1] + m[4 * r + 2] * v[2] + m[4 * r + 3];
}

// The inverse of m by Gauss-Jordan elimination with partial pivoting; false if singular.
bool invert(const Matrix& a, Matrix& inv) {
    double m[4][8];
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m[r][c] = a[4 * r + c], m[r][4 + c] = r == c ? 1.0 : 0.0;
    for (int col = 0; col < 4; ++col) {
        int pivot = col;
        for (int r = col + 1; r < 4; ++r)
            if (std::abs(m[r][col]) > std::abs(m[pivot][col])) pivot = r;
        if (std::abs(m[pivot][col]) < 1e-12) return false;
        std::swap(m[pivot], m[col]);
        const double s = 1.0 / m[col][col];
        for (double& v : m[col]) v *= s;
        for (int r = 0; r < 4; ++r) {
            if (r == col) continue;
            const double f = m[r][col];
            for (int c = 0; c < 8; ++c) m[r][c] -= f * m[col][c];
        }
    }
    for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) inv[4 * r + c] = m[r][4 + c];
    return true;
}

// A camera that sees world points: world to camera, and the projection or the panorama.
struct Viewer {
    Matrix to_camera, projection;
    std::optional<Camera::Equirectangular> panorama;
    std::optional<Camera::Fisheye> fisheye;
    bool ok = false;
};
Viewer viewer_of(const Camera* c) {
    Viewer v;
    if (c && c->projects() && invert(c->world, v.to_camera)) {
        v.projection = c->projection, v.ok = true;
        if (c->equirectangular_panorama()) v.panorama = c->equirectangular;
        else if (c->fisheye_panorama()) v.fisheye = c->fisheye;
    }
    return v;
}

// The camera-space direction the pixel at (u, v) of fisheye f sees (u from the left, v from
// the bottom, as fractions of the image); false outside its field of view.
bool fisheye_direction(const Camera::Fisheye& f, double u, double v, double out[3]) {
    const double a = f.equisolid ? (u - 0.5) * f.sensor_width : 2.0 * u - 1.0,
                 b = f.equisolid ? (v - 0.5) * f.sensor_height : 2.0 * v - 1.0, r = std::hypot(a, b);
    double theta;
    if (f.equisolid) {
        if (r > 2.0 * f.lens) return false;
        theta = 2.0 * std::asin(r / (2.0 * f.lens));
    } else {
        if (r > 1.0) return false;
        theta = r * f.fov * 0.5;
    }
    if (theta > f.fov * 0.5) return false;
    const double s = r > 0.0 ? std::sin(theta) / r : 0.0;
    out[0] = a * s, out[1] = b * s, out[2] = -std::cos(theta);
    return true;
}

// Where camera-space point c lands in the image of fisheye f, as fractions of its width (u,
// from the left) and height (v, from the bottom); false at the camera's origin.
bool fisheye_position(const Camera::Fisheye& f, const double c[3], double& u, double& v) {
    const double across = std::hypot(c[0], c[1]);
    if (!(across > 0.0 || c[2] != 0.0)) return false;
    const double theta = std::atan2(across, -c[2]);
    const double r = f.equisolid ? 2.0 * f.lens * std::sin(theta * 0.5) : theta / (f.fov * 0.5);
    const double a = across > 0.0 ? r * c[0] / across : 0.0, b = across > 0.0 ? r * c[1] / across : 0.0;
    u = f.equisolid ? a / f.sensor_width + 0.5 : 0.5 * (a + 1.0);
    v = f.equisolid ? b / f.sensor_height + 0.5 : 0.5 * (b + 1.0);
    return true;
}

// The camera-space direction of longitude `lon` and latitude `lat` (Camera::Equirectangular).
void equirectangular_direction(double lon, double lat, double out[3]) {
    out[0] = std::sin(lon) * std::cos(lat), out[1] = std::sin(lat), out[2] = -std::cos(lon) * std::cos(lat);
}

// Where camera-space point c lands in the image of panorama e, as a fraction of its width
// (u, from the left) and height (v, from the bottom); false at the camera's origin.
bool equirectangular_position(const Camera::Equirectangular& e, const double c[3], double& u, double& v) {
    const double across = std::sqrt(c[0] * c[0] + c[2] * c[2]);
    if (!(across > 0.0 || c[1] != 0.0)) return false;
    u = (std::atan2(c[0], -c[2]) - e.longitude_min) / (e.longitude_max - e.longitude_min);
    v = (std::atan2(c[1], across) - e.latitude_min) / (e.latitude_max - e.latitude_min);
    return true;
}

// Where world point p lands in pixels (x right, rows down, pixel centres at integers) of a
// W x H image seen by v; false behind the camera, or so far outside the image that the
// motion would not fit a float (reprojection rejects a motion that long anyway).
bool project(const Viewer& v, const double p[3], int W, int H, double& x, double& row) {
    double c[4];
    transform(v.to_camera, p, c);
    if (v.panorama || v.fisheye) {
        double u, up;
        if (v.panorama ? !equirectangular_position(*v.panorama, c, u, up) : !fisheye_position(*v.fisheye, c, u, up))
            return false;
        x = u * W - 0.5, row = (1.0 - up) * H - 0.5;
    } else {
        double clip[4];
        transform(v.projection, c, clip);
        if (!(clip[3] > 1e-9)) return false;
        x = (clip[0] / clip[3] + 1.0) * 0.5 * W - 0.5;
        row = (1.0 - clip[1] / clip[3]) * 0.5 * H - 0.5;
    }
    constexpr double kFar = 1e7;
    return std::abs(x) < kFar && std::abs(row) < kFar;
}

}  // namespace

bool Camera::perspective() const {
    return !panoramic && projection[12] == 0.0 && projection[13] == 0.0 && projection[14] == -1.0 &&
           projection[15] == 0.0 && projection[0] != 0.0 && projection[5] != 0.0;
}

bool Camera::orthographic() const {
    return !panoramic && projection[12] == 0.0 && projection[13] == 0.0 && projection[14] == 0.0 &&
           projection[15] == 1.0 && projection[0] != 0.0 && projection[5] != 0.0 && projection[10] != 0.0;
}

bool Camera::fisheye_panorama() const {
    const Fisheye* f = fisheye ? &*fisheye : nullptr;
    return panoramic && !equirectangular && f && f->fov > 0.0 && std::isfinite(f->fov) &&
           (!f->equisolid || (f->lens > 0.0 && f->sensor_width > 0.0 && f->sensor_height > 0.0)) &&
           projection[14] == -1.0 && projection[10] != 1.0;  // the near plane from the matrix
}

bool Camera::equirectangular_panorama() const {
    const Equirectangular* e = equirectangular ? &*equirectangular : nullptr;
    return panoramic && e && e->longitude_max > e->longitude_min && e->latitude_max > e->latitude_min &&
           projection[14] == -1.0 && projection[10] != 1.0;  // the near plane from the matrix
}

namespace {

// The near clip plane's distance: OpenGL's perspective P22 = (f + n) / (n - f), P23 = 2 f n /
// (n - f); orthographic P22 = -2 / (f - n), P23 = -(f + n) / (f - n). Blender gives a panoramic
// camera a perspective matrix with its clip planes.
double near_plane(const Camera& c) {
    const std::array<double, 16>& P = c.projection;
    return c.orthographic() ? (P[11] + 1.0) / P[10] : P[11] / (P[10] - 1.0);
}

// How a camera sees, found once per image.
enum class Projection { Perspective, Orthographic, Equirectangular, Fisheye };
Projection projection_of(const Camera& c) {
    return c.equirectangular_panorama() ? Projection::Equirectangular
           : c.fisheye_panorama()       ? Projection::Fisheye
           : c.orthographic()           ? Projection::Orthographic
                                        : Projection::Perspective;
}

// The camera-space point of pixel (x, row)'s surface at depth d (what `kind` measures), through
// c, which sees by `projection`.
// Perspective: along the ray through the pixel's centre (ndc = P00 xc / -zc - P02 at z = -1),
// which starts on the near plane. Orthographic: from the pixel's point on the near plane
// (ndc = P00 xc + P03) along the camera's axis. Equirectangular: along the direction of the
// pixel's centre, from the near plane's distance (Denoising Depth) or the origin (Z); a
// fisheye likewise along its pixel's direction, false where the pixel sees nothing.
bool surface_point(const Camera& c, Projection projection, int x, int row, int W, int H, double d, DepthKind kind,
                   double near, double out[3]) {
    const std::array<double, 16>& P = c.projection;
    const double nx = (x + 0.5) / W * 2.0 - 1.0, ny = 1.0 - (row + 0.5) / H * 2.0;
    if (projection == Projection::Equirectangular || projection == Projection::Fisheye) {
        const double u = (x + 0.5) / W, v = 1.0 - (row + 0.5) / H;
        if (projection == Projection::Fisheye) {
            if (!fisheye_direction(*c.fisheye, u, v, out)) return false;
        } else {
            const Camera::Equirectangular& e = *c.equirectangular;
            equirectangular_direction(e.longitude_min + u * (e.longitude_max - e.longitude_min),
                                      e.latitude_min + v * (e.latitude_max - e.latitude_min), out);
        }
        const double t = kind == DepthKind::RayFromNearPlane ? near + d : d;
        for (int k = 0; k < 3; ++k) out[k] *= t;
        return true;
    }
    if (projection == Projection::Orthographic) {
        out[0] = (nx - P[3]) / P[0], out[1] = (ny - P[7]) / P[5];
        out[2] = -(kind == DepthKind::RayFromNearPlane ? near + d : d);
        return true;
    }
    const double ray[2] = {(nx + P[2]) / P[0], (ny + P[6]) / P[5]};
    // The point at z = -scale: the ray starts at z = -near, and runs d further.
    const double len = std::sqrt(ray[0] * ray[0] + ray[1] * ray[1] + 1.0);
    const double scale = kind == DepthKind::RayFromNearPlane ? near + d / len : d;
    out[0] = ray[0] * scale, out[1] = ray[1] * scale, out[2] = -scale;
    return true;
}

}  // namespace

Image camera_vectors(const Camera& here, const Camera* previous, const Camera* next, const Image& depth, DepthKind kind) {
    const int W = depth.width, H = depth.height;
    const float nan = std::numeric_limits<float>::quiet_NaN();
    Image out(W, H, 4, nan);
    if (!here.projects()) return out;
    const Viewer before = viewer_of(previous), after = viewer_of(next);
    const double near = near_plane(here);
    const Projection projection = projection_of(here);
    tbb::parallel_for(0, H, [&](int row) {
        for (int x = 0; x < W; ++x) {
            const size_t i = size_t(row) * W + x;
            const double d = depth.plane(0)[i];
            if (!(d > 0.0) || !std::isfinite(d)) continue;
            double cam[3];
            if (!surface_point(here, projection, x, row, W, H, d, kind, near, cam)) continue;
            double world[4];
            transform(here.world, cam, world);
            double px, prow;
            if (before.ok && project(before, world, W, H, px, prow)) {  // (X, Y): there minus here, y up
                out.plane(0)[i] = float(px - x);
                out.plane(1)[i] = float(row - prow);
            }
            if (after.ok && project(after, world, W, H, px, prow)) {  // (Z, W): here minus there, y up
                out.plane(2)[i] = float(x - px);
                out.plane(3)[i] = float(prow - row);
            }
        }
    });
    return out;
}

void cycles_vector_motion(Image& vector, const std::optional<Camera>& camera) {
    if (!camera || !camera->fisheye_panorama() || vector.channels < 4) return;
    for (int c : {0, 2}) {
        float* v = vector.plane(c);
        for (size_t i = 0; i < vector.pixels(); ++i) v[i] = -v[i];
    }
}

}  // namespace lf
