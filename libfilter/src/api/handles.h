// What the C API's opaque handles hold: a pass set (one EXR, its view layers and their
// results) and a filter (its type, parameters and images).
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/progress.h"
#include "cycles/exr_io.h"
#include "filters/parameters.h"
#include "filters/settings.h"
#include "libfilter/filter.h"
#include "pipeline/view_layer_denoiser.h"

/// A caller's progress function, as the library's ProgressSink (which points at this: keep it
/// alive while the sink is used).
struct ApiProgress {
    LFProgressMonitorFunction fn = nullptr;
    void* user = nullptr;
    lf::ProgressSink sink() const {
        lf::ProgressSink s;
        if (fn) {
            s.fn = [](void* u, double x) {
                auto* p = static_cast<const ApiProgress*>(u);
                return p->fn(p->user, x) != 0;
            };
            s.user = const_cast<ApiProgress*>(this);
        }
        return s;
    }
};

struct LFPassSetImpl {
    std::atomic<int> refs{1};
    lf::ExrFile file;
    lf::WriteOptions write_options;
    int threads = 0;  // of its own reads (metrics, previews) and its write; 0: every core
    ApiProgress write_progress;
    std::vector<lf::ViewLayerPasses> layers;
    std::vector<std::optional<lf::ViewLayerResult>> results;
    std::map<std::pair<int, lf::Pass>, lf::Image> cache;  // RGB read on demand
    /// What each view layer lends a neighbour's window of frames (by layer index), made by
    /// the first filter that asks, with the settings `temporal_key` names.
    std::map<size_t, std::shared_ptr<const lf::TemporalFrame>> temporal;
    std::string temporal_key;
    std::string scratch;
    std::mutex mutex;

    /// The RGB of `pass` in view layer `layer`; Pass::None: the noisy source (Noisy Image if
    /// Cycles denoised the render, else Combined).
    const lf::Image& rgb(int layer, lf::Pass pass);
};

struct LFFilterImpl {
    struct ImageArg {
        float* data;
        int width, height, channels;
    };
    std::atomic<int> refs{1};
    lf::FilterKind kind = lf::FilterKind::Auto;
    std::map<std::string, lf::ParamValue> params;  // every parameter the kind takes, from its default
    std::map<std::string, ImageArg> images;
    LFPassSet pass_set = nullptr;
    std::map<int, LFPassSet> neighbours;  // a window of frames, by offset (retained)
    bool committed = false;
    LFProgressMonitorFunction progress = nullptr;
    void* progress_user = nullptr;
    std::string report;
    std::string scratch;

    ~LFFilterImpl() {
        if (pass_set) lfReleasePassSet(pass_set);
        for (auto& n : neighbours) lfReleasePassSet(n.second);
    }
    const lf::ParamSpec& spec(const std::string& name) const { return *lf::find_param(name, kind); }
    int int_param(const char* name) const { return std::get<int>(params.at(name)); }
    /// The filter's settings, from its parameters.
    lf::FilterSettings settings() const;
};

namespace lf::api {

LFFilterImpl* check(LFFilter f);
LFPassSetImpl* check(LFPassSet p);

}  // namespace lf::api
