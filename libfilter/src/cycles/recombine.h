// A term's demodulated illumination (what the filters see) and the recombination of the
// filtered terms into the denoised image.
#pragma once

#include <array>
#include <map>
#include <vector>

#include "core/image.h"
#include "cycles/plan.h"

namespace lf {

/// Planes of loaded passes, keyed by pass (3 channels for colours).
using PassImages = std::map<Pass, Image>;

/// The R, G, B planes of one light layer inside a larger image (a stack of layers).
using Planes3 = std::array<float*, 3>;
using ConstPlanes3 = std::array<const float*, 3>;

/// Demodulated illumination of a term (the image the filters see).
Image term_illumination(const Term& t, const PassImages& px);
/// The same, written into three planes of the light pass's size.
void term_illumination(const Term& t, const PassImages& px, const Planes3& out);
/// The same of `light` in place of the term's light pass (e.g. a difference of two halves).
void term_illumination(const Term& t, const Image& light, const PassImages& px, const Planes3& out);
/// Sum over terms of colour * illumination[i] (illumination[i] may be a filtered estimate).
Image recombine(const std::vector<Term>& terms, const std::vector<Image>& illumination,
                const PassImages& px);
Image recombine(const std::vector<Term>& terms, const std::vector<ConstPlanes3>& illumination,
                const PassImages& px, int width, int height);
/// Relative L1 error of the recombined noisy passes against `reference` (Combined).
double recombination_error(const std::vector<Term>& terms, const PassImages& px,
                           const Image& reference);
/// True if any value of the first 3 channels is not zero.
bool carries_signal(const Image& im);
/// Below this albedo a pixel is not demodulated (illumination = colour / max(eps, albedo)).
constexpr float kAlbedoEpsilon = 1e-3f;

}  // namespace lf
