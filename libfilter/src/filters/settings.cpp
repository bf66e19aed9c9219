#include "filters/settings.h"

#include <cmath>
#include <sstream>

#include "core/error.h"

namespace lf {

FilterKind FilterSettings::kind() const {
    const FilterTypeSpec* t = find_filter_type(type);
    if (!t) throw Error(Error::Kind::InvalidArgument, "unknown filter '" + type + "'");
    return t->kind;
}

void apply_param(FilterSettings& s, const ParamSpec& spec, const ParamValue& value) {
    const bool atrous_family = s.atrous_family(), surface = s.surface_guided();
    auto i = [&] { return std::get<int>(value); };
    auto f = [&] { return std::get<float>(value); };
    switch (spec.id) {
        case ParamId::Threads:
        case ParamId::Passes:
        case ParamId::KeepBuffers:
        case ParamId::ViewLayer: return;  // how the run goes, not what the filter does
        case ParamId::Fireflies: s.fireflies.mode = FireflyMode(i()); return;
        case ParamId::FireflyK: s.fireflies.k = f(); return;
        case ParamId::LightRadius: s.light_radius = i(); return;
        case ParamId::Window: s.window = i(); return;
        case ParamId::History: s.history = i(); return;
        case ParamId::Radius: (s.kind() == FilterKind::Regression ? s.regression.radius : s.bilateral.radius) = i(); return;
        case ParamId::SigmaSpatial: s.bilateral.sigma_spatial = f(); return;
        case ParamId::SigmaColor: s.bilateral.sigmas.color = f(); return;
        case ParamId::Slices: s.manifold_slices = i(); return;
        case ParamId::Levels: s.atrous.levels = i(); return;
        case ParamId::SigmaLuminance: s.atrous.sigma_luminance = f(); return;
        case ParamId::VarianceCap: s.atrous.variance_cap = f(); return;
        case ParamId::Strength: s.strength = f(); return;
        case ParamId::SigmaAlbedo: (surface ? s.atrous.sigma_albedo : s.bilateral.sigmas.albedo) = f(); return;
        case ParamId::SigmaNormal: (surface ? s.atrous.sigma_normal : s.bilateral.sigmas.normal) = f(); return;
        case ParamId::SigmaDepth:
            if (atrous_family) s.atrous.sigma_depth = f();
            else if (s.kind() == FilterKind::Manifold) s.manifold_sigma_depth = f();
            else s.bilateral.sigmas.depth = f();
            return;
    }
}

ParamValue default_value(const ParamSpec& spec) {
    switch (spec.type) {
        case ParamType::Int: return int(spec.default_value);
        case ParamType::Float: return float(spec.default_value);
        case ParamType::String: return std::string();
    }
    return std::string();
}

std::string out_of_range(const ParamSpec& spec, const ParamValue& value) {
    if (spec.type == ParamType::String) return {};
    const double v = spec.type == ParamType::Int ? double(std::get<int>(value)) : double(std::get<float>(value));
    if (!std::isnan(spec.special) && v == spec.special) return {};
    if (std::isfinite(v) && v >= spec.min && v <= spec.max) return {};
    std::ostringstream why;
    why << spec.name << " must be ";
    if (spec.type == ParamType::Int) {
        why << "in " << spec.min << ".." << spec.max << ", got " << std::get<int>(value);
        return why.str();
    }
    why << "a finite value >= " << spec.min;
    if (spec.max < kBig) why << " and <= " << spec.max;
    if (!std::isnan(spec.special)) why << ", or " << spec.special << " (by pass)";
    return why.str();
}

}  // namespace lf
