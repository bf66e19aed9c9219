// Denoising one view layer of a Cycles render: plan the decomposition, load only the channels
// it uses, filter each light term on the shared guides, and recombine.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "atrous.h"
#include "bilateral.h"
#include "exr_io.h"
#include "fireflies.h"
#include "passes.h"

namespace lf {

/// sigma_albedo of every filter, by default: chosen per light pass. The diffuse passes
/// (DiffDir, DiffInd) are illumination without the diffuse colour, which is what Denoising
/// Albedo holds on a diffuse surface: an albedo term there adds only the albedo's own noise
/// (and its defocus) to the weights, so it is off. The glossy and transmission passes carry
/// the reflected and refracted scene, which Denoising Albedo follows through the specular
/// bounce; Combined divided by the albedo keeps what the division misses: kAlbedoSigma.
/// (Off everywhere was better at 4 spp but 4.4x worse on glossy_glass at 64 spp; README.)
constexpr float kAlbedoByPass = -1.0f;
constexpr float kAlbedoSigma = 0.1f;
/// The bandwidth used: `set` if >= 0, else by the pass (diffuse_light: DiffDir or DiffInd).
float albedo_sigma(float set, bool diffuse_light);
bool is_diffuse_light(Pass p);

/// Every filter's parameters; `type` picks the filter: bilateral, separable, atrous, manifold
/// or auto.
struct FilterSettings {
    std::string type = "auto";
    /// bilateral, separable, and the filter inside manifold's layers
    BilateralParams bilateral = [] {
        BilateralParams b;
        b.sigmas.albedo = kAlbedoByPass;
        return b;
    }();
    /// atrous, and auto
    AtrousParams atrous = [] {
        AtrousParams a;
        a.sigma_albedo = kAlbedoByPass;
        return a;
    }();
    int manifold_layers = 2;    // 2 and 4 score about the same on the samples (bench); 2 costs less
    /// manifold: the per-pixel depth term inside its layers; 0 (off): the layers alone keep
    /// depths apart. Under depth of field a pixel's depth is a noisy mix over the lens, and a
    /// narrow term on it stops the filter at that noise: without it, relMSE at 4 spp is lower
    /// on all four samples (128 px, against 1024 spp): dof 8%, box 6%, glossy_glass 6%,
    /// textured 1%.
    float manifold_sigma_depth = 0.0f;
    float strength = 1.0f;      // auto: scales the measured noise the choice is made from
    FireflyParams fireflies;
};

/// The guide planes of a render, computed once and shared by all its light layers.
struct SharedGuides {
    FeatureStack full;            // albedo, normal, depth: bilateral, separable, manifold
    FeatureStack surface;         // albedo, normal (a-trous sigmas): atrous, noise estimation
    bool light_passes = false;    // the stacks hold light passes (the diffuse ones: kAlbedoByPass)
    Buffer log_depth; // atrous, manifold, noise estimation
    std::vector<unsigned char> flat;  // where the guides are flat: noise estimation
};
/// The guides' planes for the filter s names (light_passes is left to the caller).
SharedGuides make_shared_guides(const Guides& g, const FilterSettings& s, int width, int height);

struct TermResult {
    Term term;
    std::string name;      // the pass as the file spells it
    bool filtered = false;
    std::string note;      // why it was skipped, left as is, or filtered the way it was
    double noise = -1.0;   // relative noise measured before filtering
    FireflyStats fireflies;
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
    float sigma_albedo = 0.0f;            // the albedo bandwidth used (0: the term was off)
    bool diffuse_without_albedo = false;  // the diffuse light passes were filtered without it
    double load_ms = 0.0, filter_ms = 0.0;
    /// filter_ms by stage, in order: prepare (guides, repair, recombination check), stack
    /// (illumination, fireflies, noise), filter, recombine.
    std::vector<std::pair<std::string, double>> stage_ms;
};

/// Relative error above which light passes are taken not to add up to Combined (half-float
/// passes reproduce it to ~1e-3, float ones to ~1e-7).
constexpr double kRecombinationTolerance = 5e-3;

/// The passes of one layer that its plan uses, decoded: the I/O half of denoise_layer.
struct LoadedLayer {
    std::string path;
    int width = 0, height = 0;
    LayerPasses passes;
    Plan plan;
    PassImages px;
    /// Per pass, per channel: what the decoder's scan found (the denormals are flushed). A
    /// pass not here is scanned by process_layer; drop the entry of a pass that is changed.
    std::map<Pass, std::vector<ValueScan>> scans;
    std::vector<std::string> passes_used;
    double load_ms = 0.0;
};
LoadedLayer load_layer(const ExrFile& file, const LayerPasses& layer);
/// The filtering half: fireflies, the filter per light term, recombination. No I/O.
LayerResult process_layer(LoadedLayer loaded, const FilterSettings& s, bool keep_estimates,
                          const ProgressSink& progress = {});

/// Denoises one layer of `file` (load_layer, then process_layer). `keep_estimates` keeps each term's filtered illumination.
LayerResult denoise_layer(const ExrFile& file, const LayerPasses& layer, const FilterSettings& s,
                          bool keep_estimates, const ProgressSink& progress = {});

/// bilateral, separable, manifold: a layer's colour bandwidth is sigma_color times its relative
/// noise, and at least this much noise is assumed.
constexpr double kMinColorNoise = 0.01;

/// One light layer of a stack: its pass, and its relative noise (negative: not measured).
struct StackLayer {
    Pass light = Pass::None;
    double noise = -1.0;
    /// Where the layer is filtered (width x height, 0 or 1), or null: everywhere. atrous and
    /// auto skip the rest, and take no taps from it.
    const unsigned char* mask = nullptr;
};

/// Where a term reaches the image: its colour pass is not 0 (all channels 0 elsewhere). Empty
/// when that is everywhere, or the term has no colour pass to multiply by.
std::vector<unsigned char> term_mask(const Term& t, const PassImages& px);
struct StackResult {
    Image out;                          // the filtered stack (empty if nothing was filtered)
    std::vector<unsigned char> filtered;  // per layer: 0 where auto left it as is
    std::vector<std::string> notes;     // per layer: what was chosen and why
};
/// Runs the filter named in `s` on a stack of light layers (RGB triple k is layers[k]'s
/// illumination), all at once: each tap's weight (features, and the luminance of the layers'
/// sum) is computed once and applied to every layer. `auto` chooses per layer. The diffuse
/// light passes leave the albedo planes out of their weights (kAlbedoByPass).
StackResult run_filter(const FilterSettings& s, const std::vector<StackLayer>& layers, const Image& stack,
                       const SharedGuides& guides, const ProgressSink& progress = {});
/// The same, consuming `stack` (atrous and auto write their levels over it); `out` is then
/// the result whatever was filtered: the stack itself where auto left every layer as is.
StackResult run_filter(const FilterSettings& s, const std::vector<StackLayer>& layers, Image&& stack,
                       const SharedGuides& guides, const ProgressSink& progress = {});

/// The same on one layer. For `auto`, `choice` (if not null) receives what was chosen and
/// why; an empty result means "left as is"; `noise` as in StackLayer.
Image run_filter(const FilterSettings& s, Pass light, const Image& illumination, const SharedGuides& guides,
                 const ProgressSink& progress = {}, std::string* choice = nullptr, double noise = -1.0);

/// Replaces NaN/Inf values by the mean of their finite 3x3 neighbours (0 if none), and flushes
/// denormals to 0; returns how many non-finite values were replaced.
long long repair_nonfinite(Image& im);
/// Its two halves: the scan of each plane (flushing denormals), and the repair of the
/// `nonfinite` values the scan counted (nothing to do if 0).
std::vector<ValueScan> scan_planes(Image& im);
long long repair_scanned(Image& im, long long nonfinite);

/// A term adding at most this fraction of the mean of Combined at any pixel is left as is:
/// its noise cannot be seen (glossy_glass's TransDir peaks at 2e-6 against a mean of 0.46).
constexpr double kNegligibleTerm = 1e-4;

/// Loads the RGB(A) of `p` in `layer` as planes.
Image load_pass(const ExrFile& file, const LayerPasses& layer, Pass p, int channels);

}  // namespace lf
