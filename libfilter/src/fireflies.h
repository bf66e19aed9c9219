// Firefly detection and suppression on one light layer's illumination (lecture 15, slide 19):
// a firefly is a pixel far outside the robust spread of its neighbourhood.
#pragma once

#include "image.h"

namespace lf {

enum class FireflyMode { Off = 0, Clamp = 1, Spread = 2 };

struct FireflyParams {
    FireflyMode mode = FireflyMode::Clamp;
    /// A pixel is a firefly if its luminance exceeds both median + k * 1.4826 * MAD of its 8
    /// neighbours and `floor` times the layer's mean luminance, and at most one neighbour is
    /// within a factor 4 of it (a feature of two or more pixels is not a firefly).
    float k = 8.0f;
    float floor = 8.0f;
};

struct FireflyStats {
    long long pixels = 0;       // pixels touched
    double energy_removed = 0;  // luminance removed, as a fraction of the layer's total
};

/// Clamps fireflies to the threshold. With Spread, the removed energy is added to the 8
/// neighbours in equal parts, so that the layer's total energy is kept (the lecture's "spread
/// out the removed energy over the neighbourhood"). Deterministic: detection reads the input
/// only. Noise-free layers (Emit, Env) never come here, so visible emitters are never touched.
/// `c0` is the first of the three channels (the layer's triple in a stack of layers).
FireflyStats suppress_fireflies(Image& illum, const FireflyParams& p, int c0 = 0);

}  // namespace lf
