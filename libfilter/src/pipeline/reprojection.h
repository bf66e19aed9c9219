// Reprojection: a neighbour frame's planes fetched at where this frame's pixels were (or will
// be) in it, through Cycles' Vector pass, so that samples rendered for another frame count for
// this one (Schied et al. 2017, "Spatiotemporal Variance-Guided Filtering"; the lecture's
// "Reprojection"). A render is offline, so the next frame serves as well as the previous.
//
// Cycles' Vector pass (motion blur off; Blender writes none with it on), as Blender 3.4.1
// writes it, checked on a render of an object moving right and up (docs/temporal.md): per
// pixel, in pixels, with y up (the file's rows count down):
//   (X, Y) = where the surface point was in the previous frame, minus where it is now;
//   (Z, W) = where it is now, minus where it will be in the next frame.
// So pixel (x, row) was at (x + X, row - Y) in the previous frame, and will be at
// (x - Z, row + W) in the next.
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "core/image.h"
#include "pipeline/guides.h"

namespace lf {

enum class Towards { Previous, Next };

/// Where the point at (x, row) of a frame lies in its neighbour frame, from the frame's Vector
/// pass values v = (X, Y, Z, W) there (pixel centres at integer coordinates).
inline void position_in(Towards t, const float v[4], float x, float row, float& nx, float& ny) {
    if (t == Towards::Previous) nx = x + v[0], ny = row - v[1];
    else nx = x - v[2], ny = row + v[3];
}

/// When a neighbour's sample is the same surface as this pixel's (disocclusions and objects
/// crossing fail): its guides, fetched at the reprojected position, against this pixel's.
struct ReprojectionTests {
    float normal_cos = 0.9f;     // the normals' cosine at least this (about 25 degrees)
    float depth_relative = 0.05f;  // depths within this fraction of this pixel's
    float albedo = 0.1f;         // every albedo channel within this
    float normal = 0.1f;         // or every normal channel within this of this pixel's neighbourhood
    /// Each guide is tested against the range of this frame's guides over the pixel's
    /// (2r+1)^2 neighbourhood, widened by the tolerances above (guide_bounds): a pixel on an
    /// edge mixes the surfaces either side in proportions that change with each frame's
    /// samples. 0 tests against the pixel's own value.
    int neighbourhood = 1;
    /// Where the neighbourhood is a silhouette against the background (GuideBounds::silhouette),
    /// a hit and a miss are the same part-covered surface.
    bool silhouettes = true;
    float max_motion = 4096.0f;  // pixels; a vector longer than this is not a motion
};

/// What reproject() kept and why it rejected the rest, in pixels.
struct ReprojectionCounts {
    long long kept = 0, nonfinite = 0, outside = 0, disagree = 0;
    long long rejected() const { return nonfinite + outside + disagree; }
};

/// Per pixel, the least and greatest value of each guide channel over a neighbourhood.
struct GuideBounds {
    Guides lo, hi;
    /// 1 where the neighbourhood holds both hits and misses (depth 0): a silhouette against
    /// the background. Its pixels are part covered, by as many of each frame's samples as hit,
    /// and Cycles averages the guides over all samples (a miss adds 0): from frame to frame
    /// one of them is a miss, a hit, or a hit of another depth and normal length, and each is
    /// the same surface.
    std::vector<unsigned char> silhouette;
};

/// The bounds of `g` over each pixel's (2 radius + 1)^2 neighbourhood (depth: over the hits
/// there; misses, depth 0, count only where nothing was hit). Rows run in parallel.
GuideBounds guide_bounds(const Guides& g, int radius);

/// A frame's Vector pass as a window follows it: on a silhouette against the background
/// (`silhouette`, GuideBounds::silhouette of a 3x3 neighbourhood: hits and misses in `depth`,
/// a sanitised depth guide, misses 0) each pixel takes the vector of the front-most hit of
/// its 3x3 neighbourhood (the least depth), as temporal anti-aliasing takes the closest
/// depth's velocity (Karis 2014, "High Quality Temporal Supersampling"). Cycles writes a
/// pixel's vector over the samples that hit: a pixel none of whose samples hit holds the
/// background's, 0, though the edge beside it moves with its surface and covers part of it in
/// the other frames. Elsewhere, and without a depth, the pass as it is. Rows in parallel.
Image silhouette_vectors(const Image& vector, const Image& depth, const std::vector<unsigned char>& silhouette);

struct Reprojected {
    Image planes;                      // the neighbour's planes at this frame's pixels; 0 where rejected
    std::vector<unsigned char> valid;  // 1 where kept
    ReprojectionCounts counts;
};

/// Fetches `there` (any number of planes of the neighbour frame, this frame's size) bilinearly
/// at the positions `vector` (this frame's Vector pass, 4 planes) gives towards that frame.
/// A sample is rejected, never read, where the vector is not finite or longer than
/// max_motion, where any of its four bilinear taps falls outside the image, or where the
/// neighbour's guides `there_guides` at the position disagree with `here` (tests: each guide
/// only where both frames have it, against this frame's bounds, ReprojectionTests; a miss,
/// depth 0, matches only a miss). Rows run in parallel; the result does not depend on the
/// thread count.
Reprojected reproject(const Image& there, const Image& vector, Towards towards, const Guides& here,
                      const Guides& there_guides, const ReprojectionTests& tests = {});

/// The same for a neighbour several frames away: `chain` holds the Vector passes of this
/// frame and of each frame between it and the neighbour, in the order a point passes them
/// (for the frame two before: this frame's, then the previous frame's). The point is moved by
/// each in turn: by this frame's at the pixel, by each later one's at the nearest pixel to
/// where the point is (a bilinear mix of vectors across an edge would be neither object's
/// motion). Each step's vector is tested as above, and each position must lie in the image.
Reprojected reproject(const Image& there, const std::vector<const Image*>& chain, Towards towards,
                      const Guides& here, const Guides& there_guides, const ReprojectionTests& tests = {});

/// How the planes are fetched at a reprojected position. The guides are tested bilinearly
/// either way.
enum class Resample {
    Bilinear,
    /// Catmull-Rom (4x4 taps), clamped to the range of its taps: for a history that
    /// is fetched again every frame, which a bilinear fetch blurs a little more each time,
    /// and for planes whose detail matters more than their noise (a window's colours).
    CatmullRom,
};

/// The same for the planes of several images of the neighbour at once (one fetch, their
/// planes in order in the result), with this frame's bounds computed once by the caller
/// (guide_bounds with tests.neighbourhood) for all its neighbours. `resample[k]` is how
/// image k is fetched (bilinear where not given).
Reprojected reproject(const std::vector<const Image*>& there, const std::vector<const Image*>& chain, Towards towards,
                      const Guides& here, const GuideBounds& here_bounds, const Guides& there_guides,
                      const ReprojectionTests& tests = {}, const std::vector<Resample>& resample = {});

/// Takes the rows of a reprojection as reproject_rows fetches them, for one band of rows.
class RowSink {
public:
    virtual ~RowSink() = default;
    /// Where row y's planes go: one pointer per plane fetched, each to W floats.
    virtual float* const* planes_of(int y) = 0;
    /// Row y has been fetched into planes_of(y); valid[x] is 1 where its sample was kept.
    virtual void fetched(int y, const unsigned char* valid) = 0;
    /// After the band's last row.
    virtual void finish() = 0;
};
/// The sink for the band of rows [y0, y1).
using RowSinks = std::function<std::unique_ptr<RowSink>(int y0, int y1)>;

/// reproject() with no plane of the result, for a caller that takes each row's neighbourhood
/// of rows as it comes and keeps only what it makes of them. Bands of `band` rows run in
/// parallel; each fetches, in order, its rows and the `halo` rows either side of them that
/// lie in the image, into a sink made for it. The rows are those reproject() fetches, and the
/// counts those of the bands' own rows: the same for any thread count.
ReprojectionCounts reproject_rows(const std::vector<const Image*>& there, const std::vector<const Image*>& chain,
                                  Towards towards, const Guides& here, const GuideBounds& here_bounds,
                                  const Guides& there_guides, const ReprojectionTests& tests,
                                  const std::vector<Resample>& resample, int band, int halo, const RowSinks& sinks);

/// Where this frame's pixels lie in a neighbour, and which of them its guides keep: the
/// first half of reproject(), before the fetch.
struct Positions {
    int width = 0, height = 0;
    Buffer x, y;                       // each pixel's position in the neighbour (where valid)
    std::vector<unsigned char> valid;  // 1 where kept
    ReprojectionCounts counts;
};

/// The positions and tests of reproject() (above) for a W x H frame, without the fetch.
Positions reproject_positions(int W, int H, const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                              const GuideBounds& here_bounds, const Guides& there_guides,
                              const ReprojectionTests& tests = {});

}  // namespace lf
