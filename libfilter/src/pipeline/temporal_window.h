// The offline window of frames (issue 20's "window"): this frame's planes and its neighbours'
// reprojected ones (reprojection.h), averaged per pixel over the samples each pixel has. A
// pixel whose history was rejected (a disocclusion, another surface) keeps its own value
// alone, so nothing of another surface is left on it (no ghost).
#pragma once

#include <vector>

#include "core/image.h"
#include "pipeline/reprojection.h"

namespace lf {

struct WindowMean {
    Image planes;                        // per pixel, the sum over its samples until finish_window, then their mean
    std::vector<unsigned char> samples;  // per pixel, how many frames it holds (1: its own only)
};

/// This frame's light as a neighbour's sample is tested against it: per term (RGB triple k of a
/// stack), the mean and standard deviation of its luminance over each pixel's (2r+1)^2
/// neighbourhood, and what of that spread is noise.
struct LightBounds {
    std::vector<Buffer> mean, sd;
    /// Per term, the share of the variance that a plane fitted over the neighbourhood leaves
    /// (1 where it has none): the part of the spread that is not the light's gradient.
    std::vector<Buffer> off_plane;
    /// Per term, the median pixel's spread off the plane over its mean: the term's typical
    /// relative noise (every third pixel, where the mean is above 1e-6).
    std::vector<float> typical_noise;
    int radius = 0;
    int terms() const { return int(mean.size()); }
};
/// `noise` false leaves off_plane and typical_noise empty (a whole-pixel test needs neither).
LightBounds light_bounds(const Image& stack, int radius, bool noise = true);

/// The spread a term-by-term test takes for noise is at most this many times the term's
/// typical relative noise, times the light: more is the light's structure (an edge).
constexpr double kTypicalNoiseCap = 3.0;

/// Rejects (clears `valid`) the pixels of a reprojected neighbour whose light differs from
/// this frame's: where, for a term of its first bounds.terms() triples, the mean luminance of
/// its kept samples around the pixel (the bounds' neighbourhood) is more than `gamma`
/// standard deviations of a difference of two such means (each side's own spread) from this
/// frame's local mean. The
/// surface is the same (its guides agreed) but its light changed: a shadow or a highlight
/// moved (after Salvi 2016, "An Excursion in Temporal Supersampling", variance clipping).
/// Means, not single samples, are tested: at a few samples per pixel the light is skewed (a
/// few bright samples), and a test of each sample would reject the bright ones and darken
/// the window. Returns how many it rejected.
long long reject_changed_light(Reprojected& r, const LightBounds& bounds, float gamma);

/// The same test term by term, rejecting nothing: per term k, 1 at the pixels where its
/// light changed. A window leaves out of a term only the samples whose light of that term
/// changed: a shadow that moved changes the direct light, and the indirect light there may
/// still be the same. With `noise`, each side's spread is taken for its noise only: less the
/// light's gradient over the neighbourhood (LightBounds::off_plane, the neighbour's by this
/// frame's share), and at most kTypicalNoiseCap times the term's typical relative noise times
/// each side's light. A light that moved across the pixel (a shadow's edge) changes the mean
/// by its step or gradient times the motion, which a spread holding that edge lets through;
/// a clean term's shadows are where this matters. A test that rejects whole pixels
/// (reject_changed_light) keeps the whole spread: there a clean term's tighter test would
/// take the noisy terms' samples with it.
using TermMasks = std::vector<std::vector<unsigned char>>;
TermMasks changed_light(const Reprojected& r, const LightBounds& bounds, float gamma, bool noise);

/// How many pixels are set in `changed` and kept in `valid`.
long long changed_where_kept(const std::vector<unsigned char>& changed, const std::vector<unsigned char>& valid);

/// A window holding this frame's planes alone (consumed): one sample per pixel.
WindowMean begin_window(Image here);

/// Adds a neighbour's reprojected planes (this frame's size and channel count) where they are
/// valid and every channel is finite. Neighbours are added one at a time, so that a window
/// holds one reprojected neighbour at once, not all of them.
void add_to_window(WindowMean& w, const Reprojected& neighbour);

/// Which of pixels [b, e) of a neighbour's reprojected planes count: `valid` (kept) there, and
/// every channel of `planes` finite.
std::vector<unsigned char> counted(const std::vector<unsigned char>& valid, const Image& planes, size_t b, size_t e);

/// Adds a neighbour's reprojected planes into `sum` (their size and channel count) where they
/// are valid and every channel is finite, and counts them in `count`.
/// With `changed` (changed_light's, for the first changed.size() triples), triple k counts
/// only where its light did not change, and is counted per pixel in (*term_counts)[k] (as
/// many masks as `changed`).
void add_to_sum(Image& sum, std::vector<unsigned char>& count, const Reprojected& neighbour,
                const TermMasks* changed = nullptr, TermMasks* term_counts = nullptr);
/// A window's neighbours summed in: per pixel the sum of each plane (the stack's triples
/// first), how many neighbours it holds, and per stack term how many of them its light holds.
struct WindowSum {
    Image planes;
    std::vector<unsigned char> count;
    TermMasks term_count;
    bool empty() const { return count.empty(); }
};

/// What a window makes of one neighbour.
struct NeighbourSummed {
    ReprojectionCounts counts;
    std::vector<long long> light_changed;  // per stack term, the kept pixels whose light of it changed
};

/// This frame's colour passes (as a neighbour lends them after its stack, in the same order)
/// where its pixels are edges, and what tells there whether a neighbour's colours cover a
/// pixel as this frame's samples do. An edge pixel is part covered by the surfaces either side,
/// by as many of its samples as hit each, and Cycles averages its colour passes over all of
/// them. Where the edge moved between the frames, a neighbour's colours at the point
/// reprojected mix the surfaces in other proportions; times the window's illumination (colour
/// over colour, the same at every coverage) they would brighten or darken the pixel, a dark
/// pixel beside a lit one most. Two kinds of edge:
///  - a silhouette against the background (GuideBounds::silhouette): its colour is its
///    coverage times the surface's colour, and its normal's length is its coverage (a miss
///    adds 0 to both). A neighbour covers it by the ratio of their colours times this frame's
///    coverage; where all this frame's samples missed, by its colour over the greatest of
///    the neighbourhood's (`hi`);
///  - an edge between two surfaces' colours, where the least of the neighbourhood's colours
///    (`lo`) is below kColourEdge of the greatest: a pixel's colour lies between them at its
///    coverage of the brighter surface, a neighbour's at its own.
/// A colour here is the sum of a pixel's colour passes' channels (each at least 0). Where the
/// coverage a neighbour's colours imply differs from this frame's by more than the samples'
/// noise, its colours do not count; its illumination is summed as everywhere.
struct EdgeColours {
    std::vector<const float*> here;  // per channel, in the order lent: this frame's own planes, not a copy
    const std::vector<unsigned char>* silhouette;
    const Image& normal;  // this frame's (sanitised) normals: their length is the coverage
    int samples = 0;      // per pixel; 0: unknown, and every neighbour's colour counts
    Buffer colour;        // per pixel, this frame's colour
    Buffer lo, hi;        // per pixel, the least and greatest colour over its 3x3 neighbourhood
};
/// A neighbour's coverage of an edge pixel differs from this frame's by more than this many
/// standard deviations of the difference of two coverages of `samples` samples each
/// (binomial), and half a sample: the edge moved.
constexpr double kCoverageGamma = 1.5;
/// A neighbourhood whose least colour is at least this share of its greatest is one surface's
/// (or a texture's), not an edge between two.
constexpr double kColourEdge = 0.9;

/// This frame's colour passes `here` (W x H planes) as EdgeColours reads them, with the
/// bounds of their colour over each pixel's 3x3 neighbourhood; rows in parallel.
EdgeColours edge_colours(std::vector<const float*> here, const std::vector<unsigned char>* silhouette,
                         const Image& normal, int samples, int W, int H);

/// Online, where a history's pixel is fetched whole: rejects (clears `valid`) the edge pixels
/// of `r` whose colour passes (its planes from `colour0` on, in the order of ec.here) imply
/// another coverage than this frame's (EdgeColours). Returns how many it rejected.
long long reject_other_coverage(Reprojected& r, const EdgeColours& ec, int colour0);

/// One neighbour of a window, as reproject() (`there` and the rest, as it takes them),
/// changed_light() with its noise (`light`, `gamma`) and add_to_sum() with its masks would
/// make of it in turn (an empty sum as a sum of zeros), with the same sums and counts, in one
/// pass that keeps no plane of the neighbour: bands of rows, each row fetched, tested against
/// this frame's light over its neighbourhood of rows and summed in while those rows are at
/// hand (reproject_rows). A window's neighbours are summed in one by one.
/// With `edges`, a neighbour's colours on an edge count only where they imply this frame's
/// coverage (EdgeColours); the count of what the colours take is `count`.
/// With `hits`, the last of `there`'s images is the neighbour's hits (TemporalFrame::hits),
/// fetched as the stack is, and not summed: where a pixel's taps mix hits and misses (a
/// silhouette against the background), the stack's illumination fetched there is divided by
/// the hits' weight, so that it is the mean of the surface's taps. A miss's illumination is 0
/// (its colour is), and the surface's is the same at every coverage.
NeighbourSummed sum_neighbour(WindowSum& sum, const std::vector<const Image*>& there,
                              const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                              const GuideBounds& here_bounds, const Guides& there_guides,
                              const ReprojectionTests& tests, const std::vector<Resample>& resample,
                              const LightBounds& light, float gamma,
                              const EdgeColours* edges = nullptr, bool hits = false);

/// Divides each pixel's sum by its samples: every sample weighs 1.
void finish_window(WindowMean& w);

/// begin_window, add_to_window for each neighbour, finish_window.
WindowMean window_mean(const Image& here, const std::vector<const Reprojected*>& neighbours);

}  // namespace lf
