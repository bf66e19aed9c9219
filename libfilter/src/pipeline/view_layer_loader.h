// The I/O half of denoising a view layer: which passes its plan uses, decoded in one read of
// the file. Also the same value built from caller-given images (the C API's image form), so
// that both go through one pipeline.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "core/value_scan.h"
#include "cycles/exr_io.h"
#include "cycles/plan.h"
#include "cycles/recombine.h"

namespace lf {

/// The passes of one view layer that its plan uses, decoded.
struct LoadedViewLayer {
    int width = 0, height = 0;
    ViewLayerPasses passes;
    Plan plan;
    PassImages px;
    /// Per pass, per channel: what the decoder's scan found (the denormals are flushed). A
    /// pass not here is scanned by the pipeline; drop the entry of a pass that is changed.
    std::map<Pass, std::vector<ValueScan>> scans;
    std::vector<std::string> passes_used;
    /// Read from two halves (half_renders.h): (A - B) / 2 of each light pass a term filters,
    /// whose square is the variance of the whole render's value per pixel. Empty otherwise.
    PassImages half_diff;
    /// The render's samples per pixel, from Cycles' header ("cycles.<layer>.samples"; two
    /// halves: theirs summed); 0 where it does not say.
    int samples = 0;
    double load_ms = 0.0;
};

/// Plans `layer` and decodes the passes the plan uses, straight into their planes, and with
/// `vector` the Vector pass (4 planes) where the layer has one. From two halves, the planes
/// hold the whole render, and half_diff the halves' differences; halves with the same samples
/// (no difference in any light pass) are refused.
LoadedViewLayer load_view_layer(const ExrFile& file, const ViewLayerPasses& layer, bool vector = false);

/// A view layer made of planar images: Combined (RGBA) and, where not empty, Denoising
/// Albedo, Normal and Depth. Its plan is albedo demodulation where there is an albedo, else
/// colour only, as for a file with the same passes.
LoadedViewLayer view_layer_from_images(Image combined, Image albedo, Image normal, Image depth);

/// Loads the RGB(A) of `p` in `layer` as planes.
Image load_pass(const ExrFile& file, const ViewLayerPasses& layer, Pass p, int channels);

}  // namespace lf
