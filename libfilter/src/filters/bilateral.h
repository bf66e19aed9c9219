// Full cross-bilateral filter (Tomasi and Manduchi 1998, "Bilateral Filtering for Gray and
// Color Images"; Eisemann and Durand 2004, "Flash Photography Enhancement via Intrinsic
// Relighting"): a Gaussian spatial term times one Gaussian term per feature.
#pragma once

#include "core/image.h"
#include "core/progress.h"
#include "filters/parameters.h"
#include "pipeline/features.h"

namespace lf {

/// The bilateral family's parameters as `kind` (bilateral, separable or manifold) takes
/// them, defaults from the parameter table.
struct BilateralParams {
    static constexpr FilterKind kKind = FilterKind::Bilateral;
    int radius = int(param_default(ParamId::Radius, kKind));                  // half width of the (2r+1)^2 window
    float sigma_spatial = float(param_default(ParamId::SigmaSpatial, kKind)); // pixels; <= 0 means radius / 2
    FeatureSigmas sigmas = {                                                  // feature bandwidths
        .albedo = float(param_default(ParamId::SigmaAlbedo, kKind)),
        .normal = float(param_default(ParamId::SigmaNormal, kKind)),
        .depth = float(param_default(ParamId::SigmaDepth, kKind)),
        .color = float(param_default(ParamId::SigmaColor, kKind)),
    };
};

/// c_i = sum_j w(i,j) c_j / sum_j w(i,j) over the window, with
/// w(i,j) = exp(-|p_i-p_j|^2 / 2 s_d^2 - sum_k |f_ki - f_kj|^2 / 2 s_k^2) .
/// The centre weight is 1, so the sum never vanishes. Rows run in parallel (oneTBB) and each
/// pixel's sum has a fixed order: results do not depend on the thread count.
void bilateral(const Image& color, const Guides& guides, const BilateralParams& params, Image& dst,
               const ProgressSink& progress = {});
Image bilateral(const Image& color, const Guides& guides, const BilateralParams& params,
                const ProgressSink& progress = {});

/// The same weights over precomputed guide planes, for a stack of terms (guides.h): the
/// guide part of each tap's weight is computed once, and term k adds its colour term from
/// `lum` (color_features; empty: no colour term).
void bilateral(const Image& color, const FeatureStack& features, const ColourFeatures& lum,
               const BilateralParams& params, Image& dst, const ProgressSink& progress = {});

}  // namespace lf
