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
    std::string why;
};

/// Whether `light` is a volume's light pass: its guides are those of the surfaces behind it.
inline bool is_volume_light(Pass light) { return light == Pass::VolumeDir || light == Pass::VolumeInd; }

/// Below this relative noise a term is left as is.
constexpr double kNoiseFreeLevel = 0.03;

/// Levels grow with the log of the noise (each level doubles the kernel's reach and roughly
/// halves the noise's standard deviation); direct light, which Cycles samples with next-event
/// estimation and so is smoother and sharper, gets one level less than indirect light, and a
/// volume's light, which no guide pass sees, one level less again.
/// `strength` scales the noise level the choice is made from.
AutoChoice choose_auto(Pass light, double relative_noise, float strength = 1.0f);

}  // namespace lf
