// The `auto` filter: per light term, choose a filter and its strength from the noise that is
// measured in that term.
#pragma once

#include <string>

#include "cycles/recombine.h"

namespace lf {

struct AutoChoice {
    bool filter = true;
    int levels = 0;       // a-trous levels
    double noise = 0.0;   // relative noise measured (noise.h)
    /// The relative noise its variance bound is taken from (AtrousParams::variance_cap): the
    /// noise measured, at least kNoiseFreeLevel.
    double bound_noise = 0.0;
    std::string why;
};

/// Whether `light` is a volume's light pass: its guides are those of the surfaces behind it.
inline bool is_volume_light(Pass light) { return light == Pass::VolumeDir || light == Pass::VolumeInd; }

/// Below this relative noise a term is clean nearly everywhere: one level, and no more.
constexpr double kNoiseFreeLevel = 0.03;

/// Levels grow with the log of the noise (each level doubles the kernel's reach and roughly
/// halves the noise's standard deviation); direct light, which Cycles samples with next-event
/// estimation and so is smoother and sharper, gets one level less than indirect light, and a
/// volume's light, which no guide pass sees, one level less again.
/// A term measured below kNoiseFreeLevel gets one level, its variance bound taken at
/// kNoiseFreeLevel: its figure is a median, and a pass clean nearly everywhere holds its noise
/// in a small part of the image (a penumbra of direct light at a few samples, which flickers
/// from frame to frame), where a bound at its own figure would take the noise for detail. One
/// level reaches that noise, and where the pass is clean its variance keeps the luminance
/// term tight. A figure of 0 (a constant term; or strength 0) is left as is.
/// `strength` scales the noise level the choice is made from.
AutoChoice choose_auto(Pass light, double relative_noise, float strength = 1.0f);

}  // namespace lf
