// Denoising one view layer of a Cycles render: plan the decomposition, load only the channels
// it uses, filter each light term on the shared guides, and recombine.
#pragma once

#include <string>
#include <vector>

#include "bilateral.h"
#include "exr_io.h"
#include "passes.h"

namespace lf {

struct FilterSettings {
    std::string type = "bilateral";
    BilateralParams bilateral;
};

struct TermResult {
    Term term;
    std::string name;      // the pass as the file spells it
    bool filtered = false;
    std::string note;      // why it was skipped or left as is
    Image estimate;        // filtered illumination (kept when asked for)
};

struct LayerResult {
    LayerPasses passes;
    Plan plan;
    double recombination_error = -1.0;   // of the noisy light passes against Combined
    Image noisy;                          // the source RGBA (Combined, or Noisy Image)
    Image denoised;                       // RGB
    std::vector<TermResult> terms;
    std::vector<std::string> passes_used;
    long long nonfinite_repaired = 0;
    double load_ms = 0.0, filter_ms = 0.0;
};

/// Relative error above which light passes are taken not to add up to Combined (half-float
/// passes reproduce it to ~1e-3, float ones to ~1e-7).
constexpr double kRecombinationTolerance = 5e-3;

/// Denoises one layer of `file`. `keep_estimates` keeps each term's filtered illumination.
LayerResult denoise_layer(const ExrFile& file, const LayerPasses& layer, const FilterSettings& s,
                          bool keep_estimates, const ProgressSink& progress = {});

/// Runs the filter named in `s` on one illumination image with its features.
Image run_filter(const FilterSettings& s, const Image& illumination, const FeatureStack& guides,
                 const ProgressSink& progress = {});

/// Replaces NaN/Inf values by the mean of their finite 3x3 neighbours (0 if none); returns how
/// many values were replaced.
long long repair_nonfinite(Image& im);

/// Loads the RGB(A) of `p` in `layer` as planes.
Image load_pass(const ExrFile& file, const LayerPasses& layer, Pass p, int channels);

}  // namespace lf
