// The one table of filter parameters: name, type, default, range, the filters that take it,
// and its documentation. Everything else looks parameters up here: the C API (defaults,
// validation, the parameter listing), the filters' parameter structs (their defaults), the
// report, the CLI's options and help, the fuzzer and docs/api.md (generated from the CLI).
#pragma once

#include <cmath>
#include <cstddef>
#include <string_view>
#include <vector>

namespace lf {

/// The filter types, in the order the registry lists them.
enum class FilterKind { Auto, Bilateral, Separable, Atrous, Manifold, Regression };
constexpr int kFilterKinds = 6;

/// A set of filter kinds, one bit per kind.
using FilterMask = unsigned;
constexpr FilterMask bit(FilterKind k) { return 1u << unsigned(k); }
constexpr FilterMask kEveryFilter = (1u << kFilterKinds) - 1;
/// The cross-bilateral family: full, separable, and the filter inside manifold's slices.
constexpr FilterMask kBilateralFamily = bit(FilterKind::Bilateral) | bit(FilterKind::Separable) | bit(FilterKind::Manifold);
/// The a-trous family: atrous, and auto, which sizes a-trous to the noise.
constexpr FilterMask kAtrousFamily = bit(FilterKind::Atrous) | bit(FilterKind::Auto);
/// The filters over the albedo and normal planes of the a-trous sigmas that take a per-pixel
/// variance and each term's mask: the a-trous family and the regression filter.
constexpr FilterMask kSurfaceGuided = kAtrousFamily | bit(FilterKind::Regression);

struct FilterTypeSpec {
    FilterKind kind;
    const char* name;
    const char* doc;  // one line
};
inline constexpr FilterTypeSpec kFilterTypes[kFilterKinds] = {
    {FilterKind::Auto, "auto",
     "per light pass, measures the noise: a-trous with levels growing with the log of the noise (direct light, "
     "and a volume, one level less); a pass below 3% relative noise, clean nearly everywhere, gets one level"},
    {FilterKind::Bilateral, "bilateral",
     "full cross-bilateral filter (Eisemann and Durand 2004) on albedo, normal, depth and the "
     "luminance of the prefiltered illumination, its bandwidth scaled by the pass's noise"},
    {FilterKind::Separable, "separable",
     "the bilateral filter's weights as a horizontal then a vertical pass: an approximation, "
     "O(r) per pixel"},
    {FilterKind::Atrous, "atrous",
     "edge-avoiding a-trous wavelet (Dammertz et al. 2010) with SVGF's variance-guided "
     "luminance term (Schied et al. 2017)"},
    {FilterKind::Manifold, "manifold",
     "soft depth slices, each filtered by the separable filter and composited (Bauszat et al. "
     "2015): for depth of field"},
    {FilterKind::Regression, "regression",
     "per pixel, a first-order regression of the illumination on albedo, normal and depth (in units "
     "of sigma_albedo, sigma_normal) over a window sized to each pass's noise, samples weighted by "
     "their variance (as in NFOR, Bitterli et al. 2016); with two halves, the window (that or half "
     "as wide) chosen per pixel by how well a half's fit predicts the other half. A volume's light, "
     "which has no guides of its own, is filtered as auto filters it"},
};

enum class ParamType { Int, Float, String };

/// Which parameters the report lists under "params": those that change the result. How a run
/// is carried out (threads, buffers kept) or what it selects and keeps is not listed.
enum class ParamRole { Filter, Run };

/// Every parameter, one id each; the spec table below is indexed by it.
enum class ParamId {
    Threads, Passes, KeepBuffers, ViewLayer, Fireflies, FireflyK, LightRadius,
    Radius, SigmaSpatial, SigmaColor, Slices,
    Levels, SigmaLuminance, VarianceCap, Strength,
    SigmaAlbedo, SigmaNormal, SigmaDepth, Window, History,
};

/// One parameter as one filter family takes it. A name may have several specs, one per
/// family, where its default or meaning differs (sigma_depth); a filter takes at most one.
struct ParamSpec {
    ParamId id;
    const char* name;
    ParamType type;
    FilterMask filters;
    double default_value;  // Int and Float; a String defaults to ""
    double min, max;       // the accepted range, inclusive (Float: also finite)
    double special;        // one more accepted value outside the range (NaN: none)
    ParamRole role;
    const char* doc;
};

/// The albedo bandwidth's special value: chosen per light pass (filters/settings.h).
constexpr double kByPass = -1.0;
constexpr double kNone = NAN;
constexpr double kBig = 1e30;

inline constexpr ParamSpec kParams[] = {
    // How a run is carried out and what it keeps: every filter.
    {ParamId::Threads, "threads", ParamType::Int, kEveryFilter, 0, 0, 4096, kNone, ParamRole::Run,
     "worker threads; 0 uses every core. Results do not depend on it"},
    {ParamId::Passes, "passes", ParamType::Int, kEveryFilter, 0, 0, 1, kNone, ParamRole::Run,
     "1: also write each denoised light pass, as <layer>.Denoised <Pass>; and where regression chose its "
     "window per pixel from two halves, that radius, as <layer>.Denoised <Pass> Radius.X"},
    {ParamId::KeepBuffers, "keep_buffers", ParamType::Int, kEveryFilter, 0, 0, 1, kNone, ParamRole::Run,
     "1: keep the run's large buffers for the next run (a frame sequence, whose first run faults its "
     "memory in); 0 gives them back after it. The report's buffers_kept_bytes says how much is kept"},
    {ParamId::ViewLayer, "view_layer", ParamType::String, kEveryFilter, 0, 0, 0, kNone, ParamRole::Run,
     "the view layer to denoise; empty denoises every view layer"},
    // Fireflies: every filter.
    {ParamId::Fireflies, "fireflies", ParamType::Int, kEveryFilter, 1, 0, 2, kNone, ParamRole::Filter,
     "0 off, 1 clamp (the light stage, light_radius, returns the clamped light around them), 2 clamp and "
     "spread the clamped light over the 8 neighbours; auto, atrous and regression leave a volume's light "
     "unclipped where the clamp would take more than a tenth of it (sparse samples, not fireflies)"},
    {ParamId::FireflyK, "firefly_k", ParamType::Float, kEveryFilter, 8, 0, kBig, kNone, ParamRole::Filter,
     "a firefly exceeds median + k * 1.4826 * MAD of its 8 neighbours"},
    // The light the filter took from a neighbourhood goes back to it: every filter.
    {ParamId::LightRadius, "light_radius", ParamType::Int, kEveryFilter, 3, 0, 64, kNone, ParamRole::Filter,
     "the output keeps the input's light at scales above this many pixels: the low frequencies of "
     "input - output (fireflies clipped, light spread thin) go back where light is, at this radius "
     "and, what a neighbourhood cannot take, at 2, 4 and 8 times it; 0 turns it off"},
    // A window of frames: every filter.
    {ParamId::Window, "window", ParamType::Int, kEveryFilter, 2, 0, 8, kNone, ParamRole::Filter,
     "k: with neighbour frames given (lfSetFilterNeighbour; the CLI's sequences), each light term is "
     "averaged over frames t-k .. t+k, reprojected through their Vector passes where the guides and the "
     "light agree, before the filter; 0 denoises each frame alone"},
    {ParamId::History, "history", ParamType::Int, kEveryFilter, 0, 0, 255, kNone, ParamRole::Filter,
     "online instead of a window, over at most this many frames: with the previous frame given "
     "(lfSetFilterNeighbour at -1), each light term is an exponential moving average of this frame and "
     "that frame's history (kept by its pass set when it was denoised with the same settings; else its "
     "own samples), reprojected through this frame's Vector pass where the guides and the light agree "
     "(Schied et al. 2017); one reprojection per frame, and frames after this one are not read. 0: off"},
    // The cross-bilateral family.
    {ParamId::Radius, "radius", ParamType::Int, kBilateralFamily, 6, 0, 64, kNone, ParamRole::Filter,
     "half width of the window, pixels"},
    {ParamId::Radius, "radius", ParamType::Int, bit(FilterKind::Regression), 8, 1, 64, kNone, ParamRole::Filter,
     "the widest window a pixel's model is fitted over, half width in pixels; each light pass's is "
     "the one whose samples bring its measured noise down to 3%"},
    {ParamId::SigmaSpatial, "sigma_spatial", ParamType::Float, kBilateralFamily, 0, 0, kBig, kNone, ParamRole::Filter,
     "spatial standard deviation, pixels; 0 means radius / 2"},
    {ParamId::SigmaColor, "sigma_color", ParamType::Float, kBilateralFamily, 3, 0, kBig, kNone, ParamRole::Filter,
     "bandwidth on log luminance differences of the 3x3-prefiltered illumination, times the relative "
     "noise measured in each light pass (wide where noisy, narrow where clean); with two halves, "
     "times each pixel's own relative noise, within a factor of 2 of the pass's"},
    {ParamId::Slices, "slices", ParamType::Int, bit(FilterKind::Manifold), 2, 1, 16, kNone, ParamRole::Filter,
     "depth slices, at quantiles of the log depth, besides one slice of misses"},
    // The a-trous family.
    {ParamId::Levels, "levels", ParamType::Int, bit(FilterKind::Atrous), 4, 1, 10, kNone, ParamRole::Filter,
     "a-trous iterations; the kernel reaches 2^levels pixels"},
    {ParamId::SigmaLuminance, "sigma_luminance", ParamType::Float, kAtrousFamily, 4, 0, kBig, kNone, ParamRole::Filter,
     "SVGF s_l: luminance difference over the standard deviation of the noise"},
    {ParamId::VarianceCap, "variance_cap", ParamType::Float, kAtrousFamily, 8, 0, kBig, kNone, ParamRole::Filter,
     "the local variance estimate is at most (cap * the pass's measured relative noise * local mean)^2, and "
     "for a pass whose noise is at least half its light at least a quarter of that; 0 turns both off"},
    {ParamId::Strength, "strength", ParamType::Float, bit(FilterKind::Auto), 1, 0, kBig, kNone, ParamRole::Filter,
     "scales the measured noise the filter is sized to"},
    // Feature bandwidths: both families, with their own defaults where they differ.
    {ParamId::SigmaAlbedo, "sigma_albedo", ParamType::Float, kEveryFilter, kByPass, 0, kBig, kByPass, ParamRole::Filter,
     "bandwidth on albedo differences; 0 turns the term off; -1 chooses per light pass: off for Diffuse "
     "Direct and Indirect (they hold no albedo), 0.1 for the others and for Combined / albedo"},
    {ParamId::SigmaNormal, "sigma_normal", ParamType::Float, kEveryFilter, 0.3, 0, kBig, kNone, ParamRole::Filter,
     "bandwidth on |n_i - n_j|"},
    {ParamId::SigmaDepth, "sigma_depth", ParamType::Float, bit(FilterKind::Bilateral) | bit(FilterKind::Separable), 0.05,
     0, kBig, kNone, ParamRole::Filter, "bandwidth on relative depth differences |log d_i - log d_j|"},
    {ParamId::SigmaDepth, "sigma_depth", ParamType::Float, bit(FilterKind::Manifold), 0, 0, kBig, kNone,
     ParamRole::Filter, "the same inside each depth slice; 0 (off): the slices alone keep depths apart"},
    {ParamId::SigmaDepth, "sigma_depth", ParamType::Float, kAtrousFamily, 1, 0, kBig, kNone, ParamRole::Filter,
     "SVGF s_z: depth difference over the local depth gradient times the distance"},
};
inline constexpr size_t kParamCount = sizeof(kParams) / sizeof(kParams[0]);

/// Whether filter `kind` takes parameter spec `p`.
constexpr bool takes(FilterKind kind, const ParamSpec& p) { return (p.filters & bit(kind)) != 0; }

/// The spec of parameter `id` as filter `kind` takes it, or null if it takes none.
constexpr const ParamSpec* find_param(ParamId id, FilterKind kind) {
    for (const ParamSpec& p : kParams)
        if (p.id == id && takes(kind, p)) return &p;
    return nullptr;
}
/// The same by name.
constexpr const ParamSpec* find_param(std::string_view name, FilterKind kind) {
    for (const ParamSpec& p : kParams)
        if (name == p.name && takes(kind, p)) return &p;
    return nullptr;
}
/// The specs filter `kind` takes, in table order: the parameters a filter of that kind has.
inline std::vector<const ParamSpec*> params_of(FilterKind kind) {
    std::vector<const ParamSpec*> out;
    for (const ParamSpec& p : kParams)
        if (takes(kind, p)) out.push_back(&p);
    return out;
}

/// The default of a parameter that `kind` takes (a compile error where it takes none, when
/// evaluated at compile time): for the parameter structs' member initialisers.
constexpr double param_default(ParamId id, FilterKind kind) { return find_param(id, kind)->default_value; }

/// The filter type named `name`, or null.
constexpr const FilterTypeSpec* find_filter_type(std::string_view name) {
    for (const FilterTypeSpec& t : kFilterTypes)
        if (name == t.name) return &t;
    return nullptr;
}
constexpr const char* filter_name(FilterKind k) { return kFilterTypes[int(k)].name; }

}  // namespace lf
