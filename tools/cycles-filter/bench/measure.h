// One measurement of the bench: a raw render's error, or a filter setting's time and error.
#pragma once

#include <libfilter/filter.hpp>

#include <nlohmann/json.hpp>
#include <string>

#include "bench/ladder.h"

namespace cli::bench {

/// The raw render at `spp` against the reference: its error and the render time Cycles wrote.
nlohmann::json measure_raw(const Scene& scene, int spp, const lf::PassSet& reference);

/// A filter setting on the render at `spp`: the filter time (median of 3 runs, each on a
/// fresh pass set) and the first run's error. render_s is the raw render's, for the plots.
nlohmann::json measure_setting(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& setting,
                               int threads, const nlohmann::json& render_s);
/// The same on the two halves of the budget (its label: halves_label(setting.label)).
nlohmann::json measure_halves(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& setting,
                              int threads, const nlohmann::json& render_s);

/// A filter setting on an animation's frames at `spp`, frame by frame, with a window of
/// frames, or online (each frame with the history of the one before, as the CLI's --temporal
/// online): per frame its error against its reference frame (frames without one are read as
/// neighbours, not scored) and the flicker between consecutive scored frames
/// (lfComparePassSetChange); the means over the frames, and the filter time per frame.
nlohmann::json measure_sequence(const Scene& scene, int spp, const Setting& setting, Temporal t, int threads);

/// Denoises a render with a filter's defaults (for the crops).
void denoise_with_defaults(lf::PassSet& in, const std::string& filter, int threads);
/// Runs regression at its defaults on two halves, with passes 1: each light pass it chose a
/// window per pixel for keeps that choice (the preview's "radius <Pass>"). Returns the light
/// passes it filtered, as the file spells them.
std::vector<std::string> regression_with_windows(lf::PassSet& halves, int threads);

}  // namespace cli::bench
