// Firefly detection and suppression on one light term's illumination: a firefly is a pixel
// far outside the robust spread (median and MAD) of its neighbourhood.
#pragma once

#include "core/image.h"
#include "filters/parameters.h"

namespace lf {

enum class FireflyMode { Off = 0, Clamp = 1, Spread = 2 };

/// A pixel is a firefly if its luminance exceeds both median + k * 1.4826 * MAD of its 8
/// neighbours and kFireflyFloor times the term's mean luminance, and at most one neighbour is
/// within a factor 4 of it (a feature of two or more pixels is not a firefly).
constexpr float kFireflyFloor = 8.0f;
struct FireflyParams {
    FireflyMode mode = FireflyMode(int(param_default(ParamId::Fireflies, FilterKind::Auto)));
    float k = float(param_default(ParamId::FireflyK, FilterKind::Auto));
    float floor = kFireflyFloor;
    /// Clamp: where the fireflies found would take more than this share of the term's light,
    /// they are the term's light, not outliers (sparse samples over black, whose neighbours'
    /// median and MAD are 0), and the term is left as it is. 1: no such limit.
    double max_clipped = 1.0;
};

struct FireflyStats {
    long long pixels = 0;       // pixels touched
    double energy_removed = 0;  // luminance removed, as a fraction of the term's total
};

/// Clamps fireflies to the threshold (nothing where they would take more than max_clipped of
/// the term's light). With Spread, the removed energy is added to the 8
/// neighbours in equal parts, so that the term's total energy is kept. Deterministic: detection reads the input
/// only. Noise-free terms (Emit, Env) never come here, so visible emitters are never touched.
/// `c0` is the first of the three channels (the term's triple in a stack of terms).
FireflyStats suppress_fireflies(Image& illum, const FireflyParams& p, int c0 = 0);

}  // namespace lf
