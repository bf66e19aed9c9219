// The Cycles pass model: pass names (Blender 2.79-4.x), channel-name parsing, and the
// light-path decomposition Combined = sum over terms of Colour * (Direct + Indirect) + ...
#pragma once

#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "image.h"

namespace lf {

enum class Pass {
    None = -1,
    Combined, NoisyImage, Depth, Normal, Vector,
    DiffDir, DiffInd, DiffCol, GlossDir, GlossInd, GlossCol, TransDir, TransInd, TransCol,
    SubsurfaceDir, SubsurfaceInd, SubsurfaceCol, VolumeDir, VolumeInd, Emit, Env, AO, Shadow,
    DenoisingAlbedo, DenoisingNormal, DenoisingDepth,
    // Written by Blender 2.8x-2.93, read but unused.
    DenoisingShadowing, DenoisingVariance, DenoisingIntensity,
    Count
};

/// Canonical (Blender 3.x) name of a pass, e.g. "DiffDir", "Denoising Albedo".
const char* pass_name(Pass p);
/// Maps any name Blender has written for a pass (3.x short "DiffDir", 4.x long
/// "Diffuse Direct", ...) to the pass; Pass::None for names we do not know (AOVs, Cryptomatte).
Pass pass_from_name(std::string_view name);
/// Channel letters in the order we store them: "RGBA", "RGB", "XYZ", "XYZW" or "Z".
const char* pass_channels(Pass p);

/// One channel name of a multilayer EXR: <layer>.<pass>[.<view>].<channel>.
struct ChannelName {
    std::string layer, pass, view, channel;
    Pass id = Pass::None;
};
/// Splits a full channel name. The layer may contain dots; the pass is found by name from the
/// right. A name without dots ("R") is a plain image channel: layer "", pass "Combined".
ChannelName parse_channel(std::string_view full);
/// Builds <layer>.<pass>[.<view>].<channel>.
std::string channel_full_name(const std::string& layer, const std::string& pass,
                              const std::string& view, const std::string& channel);

/// The passes of one view layer (and view) of a file: pass -> file channel index per letter.
struct LayerPasses {
    std::string layer, view;
    std::map<Pass, std::vector<int>> passes;  // indices ordered as pass_channels(), -1 if absent
    std::map<Pass, std::string> written_names;  // the pass name as the file spells it
    bool has(Pass p) const;
    /// Display name: the layer, with " (view)" for multi-view files.
    std::string display_name() const;
};

/// One filterable term of the decomposition: light (already divided by `color` in Cycles,
/// or divided here when `demodulate`) times `color` gives its share of Combined.
struct Term {
    Pass light = Pass::None;
    Pass color = Pass::None;   // None: the term is used as is
    bool demodulate = false;   // divide light by color here (albedo path)
    bool filter = true;        // false for noise-free terms (Emit, Env)
};

enum class Path { LightPasses, Albedo, ColorOnly };
const char* path_name(Path p);

/// What to load and filter for one layer, chosen from the passes present.
struct Plan {
    Path path = Path::ColorOnly;
    Pass source = Pass::Combined;  // Combined, or Noisy Image where Cycles denoised already
    std::vector<Term> terms;
    std::vector<std::string> warnings;
};
/// Light passes where all that are needed are present; otherwise Combined demodulated by the
/// Denoising Albedo; otherwise Combined alone.
Plan plan_decomposition(const LayerPasses& lp);
/// The albedo or colour-only plan, used as a fallback when the light passes do not add up.
Plan fallback_plan(const LayerPasses& lp, std::string why);

/// Planes of loaded passes, keyed by pass (3 channels for colours).
using PassImages = std::map<Pass, Image>;

/// The R, G, B planes of one light layer inside a larger image (a stack of layers).
using Planes3 = std::array<float*, 3>;
using ConstPlanes3 = std::array<const float*, 3>;

/// Demodulated illumination of a term (the image the filters see).
Image term_illumination(const Term& t, const PassImages& px);
/// The same, written into three planes of the light pass's size.
void term_illumination(const Term& t, const PassImages& px, const Planes3& out);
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
/// Below this albedo a pixel is not demodulated (lecture 15, slide 26: max(eps, albedo)).
constexpr float kAlbedoEpsilon = 1e-3f;

}  // namespace lf
