#include "filters/auto.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lf {

AutoChoice choose_auto(Pass light, double noise, float strength) {
    AutoChoice c;
    c.noise = noise;
    const double n = noise * std::max(0.0f, strength);
    c.bound_noise = std::max(noise, kNoiseFreeLevel);
    char buf[160];
    if (!(n > 0.0)) {
        c.filter = false;
        std::snprintf(buf, sizeof buf, "relative noise %.3g: left as is", n);
        c.why = buf;
        return c;
    }
    if (n < kNoiseFreeLevel) {
        c.levels = 1;
        std::snprintf(buf, sizeof buf, "relative noise %.3g below %.3g: atrous with 1 level, its variance bound at %.3g",
                      noise, kNoiseFreeLevel, kNoiseFreeLevel);
        c.why = buf;
        return c;
    }
    const bool direct = light == Pass::DiffDir || light == Pass::GlossDir || light == Pass::TransDir ||
                        light == Pass::SubsurfaceDir || light == Pass::VolumeDir;
    // A volume has no guides of its own: the normals, depths and albedo are those of the
    // surfaces behind it, which stop nothing inside it, so only the luminance term bounds the
    // levels' reach there: one level less.
    const bool volume = is_volume_light(light);
    int levels = int(std::lround(2.0 + std::log2(n / 0.05)));
    levels = std::clamp(levels - (direct ? 1 : 0) - (volume ? 1 : 0), 1, 5);
    c.levels = levels;
    const char* why = direct && volume ? " (direct light in a volume: two levels less)"
                      : direct         ? " (direct light: one level less)"
                      : volume         ? " (a volume: one level less)"
                                       : "";
    std::snprintf(buf, sizeof buf, "relative noise %.3g: atrous with %d levels%s", noise, levels, why);
    c.why = buf;
    return c;
}

}  // namespace lf
