// First-order regression filter: each pixel's illumination is the value at that pixel of a
// linear model of the illumination on the guide features (albedo, normal, log depth), fitted
// by weighted least squares over the pixel's (2r+1)^2 window (Bitterli et al. 2016,
// "Nonlinearly Weighted First-order Regression for Denoising Monte Carlo Renderings";
// Bauszat et al. 2011, "Guided Image Filtering for Interactive High-quality Global
// Illumination"; Koskela et al. 2019, "Blockwise Multi-Order Feature Regression for
// Real-Time Path-Tracing Reconstruction").
//
// A sample's weight depends on that sample alone, never on the pixel whose window it is in,
// so every moment of the fit is a box sum: running column sums down the rows and a sliding
// sum along each row, O(1) per pixel and moment whatever the radius. Where the features vary
// the model follows them (an edge between two surfaces is two levels of one feature, and is
// kept); what they do not see, a shadow's edge or a volume's, is averaged over the window
// (run_filter gives a volume's light to auto's a-trous instead).
#pragma once

#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "filters/parameters.h"
#include "pipeline/features.h"

namespace lf {

struct RegressionParams {
    static constexpr FilterKind kKind = FilterKind::Regression;
    int radius = int(param_default(ParamId::Radius, kKind));  // the widest window's half width
};

/// The window a term of relative noise `noise` is fitted over: 0 (left as is) below
/// auto's kNoiseFreeLevel; else the half width whose (2r+1)^2 samples bring the noise of a
/// mean down to that level, sigma / sqrt(n) = kNoiseFreeLevel, at most `max_radius`.
int regression_radius(double noise, int max_radius);

/// A log-depth difference of 1 / kRegressionDepthScale is one unit of the depth feature, as a
/// normal or albedo difference of its bandwidth is one unit of those (features.h).
constexpr float kRegressionDepthScale = 10.0f;
/// The ridge on the slopes, in squared feature units times the window's weight: a feature that
/// varies less than this over a window is not fitted there (a flat surface's constant normal
/// would make the system singular).
constexpr double kRegressionRidge = 1e-3;

/// One term of the stack as regression() takes it.
struct RegressionTerm {
    int radius = 0;      // the widest window's half width (regression_radius); 0: passes through
    const unsigned char* mask = nullptr;  // where it is filtered and sampled, or null: everywhere
    const float* variance = nullptr;      // its luminance variance per pixel (half_variance), or null
    /// The luminance of the halves' difference / 2, demodulated as the term is
    /// (half_difference_luminance), or null: one render, and one window.
    const float* half_difference = nullptr;
};

/// What regression() chose for a term: its candidate radii, and the share of its filtered
/// pixels that took each.
struct RegressionChoice {
    std::vector<int> radii;
    std::vector<double> share;
    Buffer radius;  // with two candidates: each pixel's radius (0 outside the term's mask); else empty
};

/// The candidate windows of a term whose widest is `radius`: radius and radius / 2 (one where
/// radius is 1). More, narrower candidates let the choice's own noise pick narrow windows
/// where the wide one was right (docs/halves.md).
std::vector<int> regression_candidates(int radius);

/// Filters each term k of `stack` (planes 3k..3k+2). The model is fitted on the planes of
/// `features` (term k leaves its albedo planes out where features.term_without_albedo(k)) and
/// `log_depth` (may be empty; misses, kMissLogDepth, count as depth 1). With one render, over
/// the window of terms[k].radius. With two halves (terms[k].half_difference), over each
/// candidate window (regression_candidates), and each pixel keeps the candidate whose fit of
/// one half is closest to the other half around it (cross-validation, Bitterli et al. 2016):
/// a wide window where the model holds, a narrow one where it misses what the features do
/// not see (a shadow's edge).
/// Sample j's weight is mask_k(j) / (1 + v_k(j) / median v_k), v_k the term's luminance
/// variance per pixel: measured where given (two halves), else its variance over the 3x3
/// neighbourhood. A noisy sample (a firefly's neighbourhood) weighs little; the mean noise
/// sets no scale, so an image and its exposure-scaled copy filter alike. Outside its mask a
/// term's values pass through. The output is clamped at 0. Bands of rows run in parallel,
/// each pixel's sums in a fixed order: the result does not depend on the thread count.
std::vector<RegressionChoice> regression(const Image& stack, const FeatureStack& features, const Buffer& log_depth,
                                         const std::vector<RegressionTerm>& terms, Image& dst,
                                         const ProgressSink& progress = {});

}  // namespace lf
