// The channels a denoised file adds to its input, as Cycles lays out its own denoised
// renders: <layer>.Combined replaced by the denoised image, the original kept as
// <layer>.Noisy Image, and, where asked for, <layer>.Denoised <Pass> per light pass.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "cycles/exr_io.h"

namespace lf {

/// What one denoised view layer puts into the output.
struct DenoisedViewLayer {
    const ViewLayerPasses* passes = nullptr;
    Pass source = Pass::Combined;     // the noisy source: Combined, or Noisy Image (kept as it is)
    const Image* denoised = nullptr;  // RGB
    const Image* noisy = nullptr;     // the source, RGBA
    std::vector<std::pair<std::string, const Image*>> terms;  // per light pass kept: its name, its estimate (RGB)
    /// Per light pass regression chose a window for per pixel (two halves): its name, the radii
    /// (one plane), written as <layer>.Denoised <Pass> Radius.X.
    std::vector<std::pair<std::string, const Image*>> radii;
};

/// The output channels of `layers` over `file` (the planes are the layers' own, not copied),
/// each in the format of the file's Combined.
std::vector<OutChannel> output_channels(const ExrFile& file, const std::vector<DenoisedViewLayer>& layers);

}  // namespace lf
