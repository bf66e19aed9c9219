// The C API's filters: made by type, parameters set by name and checked against the
// parameter table, committed, then executed on a pass set or on caller-given images. Both
// run the same view-layer pipeline (pipeline/view_layer_denoiser.h).
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <set>

#include "api/errors.h"
#include "api/handles.h"
#include "api/report.h"
#include "cycles/header_note.h"
#include "core/buffer_pool.h"

using namespace lf::api;
using nlohmann::json;

lf::FilterSettings LFFilterImpl::settings() const {
    lf::FilterSettings s;
    s.type = lf::filter_name(kind);
    for (const auto& [name, value] : params) lf::apply_param(s, spec(name), value);
    return s;
}

namespace lf::api {

LFFilterImpl* check(LFFilter f) {
    if (!f) throw invalid("filter handle is NULL");
    return f;
}

}  // namespace lf::api

namespace {

std::string known_names(const LFFilterImpl& f) {
    std::string s;
    for (const auto& [k, v] : f.params) s += (s.empty() ? "" : ", ") + k;
    return s;
}

const char* type_name(lf::ParamType t) {
    switch (t) {
        case lf::ParamType::Int: return "int";
        case lf::ParamType::Float: return "float";
        case lf::ParamType::String: return "string";
    }
    return "";
}

lf::ParamValue& param(LFFilterImpl* f, const char* name, lf::ParamType want) {
    if (!name) throw invalid("parameter name is NULL");
    auto it = f->params.find(name);
    if (it == f->params.end())
        throw invalid("unknown parameter '" + std::string(name) + "' for filter '" + lf::filter_name(f->kind) +
                      "' (known: " + known_names(*f) + ")");
    const lf::ParamType type = f->spec(name).type;
    if (type != want)
        throw invalid("parameter '" + std::string(name) + "' is " + type_name(type) + ", not " + type_name(want));
    return it->second;
}

// The parameters that change the result, for the report.
json params_json(const LFFilterImpl& f) {
    json j = json::object();
    for (const auto& kv : f.params) {  // not a structured binding: Clang 14 cannot capture one
        const std::string& name = kv.first;
        if (f.spec(name).role == lf::ParamRole::Filter) std::visit([&](const auto& x) { j[name] = x; }, kv.second);
    }
    return j;
}

void validate_view_layer(const LFFilterImpl& f) {
    const std::string& layer = std::get<std::string>(f.params.at("view_layer"));
    if (layer.empty()) return;
    std::string names;
    for (const auto& l : f.pass_set->layers) {
        if (l.layer == layer || l.display_name() == layer) return;
        names += (names.empty() ? "'" : ", '") + l.display_name() + "'";
    }
    throw io_error(f.pass_set->file.path + ": no layer '" + layer + "' (layers: " + names + ")");
}

void validate_images(const LFFilterImpl& f) {
    auto color = f.images.find("color");
    if (color == f.images.end()) throw invalid("no \"color\" image and no pass set were given");
    const auto& c = color->second;
    if (c.channels != 3 && c.channels != 4) throw invalid("\"color\" must have 3 or 4 channels");
    if (!f.images.count("output")) throw invalid("no \"output\" image was given");
    const std::map<std::string, int> want = {{"albedo", 3}, {"normal", 3}, {"depth", 1}, {"output", c.channels}};
    for (const auto& [name, im] : f.images) {
        if (name == "color") continue;
        if (im.width != c.width || im.height != c.height)
            throw invalid("\"" + name + "\" is " + std::to_string(im.width) + "x" + std::to_string(im.height) +
                          " but \"color\" is " + std::to_string(c.width) + "x" + std::to_string(c.height));
        if (im.channels != want.at(name))
            throw invalid("\"" + name + "\" must have " + std::to_string(want.at(name)) + " channels");
    }
}

void validate(const LFFilterImpl& f) {
    for (const auto& [name, value] : f.params) {
        const std::string why = lf::out_of_range(f.spec(name), value);
        if (!why.empty()) throw invalid(why);
    }
    if (f.pass_set) validate_view_layer(f);
    else validate_images(f);
}

// `channels` planes of an interleaved image argument; a missing fourth channel is 1.
lf::Image planar(const LFFilterImpl::ImageArg& a, int channels) {
    lf::Image im(a.width, a.height, channels);
    for (size_t i = 0; i < im.pixels(); ++i)
        for (int c = 0; c < channels; ++c) im.plane(c)[i] = c < a.channels ? a.data[i * a.channels + c] : 1.0f;
    return im;
}

// The images as a view layer of Combined and its Denoising passes, through the pipeline.
void execute_images(LFFilterImpl* f, const lf::ProgressSink& progress, json& rep) {
    const auto& ca = f->images.at("color");
    auto guide = [&](const char* name, int channels) {
        return f->images.count(name) ? planar(f->images.at(name), channels) : lf::Image();
    };
    lf::ViewLayerResult r = lf::process_view_layer(
        lf::view_layer_from_images(planar(ca, 4), guide("albedo", 3), guide("normal", 3), guide("depth", 1)),
        f->settings(), false, progress);
    const auto& oa = f->images.at("output");
    for (size_t i = 0; i < r.denoised.pixels(); ++i) {
        for (int c = 0; c < 3; ++c) oa.data[i * oa.channels + c] = r.denoised.plane(c)[i];
        if (oa.channels == 4) oa.data[i * 4 + 3] = ca.data[i * 4 + 3];
    }
    rep["width"] = ca.width;
    rep["height"] = ca.height;
    rep["nonfinite_repaired"] = r.nonfinite_repaired;
    rep["layers"] = json::array({view_layer_report("", r)});
    rep["timings_ms"] = {{"load", 0.0}, {"filter", r.filter_ms}};
}

// The settings a frame's TemporalFrame is made with: the filter and its parameters.
std::string temporal_key(const LFFilterImpl& f) { return lf::filter_name(f.kind) + params_json(f).dump(); }

// What neighbour n lends its view layer `name` to a window, made now unless it is kept from
// an earlier window with the same settings; null (and a warning) where it cannot be read or
// does not match this frame.
std::shared_ptr<const lf::TemporalFrame> lent_frame(LFPassSetImpl* n, const LFPassSetImpl& here, const std::string& name,
                                                   const std::string& key, const lf::FilterSettings& s, int offset,
                                                   std::vector<std::string>& warnings) {
    const std::string at = "frame at offset " + std::to_string(offset) + " (" + n->file.path + ")";
    if (n->file.width != here.file.width || n->file.height != here.file.height) {
        warnings.push_back(at + " left out of the window: it is " + std::to_string(n->file.width) + "x" +
                           std::to_string(n->file.height) + ", this frame " + std::to_string(here.file.width) + "x" +
                           std::to_string(here.file.height));
        return nullptr;
    }
    std::lock_guard<std::mutex> lock(n->mutex);
    if (n->temporal_key != key) n->temporal.clear(), n->temporal_key = key;
    size_t layer = n->layers.size();
    for (size_t i = 0; i < n->layers.size(); ++i)
        if (n->layers[i].layer == name) layer = i;
    if (layer == n->layers.size()) {
        warnings.push_back(at + " left out of the window: it has no view layer '" + name + "'");
        return nullptr;
    }
    auto it = n->temporal.find(layer);
    if (it != n->temporal.end()) return it->second;
    try {
        auto f = std::make_shared<lf::TemporalFrame>(lf::temporal_frame(lf::load_view_layer(n->file, n->layers[layer], true), s));
        f->camera = lf::camera_of(n->file);
        return n->temporal[layer] = f;
    } catch (const std::exception& e) {
        warnings.push_back(at + " left out of the window: " + e.what());
        return nullptr;
    }
}

// Online: the history pass set `ps` keeps of view layer `layer` for the next frame's filter
// (under ps's lock), in place of what it lent or kept with other settings.
void keep_history(LFPassSetImpl& ps, size_t layer, const std::string& key, std::shared_ptr<const lf::TemporalFrame> h) {
    if (ps.temporal_key != key) ps.temporal.clear(), ps.temporal_key = key;
    ps.temporal[layer] = std::move(h);
}

// The window of frames of view layer `layer`: the neighbours within the window parameter.
lf::FrameWindow frame_window(LFFilterImpl* f, const lf::FilterSettings& s, size_t layer, std::vector<std::string>& warnings) {
    lf::FrameWindow w;
    w.radius = s.window;
    w.history = s.history;
    w.camera = lf::camera_of(f->pass_set->file);
    const bool vectors = f->pass_set->layers[layer].has(lf::Pass::Vector) && !(w.camera && w.camera->motion_blur);
    if (!vectors && !w.camera) return w;  // nothing to reproject by: none read
    const std::string key = temporal_key(*f);
    for (const auto& [offset, n] : f->neighbours) {
        if (w.history > 0 ? offset != -1 : std::abs(offset) > w.radius) continue;
        auto lent = lent_frame(n, *f->pass_set, f->pass_set->layers[layer].layer, key, s, offset, warnings);
        if (lent) w.frames[offset] = lent;
    }
    return w;
}

void execute_pass_set(LFFilterImpl* f, const lf::ProgressSink& progress, json& rep) {
    LFPassSetImpl* ps = f->pass_set;  // its file and layers do not change once read
    const std::string want = std::get<std::string>(f->params.at("view_layer"));
    const bool keep = f->int_param("passes") != 0;
    const lf::FilterSettings s = f->settings();
    std::vector<size_t> todo;
    for (size_t i = 0; i < ps->layers.size(); ++i)
        if (want.empty() || ps->layers[i].layer == want || ps->layers[i].display_name() == want) todo.push_back(i);
    if (todo.empty()) throw io_error(ps->file.path + ": no Combined pass (no Cycles layers found)");
    // The neighbours lend their frames before this pass set is locked: two filters running at
    // once on frames that are each other's neighbours never hold one lock while waiting for
    // the other.
    std::vector<std::optional<lf::FrameWindow>> windows(todo.size());
    std::vector<std::vector<std::string>> window_warnings(todo.size());
    const auto t0 = std::chrono::steady_clock::now();
    if (s.history > 0 || (!f->neighbours.empty() && s.window > 0))  // online keeps a history even for a first frame
        for (size_t k = 0; k < todo.size(); ++k) windows[k] = frame_window(f, s, todo[k], window_warnings[k]);
    const double lend = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::lock_guard<std::mutex> lock(ps->mutex);
    double load = 0, filt = lend;
    std::set<std::string> used;
    json layers = json::array();
    for (size_t k = 0; k < todo.size(); ++k) {
        const lf::ProgressSink part = progress.sub(double(k) / todo.size(), double(k + 1) / todo.size());
        lf::ViewLayerResult r = lf::denoise_view_layer(ps->file, ps->layers[todo[k]], s, keep, part,
                                                       windows[k] ? &*windows[k] : nullptr);
        r.window.warnings.insert(r.window.warnings.begin(), window_warnings[k].begin(), window_warnings[k].end());
        windows[k].reset();
        if (r.history) keep_history(*ps, todo[k], temporal_key(*f), std::move(r.history));
        load += r.load_ms;
        filt += r.filter_ms;
        used.insert(r.passes_used.begin(), r.passes_used.end());
        layers.push_back(view_layer_report(ps->layers[todo[k]].display_name(), r));
        ps->results[todo[k]] = std::move(r);
    }
    rep["width"] = ps->file.width;
    rep["height"] = ps->file.height;
    rep["passes_used"] = std::vector<std::string>(used.begin(), used.end());
    rep["layers"] = layers;
    rep["timings_ms"] = {{"load", load}, {"filter", filt}};
    if (!f->neighbours.empty()) rep["timings_ms"]["neighbours"] = lend;  // in filter: the neighbours' frames lent
}

}  // namespace

extern "C" {

LFFilter lfNewFilter(const char* type) {
    return guarded([&]() -> LFFilter {
        const std::string t = type ? type : "";
        const lf::FilterTypeSpec* spec = lf::find_filter_type(t);
        if (!spec) {
            std::string known;
            for (const auto& k : lf::kFilterTypes) known += (known.empty() ? "" : ", ") + std::string(k.name);
            throw invalid("unknown filter type '" + t + "' (known: " + known + ")");
        }
        auto f = std::make_unique<LFFilterImpl>();
        f->kind = spec->kind;
        for (const lf::ParamSpec* p : lf::params_of(spec->kind)) f->params[p->name] = lf::default_value(*p);
        return f.release();
    }, LFFilter(nullptr));
}

void lfRetainFilter(LFFilter f) {
    if (f) ++f->refs;
}
void lfReleaseFilter(LFFilter f) {
    if (f && --f->refs == 0) delete f;
}

void lfSetFilterImage(LFFilter filter, const char* name, float* data, int width, int height, int channels) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        const std::string n = name ? name : "";
        static const std::set<std::string> names = {"color", "albedo", "normal", "depth", "output"};
        if (!names.count(n)) throw invalid("unknown image '" + n + "' (known: color, albedo, normal, depth, output)");
        if (!data) throw invalid("image '" + n + "' has no data (NULL)");
        if (width <= 0 || height <= 0 || channels <= 0)
            throw invalid("image '" + n + "' has an invalid size " + std::to_string(width) + "x" +
                          std::to_string(height) + "x" + std::to_string(channels));
        f->images[n] = {data, width, height, channels};
        f->committed = false;
    });
}

void lfUnsetFilterImage(LFFilter filter, const char* name) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        f->images.erase(name ? name : "");
        f->committed = false;
    });
}

void lfSetFilterPassSet(LFFilter filter, LFPassSet passSet) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        if (passSet) lfRetainPassSet(passSet);
        if (f->pass_set) lfReleasePassSet(f->pass_set);
        f->pass_set = passSet;
        f->committed = false;
    });
}

void lfSetFilterNeighbour(LFFilter filter, int offset, LFPassSet passSet) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        if (offset == 0 || std::abs(offset) > 8)
            throw invalid("neighbour offset " + std::to_string(offset) + " is not in -8..-1 or 1..8");
        if (passSet && passSet == f->pass_set) throw invalid("the filter's own pass set cannot be its neighbour");
        if (passSet) lfRetainPassSet(passSet);
        auto it = f->neighbours.find(offset);
        if (it != f->neighbours.end()) lfReleasePassSet(it->second), f->neighbours.erase(it);
        if (passSet) f->neighbours[offset] = passSet;
        f->committed = false;
    });
}

void lfSetFilterInt(LFFilter filter, const char* name, int value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, lf::ParamType::Int) = value;
        f->committed = false;
    });
}
void lfSetFilterFloat(LFFilter filter, const char* name, float value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, lf::ParamType::Float) = value;
        f->committed = false;
    });
}
void lfSetFilterString(LFFilter filter, const char* name, const char* value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, lf::ParamType::String) = std::string(value ? value : "");
        f->committed = false;
    });
}
int lfGetFilterInt(LFFilter filter, const char* name) {
    return guarded([&] { return std::get<int>(param(check(filter), name, lf::ParamType::Int)); }, 0);
}
float lfGetFilterFloat(LFFilter filter, const char* name) {
    return guarded([&] { return std::get<float>(param(check(filter), name, lf::ParamType::Float)); }, 0.0f);
}
const char* lfGetFilterString(LFFilter filter, const char* name) {
    return guarded([&]() -> const char* {
        LFFilterImpl* f = check(filter);
        f->scratch = std::get<std::string>(param(f, name, lf::ParamType::String));
        return f->scratch.c_str();
    }, (const char*)nullptr);
}

void lfSetFilterProgressMonitorFunction(LFFilter filter, LFProgressMonitorFunction fn, void* user) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        f->progress = fn;
        f->progress_user = user;
    });
}

void lfCommitFilter(LFFilter filter) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        f->committed = false;
        validate(*f);
        f->committed = true;
    });
}

void lfExecuteFilter(LFFilter filter) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        if (!f->committed) throw bad_op("the filter must be committed (lfCommitFilter) before it is executed");
        const ApiProgress progress{f->progress, f->progress_user};
        const lf::ProgressSink sink = progress.sink();
        json rep = {{"filter", lf::filter_name(f->kind)}, {"params", params_json(*f)}};
        const int threads = f->int_param("threads");
        tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
        arena.execute([&] {
            if (f->pass_set) execute_pass_set(f, sink, rep);
            else execute_images(f, sink, rep);
        });
        rep["threads"] = arena.max_concurrency();
        // What this run kept for reuse goes back now, unless the caller runs again soon: a
        // run's first touch of its planes can cost more than its filtering.
        if (!f->int_param("keep_buffers")) lf::trim_buffer_pool();
        rep["buffers_kept_bytes"] = lf::buffer_pool_kept();
        f->report = rep.dump();
    });
}

const char* lfGetFilterReport(LFFilter filter) {
    return guarded([&]() -> const char* {
        LFFilterImpl* f = check(filter);
        if (f->report.empty()) throw bad_op("no report: the filter has not been executed");
        return f->report.c_str();
    }, (const char*)nullptr);
}

}  // extern "C"
