// Runs the filter a FilterSettings names on a stack of light terms: the one door from the
// pipeline into the filters.
#pragma once

#include <string>
#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "cycles/pass_names.h"
#include "filters/settings.h"
#include "pipeline/shared_guides.h"

namespace lf {

/// One light term of a stack: its pass, and its relative noise (negative: not measured).
struct StackTerm {
    Pass light = Pass::None;
    double noise = -1.0;
    /// Where the term is filtered (width x height, 0 or 1), or null: everywhere. atrous and
    /// auto skip the rest, and take no taps from it.
    const unsigned char* mask = nullptr;
    /// The luminance variance of each pixel, measured (two halves: half_variance.h), or null:
    /// atrous and auto estimate it from the neighbourhood, the bilateral family's colour
    /// bandwidth follows the term's one noise figure.
    const float* variance = nullptr;
    /// The luminance of the two halves' difference / 2 (half_difference_luminance), or null:
    /// regression chooses its window per pixel from it.
    const float* half_difference = nullptr;
};

struct StackResult {
    Image out;                            // the filtered stack (empty if nothing was filtered)
    std::vector<unsigned char> filtered;  // per term: 0 where auto left it as is
    std::vector<int> levels;              // per term: the a-trous levels run (0: none, or not a-trous)
    std::vector<std::string> notes;       // per term: what was chosen and why
    std::vector<Buffer> radius;           // per term: regression's window per pixel, where the halves chose it
};

/// Runs the filter named in `s` on a stack of light terms (RGB triple k is terms[k]'s
/// illumination), all at once: each tap's weight (features, and the luminance of each term)
/// is computed once and applied to every term. `auto` chooses per term. The diffuse light
/// passes leave the albedo planes out of their weights (kAlbedoByPass).
StackResult run_filter(const FilterSettings& s, const std::vector<StackTerm>& terms, const Image& stack,
                       const SharedGuides& guides, const ProgressSink& progress = {});
/// The same, consuming `stack` (atrous and auto write their levels over it); `out` is then
/// the result whatever was filtered: the stack itself where auto left every term as is.
StackResult run_filter(const FilterSettings& s, const std::vector<StackTerm>& terms, Image&& stack,
                       const SharedGuides& guides, const ProgressSink& progress = {});

}  // namespace lf
