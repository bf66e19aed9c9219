// Every filter's settings in one value, and how a parameter of the table sets it.
#pragma once

#include <string>
#include <variant>

#include "filters/atrous.h"
#include "filters/bilateral.h"
#include "filters/regression.h"
#include "filters/parameters.h"
#include "pipeline/fireflies.h"

namespace lf {

/// Every filter's parameters; `type` picks the filter (kFilterTypes), and the parameters of
/// other filters are ignored. Defaults from the parameter table.
struct FilterSettings {
    std::string type = filter_name(FilterKind::Auto);
    /// bilateral, separable, and the filter inside manifold's slices
    BilateralParams bilateral;
    /// atrous, and auto
    AtrousParams atrous;
    int manifold_slices = int(param_default(ParamId::Slices, FilterKind::Manifold));
    RegressionParams regression;
    /// manifold: the per-pixel depth term inside its slices (off by default: under depth of
    /// field a pixel's depth is a noisy mix over the lens, and a narrow term on it stops the
    /// filter at that noise; the slices keep depths apart instead).
    float manifold_sigma_depth = float(param_default(ParamId::SigmaDepth, FilterKind::Manifold));
    float strength = float(param_default(ParamId::Strength, FilterKind::Auto));  // auto
    FireflyParams fireflies;
    /// The scale in pixels above which the output keeps the input's light (light_return.h).
    int light_radius = int(param_default(ParamId::LightRadius, FilterKind::Auto));
    /// Frames each side of this one in a window of frames, where neighbours are given.
    int window = int(param_default(ParamId::Window, FilterKind::Auto));
    /// > 0: online, an exponential moving average with the previous frame's history over at
    /// most this many frames, in place of the window.
    int history = int(param_default(ParamId::History, FilterKind::Auto));

    /// The filter kind `type` names; throws Error(InvalidArgument) for an unknown name.
    FilterKind kind() const;
    /// Whether the filter is atrous or auto.
    bool atrous_family() const { return (bit(kind()) & kAtrousFamily) != 0; }
    /// Whether the filter is atrous, auto or regression: the guide planes of the a-trous
    /// sigmas, each term's mask, and a per-pixel variance.
    bool surface_guided() const { return (bit(kind()) & kSurfaceGuided) != 0; }
    /// The albedo bandwidth the filter was given (kAlbedoByPass: by pass).
    float sigma_albedo_set() const { return surface_guided() ? atrous.sigma_albedo : bilateral.sigmas.albedo; }
};

/// A parameter's value as the C API holds it, by ParamType.
using ParamValue = std::variant<int, float, std::string>;

/// Sets the field of `s` that parameter `spec` names to `value` (of spec.type), for the
/// filter s.type names. Parameters of ParamRole::Run (threads, view layer, ...) are not
/// settings of the filter: nothing changes.
void apply_param(FilterSettings& s, const ParamSpec& spec, const ParamValue& value);

/// A spec's default as a ParamValue.
ParamValue default_value(const ParamSpec& spec);

/// An empty string if `value` is in the spec's range, else why not (for an error message).
std::string out_of_range(const ParamSpec& spec, const ParamValue& value);

}  // namespace lf
