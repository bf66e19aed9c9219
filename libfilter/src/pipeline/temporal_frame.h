// What one frame of a sequence lends the frames around it in a window of frames
// (temporal_window.h): the demodulated illumination of the light terms it filters, the guides
// that test a reprojected sample, and its Vector pass. Not its file: its source and every
// other pass stay out, so that a window of 2k+1 frames holds what it uses.
//
// Online (FrameWindow::history > 0), a frame lends the next one its history instead: the
// same planes, each an exponential moving average over the frames before it (Schied et al.
// 2017, "Spatiotemporal Variance-Guided Filtering"), with each pixel's history length.
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "cycles/pass_names.h"
#include "pipeline/camera_motion.h"
#include "pipeline/guides.h"
#include "pipeline/reprojection.h"

namespace lf {

struct TemporalFrame {
    std::vector<Pass> terms;  // the light passes of the terms filtered, in stack order
    Image stack;              // their illumination, fireflies suppressed: RGB triple j is terms[j]
    std::vector<Pass> colours;  // their colour passes, each once, in the order of the terms
    Image colour_planes;        // RGB triple j is colours[j]
    Guides guides;            // sanitised (guides.h)
    Image vector;             // the Vector pass, 4 planes; empty: the frame has none
    /// An online history: plane 0, the frames each pixel's values average (n, at most the
    /// history length); plane 1, the variance of that average in units of one frame's
    /// (EMA with a = 1/n: f' = (1 - a)^2 f + a^2). Empty: the frame's own samples (n = f = 1).
    Image history;
    /// 1 where the frame's pixel hit a surface (its depth is not a miss), else 0: a window
    /// fetches it as it fetches the illumination, and over the hits only (sum_neighbour).
    /// Empty without a depth guide.
    Image hits;
    /// The frame's camera, from its header (the add-on's note), where it has one.
    std::optional<Camera> camera;

    size_t bytes() const {
        return (stack.data.size() + colour_planes.data.size() + guides.albedo.data.size() + guides.normal.data.size() +
                guides.depth.data.size() + vector.data.size() + history.data.size() + hits.data.size()) *
               sizeof(float);
    }
};

/// The frames around this one that a window may use, by offset from it (-k..-1, 1..k; never
/// 0). A frame missing from the sequence is absent; the window goes no further that way.
struct FrameWindow {
    std::map<int, std::shared_ptr<const TemporalFrame>> frames;
    int radius = 2;  // k: frames t-k .. t+k
    ReprojectionTests tests;
    // A neighbour's light this far from this frame's, in standard deviations of a difference
    // of means over (2 light_radius + 1)^2 pixels, is another light. A window tests term by
    // term, on the spread of the noise alone (changed_light); online tests whole pixels, on
    // the whole spread (reject_changed_light). Each bound is the one measured best for its
    // test (docs/temporal.md).
    float light_gamma = 2.5f;
    float online_light_gamma = 2.0f;
    int light_radius = 2;
    /// > 0: online, not a window: frames[-1] is the previous frame's history, and each pixel
    /// averages it with this frame's samples as an exponential moving average over at most
    /// this many frames. The output's history is kept for the next frame.
    int history = 0;
    /// This frame's camera, from its header: where the frame has no Vector pass, the
    /// neighbours with a camera too are reprojected by the cameras and this frame's depth.
    std::optional<Camera> camera;
};

/// What the window did for one view layer, for the report.
struct WindowReport {
    struct Neighbour {
        int offset = 0;
        ReprojectionCounts counts;
        /// A window: per stack term, the pixels kept by the guides whose light of that term
        /// changed, left out of that term alone (changed_light).
        std::vector<long long> light_changed;
    };
    bool used = false;
    int history = 0;                    // online: the longest history (FrameWindow::history); 0: a window
    std::string motion;                 // what reprojected the neighbours: "vector", "camera", or "" (none)
    std::vector<std::string> warnings;  // why not, or what was left out
    std::vector<Neighbour> neighbours;  // in the order they were added
    double mean_samples = 1.0;       // frames per pixel, over the image (online: the effective frames, 1 / f)
    size_t bytes = 0;                // what the neighbours lent held (TemporalFrame::bytes)
};

}  // namespace lf
