// Denoising one view layer of a Cycles render: the stages between the decoded passes and the
// denoised image. No I/O here (view_layer_loader.h reads the passes).
//
//   guides     the Denoising Albedo, Normal and Depth, sanitised, into shared guide planes
//   repair     NaN/Inf repaired where the decoder's scan found them; each pass's peak kept
//   plan check the light passes must add up to Combined, else the albedo plan
//   terms      which terms carry signal, which to filter and which to keep as they are
//   stack      each term's demodulated illumination, fireflies suppressed, noise measured
//   window     with neighbour frames: their stacks reprojected and averaged in (online: the
//              previous frame's history), noise measured anew
//   filter     the filter on the whole stack at once (filters/run_filter.h)
//   recombine  colour x filtered illumination, summed over the terms
//   light      the low frequencies of what the filters took (input - output) go back
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "cycles/plan.h"
#include "filters/settings.h"
#include "pipeline/fireflies.h"
#include "pipeline/light_return.h"
#include "pipeline/temporal_frame.h"
#include "pipeline/view_layer_loader.h"

namespace lf {

/// Relative error above which light passes are taken not to add up to Combined (half-float
/// passes reproduce it to ~1e-3, float ones to ~1e-7).
constexpr double kRecombinationTolerance = 5e-3;

/// A term adding at most this fraction of the mean of Combined at any pixel is left as is:
/// its noise cannot be seen.
constexpr double kNegligibleTerm = 1e-4;

/// What became of one light term.
struct TermResult {
    Term term;
    std::string name;      // the pass as the file spells it
    bool filtered = false;
    int levels = 0;        // a-trous levels run on it (atrous, auto)
    std::string note;      // why it was skipped, left as is, or filtered the way it was
    double noise = -1.0;   // relative noise measured before filtering
    bool own_estimates = false;  // with halves: its noise and variance estimated from the render itself
    FireflyStats fireflies;
    Image estimate;        // filtered illumination (kept when asked for)
    Image radius;          // regression with halves: the window chosen at each pixel (kept with the estimate)
};

struct ViewLayerResult {
    ViewLayerPasses passes;
    Plan plan;
    double recombination_error = -1.0;   // of the noisy light passes against Combined
    Image noisy;                          // the source RGBA (Combined, or Noisy Image)
    Image denoised;                       // RGB
    std::vector<TermResult> terms;
    std::vector<std::string> passes_used;
    long long nonfinite_repaired = 0;
    LightReturn light;                    // the light returned at large scales (return_light)
    float sigma_albedo = 0.0f;            // the albedo bandwidth used (0: the term was off)
    bool diffuse_without_albedo = false;  // the diffuse light passes were filtered without it
    /// Where the filter's luminance variance came from: "halves" (measured per pixel from two
    /// half renders), "estimated" (the atrous family and regression: from each pixel's
    /// neighbourhood), or "" (the bilateral family without halves: one noise figure per term).
    std::string variance;
    WindowReport window;                  // a window of frames (process_view_layer's `window`)
    std::shared_ptr<const TemporalFrame> history;  // online: what the next frame averages with
    double load_ms = 0.0, filter_ms = 0.0;
    /// filter_ms by stage, in order: prepare (guides, repair, recombination check, terms),
    /// stack (illumination, fireflies, noise), window (with neighbour frames), filter,
    /// recombine, light.
    std::vector<std::pair<std::string, double>> stage_ms;
};

/// The stages above, on a loaded view layer (consumed). `keep_estimates` keeps each term's
/// filtered illumination. With `window` (its frames made by temporal_frame, with the same
/// settings), each term's illumination is averaged over this frame's and its neighbours'
/// samples, reprojected through the Vector passes, before the filter; the filter is sized to
/// the noise left, and the light stage keeps the window's light. Without a Vector pass, or
/// where a neighbour's terms differ, the frame is denoised alone (res.window.warnings say
/// why). Online (window->history > 0), frames[-1] is the previous frame's history, and
/// res.history is this frame's, for the next.
ViewLayerResult process_view_layer(LoadedViewLayer loaded, const FilterSettings& s, bool keep_estimates,
                                   const ProgressSink& progress = {}, const FrameWindow* window = nullptr);

/// What this frame lends its neighbours' windows: the stages up to the stack, on a view layer
/// loaded with its Vector pass (consumed).
TemporalFrame temporal_frame(LoadedViewLayer loaded, const FilterSettings& s);

/// load_view_layer, then process_view_layer.
ViewLayerResult denoise_view_layer(const ExrFile& file, const ViewLayerPasses& layer, const FilterSettings& s,
                                   bool keep_estimates, const ProgressSink& progress = {},
                                   const FrameWindow* window = nullptr);

}  // namespace lf
