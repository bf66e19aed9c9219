// The C API (filter.h) over the pass model, the filters and the metrics.
#include "libfilter/filter.h"

#include <tbb/task_arena.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <variant>

#include "denoise.h"
#include "exr_io.h"
#include "metrics.h"
#include "preview.h"

using nlohmann::json;

namespace {

thread_local LFError g_error = LF_ERROR_NONE;
thread_local std::string g_message, g_returned;

void set_error(LFError e, const std::string& msg) {
    // Keep the first error until it is read: it is the cause, later ones are consequences.
    if (g_error != LF_ERROR_NONE) return;
    g_error = e;
    g_message = msg;
}

LFError to_code(lf::Error::Kind k) {
    switch (k) {
        case lf::Error::Kind::InvalidArgument: return LF_ERROR_INVALID_ARGUMENT;
        case lf::Error::Kind::InvalidOperation: return LF_ERROR_INVALID_OPERATION;
        case lf::Error::Kind::Io: return LF_ERROR_IO;
        case lf::Error::Kind::Cancelled: return LF_ERROR_CANCELLED;
    }
    return LF_ERROR_UNKNOWN;
}

lf::Error invalid(const std::string& m) { return lf::Error(lf::Error::Kind::InvalidArgument, m); }
lf::Error bad_op(const std::string& m) { return lf::Error(lf::Error::Kind::InvalidOperation, m); }

// Runs f, turning every exception into a recorded error.
template <class F, class R = decltype(std::declval<F>()())>
R guarded(F&& f, R fallback = R()) {
    try {
        return f();
    } catch (const lf::Error& e) {
        set_error(to_code(e.kind), e.what());
    } catch (const std::bad_alloc&) {
        set_error(LF_ERROR_OUT_OF_MEMORY, "out of memory");
    } catch (const std::exception& e) {
        set_error(LF_ERROR_UNKNOWN, e.what());
    } catch (...) {
        set_error(LF_ERROR_UNKNOWN, "unknown error");
    }
    return fallback;
}
template <class F>
void guarded_void(F&& f) {
    guarded([&] { f(); return 0; }, 0);
}

}  // namespace

struct LFPassSetImpl {
    std::atomic<int> refs{1};
    lf::ExrFile file;
    std::vector<lf::LayerPasses> layers;
    std::vector<std::optional<lf::LayerResult>> results;
    std::map<std::pair<int, lf::Pass>, lf::Image> cache;  // RGB read on demand
    std::string scratch;
    std::mutex mutex;

    /// The RGB of `pass` in `layer`; Pass::None: the noisy source (Noisy Image if Cycles
    /// denoised the render, else Combined).
    const lf::Image& rgb(int layer, lf::Pass pass) {
        const lf::LayerPasses& lp = layers.at(size_t(layer));
        if (pass == lf::Pass::None) pass = lp.has(lf::Pass::NoisyImage) ? lf::Pass::NoisyImage : lf::Pass::Combined;
        auto it = cache.find({layer, pass});
        if (it != cache.end()) return it->second;
        if (!lp.has(pass))
            throw lf::Error(lf::Error::Kind::Io,
                            file.path + ": no Combined pass in layer '" + lp.display_name() + "'");
        return cache[{layer, pass}] = lf::load_pass(file, lp, pass, 3);
    }
};

struct LFFilterImpl {
    struct ImageArg {
        float* data;
        int width, height, channels;
    };
    using Value = std::variant<int, float, std::string>;

    std::atomic<int> refs{1};
    std::string type;
    std::map<std::string, Value> params;
    std::map<std::string, ImageArg> images;
    LFPassSet pass_set = nullptr;
    bool committed = false;
    LFProgressMonitorFunction progress = nullptr;
    void* progress_user = nullptr;
    std::string report;
    std::string scratch;

    ~LFFilterImpl() {
        if (pass_set) lfReleasePassSet(pass_set);
    }
};

namespace {

const std::set<std::string> kFilterTypes = {"auto", "bilateral", "separable", "atrous", "manifold"};

// The parameters each filter type takes, with their defaults (documented in filter.h).
std::map<std::string, LFFilterImpl::Value> default_params(const std::string& type) {
    const lf::FilterSettings d;
    const lf::BilateralParams& b = d.bilateral;
    const lf::AtrousParams& a = d.atrous;
    std::map<std::string, LFFilterImpl::Value> p = {
        {"threads", 0}, {"passes", 0}, {"layer", std::string()}, {"keep_buffers", 0},
        {"fireflies", int(d.fireflies.mode)}, {"firefly_k", d.fireflies.k}};
    if (type == "bilateral" || type == "separable" || type == "manifold") {
        p["radius"] = b.radius;
        p["sigma_spatial"] = b.sigma_spatial;
        p["sigma_albedo"] = b.sigmas.albedo;  // kAlbedoByPass
        p["sigma_normal"] = b.sigmas.normal;
        p["sigma_color"] = b.sigmas.color;
        p["sigma_depth"] = type == "manifold" ? d.manifold_sigma_depth : b.sigmas.depth;
        if (type == "manifold") p["layers"] = d.manifold_layers;
    }
    if (type == "atrous" || type == "auto") {
        p["sigma_luminance"] = a.sigma_luminance;
        p["variance_cap"] = a.variance_cap;
        p["sigma_albedo"] = a.sigma_albedo;  // kAlbedoByPass
        p["sigma_normal"] = a.sigma_normal;
        p["sigma_depth"] = a.sigma_depth;
        if (type == "atrous") p["levels"] = a.levels;
        else p["strength"] = d.strength;
    }
    return p;
}

std::string known_names(const LFFilterImpl& f) {
    std::string s;
    for (const auto& [k, v] : f.params) s += (s.empty() ? "" : ", ") + k;
    return s;
}

LFFilterImpl::Value& param(LFFilterImpl* f, const char* name, size_t want_index) {
    if (!name) throw invalid("parameter name is NULL");
    auto it = f->params.find(name);
    if (it == f->params.end())
        throw invalid("unknown parameter '" + std::string(name) + "' for filter '" + f->type +
                      "' (known: " + known_names(*f) + ")");
    if (it->second.index() != want_index) {
        static const char* kinds[] = {"int", "float", "string"};
        throw invalid("parameter '" + std::string(name) + "' is " + kinds[it->second.index()] +
                      ", not " + kinds[want_index]);
    }
    return it->second;
}

LFFilterImpl* check(LFFilter f) {
    if (!f) throw invalid("filter handle is NULL");
    return f;
}
LFPassSetImpl* check(LFPassSet p) {
    if (!p) throw invalid("pass set handle is NULL");
    return p;
}

lf::FilterSettings settings_of(const LFFilterImpl& f) {
    lf::FilterSettings s;
    s.type = f.type;
    auto I = [&](const char* n, int& v) { if (f.params.count(n)) v = std::get<int>(f.params.at(n)); };
    auto F = [&](const char* n, float& v) { if (f.params.count(n)) v = std::get<float>(f.params.at(n)); };
    I("radius", s.bilateral.radius);
    F("sigma_spatial", s.bilateral.sigma_spatial);
    F("sigma_color", s.bilateral.sigmas.color);
    I("layers", s.manifold_layers);
    I("levels", s.atrous.levels);
    F("sigma_luminance", s.atrous.sigma_luminance);
    F("variance_cap", s.atrous.variance_cap);
    F("strength", s.strength);
    F("firefly_k", s.fireflies.k);
    int ff = int(s.fireflies.mode);
    I("fireflies", ff);
    s.fireflies.mode = lf::FireflyMode(ff);
    // sigma_albedo/normal/depth belong to whichever filter the type runs.
    const bool atrous_like = f.type == "atrous" || f.type == "auto";
    F("sigma_albedo", atrous_like ? s.atrous.sigma_albedo : s.bilateral.sigmas.albedo);
    F("sigma_normal", atrous_like ? s.atrous.sigma_normal : s.bilateral.sigmas.normal);
    F("sigma_depth", atrous_like ? s.atrous.sigma_depth
                                 : (f.type == "manifold" ? s.manifold_sigma_depth : s.bilateral.sigmas.depth));
    return s;
}

json params_json(const LFFilterImpl& f) {
    json j = json::object();
    for (const auto& kv : f.params) {
        const std::string& name = kv.first;
        if (name == "layer" || name == "threads" || name == "passes" || name == "keep_buffers") continue;
        std::visit([&](const auto& x) { j[name] = x; }, kv.second);
    }
    return j;
}

void validate(LFFilterImpl* f) {
    auto range = [&](const char* n, int lo, int hi) {
        if (!f->params.count(n)) return;
        const int v = std::get<int>(f->params[n]);
        if (v < lo || v > hi)
            throw invalid(std::string(n) + " must be in " + std::to_string(lo) + ".." + std::to_string(hi) +
                          ", got " + std::to_string(v));
    };
    range("radius", 0, 64);
    range("levels", 1, 10);
    range("layers", 1, 16);
    range("fireflies", 0, 2);
    range("threads", 0, 4096);
    range("keep_buffers", 0, 1);
    for (const auto& [n, v] : f->params) {
        const float* x = std::get_if<float>(&v);
        if (!x || (n == "sigma_albedo" && *x == lf::kAlbedoByPass)) continue;
        if (!std::isfinite(*x) || *x < 0)
            throw invalid(n + (n == "sigma_albedo" ? " must be a finite value >= 0, or -1 (by pass)"
                                                   : " must be a finite value >= 0"));
    }
    if (f->pass_set) {
        const std::string layer = std::get<std::string>(f->params["layer"]);
        if (layer.empty()) return;
        std::string names;
        for (const auto& l : f->pass_set->layers) {
            if (l.layer == layer || l.display_name() == layer) return;
            if (!names.empty()) names += ", ";
            names.append(1, '\'').append(l.display_name()).append(1, '\'');
        }
        throw lf::Error(lf::Error::Kind::Io, f->pass_set->file.path + ": no layer '" + layer +
                                                 "' (layers: " + names + ")");
    }
    auto color = f->images.find("color");
    if (color == f->images.end()) throw invalid("no \"color\" image and no pass set were given");
    const auto& c = color->second;
    if (c.channels != 3 && c.channels != 4) throw invalid("\"color\" must have 3 or 4 channels");
    auto out = f->images.find("output");
    if (out == f->images.end()) throw invalid("no \"output\" image was given");
    const std::map<std::string, int> want = {{"albedo", 3}, {"normal", 3}, {"depth", 1},
                                             {"output", c.channels}};
    for (const auto& [name, im] : f->images) {
        if (name == "color") continue;
        if (im.width != c.width || im.height != c.height)
            throw invalid("\"" + name + "\" is " + std::to_string(im.width) + "x" +
                          std::to_string(im.height) + " but \"color\" is " + std::to_string(c.width) +
                          "x" + std::to_string(c.height));
        if (im.channels != want.at(name))
            throw invalid("\"" + name + "\" must have " + std::to_string(want.at(name)) + " channels");
    }
}

lf::Image planar(const LFFilterImpl::ImageArg& a, int channels) {
    lf::Image im(a.width, a.height, channels);
    for (size_t i = 0; i < im.pixels(); ++i)
        for (int c = 0; c < channels; ++c) im.plane(c)[i] = a.data[i * a.channels + c];
    return im;
}

void execute_images(LFFilterImpl* f, const lf::ProgressSink& progress, json& rep) {
    const auto& ca = f->images.at("color");
    lf::Image color = planar(ca, 3);
    const long long repaired = lf::repair_nonfinite(color);
    lf::Guides g;
    if (f->images.count("albedo")) g.albedo = planar(f->images.at("albedo"), 3);
    if (f->images.count("normal")) g.normal = planar(f->images.at("normal"), 3);
    if (f->images.count("depth")) g.depth = planar(f->images.at("depth"), 1);
    lf::sanitize_guides(g);
    const lf::FilterSettings s = settings_of(*f);
    auto t0 = std::chrono::steady_clock::now();
    const lf::SharedGuides guides = lf::make_shared_guides(g, s, color.width, color.height);
    lf::suppress_fireflies(color, s.fireflies);
    std::string why;
    lf::Image out = lf::run_filter(s, lf::Pass::Combined, color, guides, progress, &why);
    if (out.empty()) out = color;  // auto found no noise
    lf::repair_nonfinite(out);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const auto& oa = f->images.at("output");
    for (size_t i = 0; i < out.pixels(); ++i) {
        for (int c = 0; c < 3; ++c) oa.data[i * oa.channels + c] = out.plane(c)[i];
        if (oa.channels == 4) oa.data[i * 4 + 3] = ca.data[i * 4 + 3];
    }
    rep["width"] = ca.width;
    rep["height"] = ca.height;
    rep["nonfinite_repaired"] = repaired;
    rep["timings_ms"] = {{"load", 0.0}, {"filter", ms}};
}

void execute_pass_set(LFFilterImpl* f, const lf::ProgressSink& progress, json& rep) {
    LFPassSetImpl* ps = f->pass_set;
    std::lock_guard<std::mutex> lock(ps->mutex);
    const std::string want = std::get<std::string>(f->params["layer"]);
    const bool keep = std::get<int>(f->params["passes"]) != 0;
    const lf::FilterSettings s = settings_of(*f);
    std::vector<size_t> todo;
    for (size_t i = 0; i < ps->layers.size(); ++i)
        if (want.empty() || ps->layers[i].layer == want || ps->layers[i].display_name() == want)
            todo.push_back(i);
    if (todo.empty())
        throw lf::Error(lf::Error::Kind::Io, ps->file.path + ": no Combined pass (no Cycles layers found)");
    double load = 0, filt = 0;
    std::set<std::string> used;
    json layers = json::array();
    for (size_t k = 0; k < todo.size(); ++k) {
        lf::LayerResult r = lf::denoise_layer(ps->file, ps->layers[todo[k]], s, keep,
                                              progress.sub(double(k) / todo.size(), double(k + 1) / todo.size()));
        load += r.load_ms;
        filt += r.filter_ms;
        used.insert(r.passes_used.begin(), r.passes_used.end());
        json terms = json::array();
        for (const auto& t : r.terms) {
            json jt = {{"pass", t.name}, {"filtered", t.filtered}};
            if (!t.note.empty()) jt["note"] = t.note;
            if (t.noise >= 0) jt["noise"] = t.noise;
            if (t.filtered || t.fireflies.pixels)
                jt["fireflies"] = {{"pixels", t.fireflies.pixels}, {"energy_removed", t.fireflies.energy_removed}};
            terms.push_back(jt);
        }
        json stages = json::object();
        for (const auto& [name, ms] : r.stage_ms) stages[name] = ms;
        json jl = {{"name", ps->layers[todo[k]].display_name()},
                   {"path", lf::path_name(r.plan.path)},
                   {"passes_used", r.passes_used},
                   {"terms", terms},
                   {"warnings", r.plan.warnings},
                   {"nonfinite_repaired", r.nonfinite_repaired},
                   {"sigma_albedo", r.sigma_albedo},
                   {"sigma_albedo_diffuse", r.diffuse_without_albedo ? 0.0f : r.sigma_albedo},
                   {"timings_ms", {{"load", r.load_ms}, {"filter", r.filter_ms}, {"filter_stages", stages}}}};
        if (r.recombination_error >= 0) jl["recombination_error"] = r.recombination_error;
        layers.push_back(jl);
        ps->results[todo[k]] = std::move(r);
    }
    rep["width"] = ps->file.width;
    rep["height"] = ps->file.height;
    rep["passes_used"] = std::vector<std::string>(used.begin(), used.end());
    rep["layers"] = layers;
    rep["timings_ms"] = {{"load", load}, {"filter", filt}};
}

std::vector<lf::OutChannel> output_channels(LFPassSetImpl* ps) {
    std::vector<lf::OutChannel> out;
    for (size_t i = 0; i < ps->layers.size(); ++i) {
        if (!ps->results[i]) continue;
        const lf::LayerPasses& lp = ps->layers[i];
        const lf::LayerResult& r = *ps->results[i];
        const auto& comb = lp.passes.count(lf::Pass::Combined) ? lp.passes.at(lf::Pass::Combined)
                                                                : lp.passes.at(lf::Pass::NoisyImage);
        const OIIO::TypeDesc fmt = ps->file.channels.at(size_t(comb[0])).format;
        const std::string comb_name = lp.written_names.count(lf::Pass::Combined)
                                          ? lp.written_names.at(lf::Pass::Combined) : "Combined";
        const char* rgba = "RGBA";
        for (int c = 0; c < 3; ++c) {
            // Replace the file's own Combined channel where it exists (keeps its spelling).
            std::string name = lf::channel_full_name(lp.layer, comb_name, lp.view, std::string(1, rgba[c]));
            if (c < int(comb.size()) && comb[c] >= 0 && lp.passes.count(lf::Pass::Combined))
                name = ps->file.channels.at(size_t(comb[c])).name;
            out.push_back({name, r.denoised.plane(c), fmt});
        }
        if (r.plan.source == lf::Pass::Combined)
            for (int c = 0; c < 4; ++c) {
                if (c == 3 && (comb.size() < 4 || comb[3] < 0)) break;
                out.push_back({lf::channel_full_name(lp.layer, "Noisy Image", lp.view, std::string(1, rgba[c])),
                               r.noisy.plane(c), fmt});
            }
        for (const auto& t : r.terms) {
            if (!t.filtered || t.estimate.empty()) continue;
            for (int c = 0; c < 3; ++c)
                out.push_back({lf::channel_full_name(lp.layer, "Denoised " + t.name, lp.view,
                                                     std::string(1, rgba[c])),
                               t.estimate.plane(c), fmt});
        }
    }
    return out;
}

int layer_index(LFPassSetImpl* ps, int layer) {
    if (layer < 0 || size_t(layer) >= ps->layers.size())
        throw invalid("layer index " + std::to_string(layer) + " out of range (file has " +
                      std::to_string(ps->layers.size()) + " layers)");
    return layer;
}

lf::Image image_of(LFPassSetImpl* ps, int layer, const char* which) {
    const std::string w = which ? which : "";
    if (w == "noisy") {
        if (ps->results[size_t(layer)]) {
            const lf::Image& n = ps->results[size_t(layer)]->noisy;
            lf::Image rgb(n.width, n.height, 3);
            std::copy(n.data.begin(), n.data.begin() + long(rgb.data.size()), rgb.data.begin());
            return rgb;
        }
        return ps->rgb(layer, lf::Pass::None);
    }
    if (w == "combined") return ps->rgb(layer, lf::Pass::Combined);
    if (w == "denoised") {
        if (!ps->results[size_t(layer)])
            throw bad_op("layer '" + ps->layers[size_t(layer)].display_name() +
                         "' has not been denoised: execute a filter on the pass set first");
        return ps->results[size_t(layer)]->denoised;
    }
    throw invalid("which must be \"noisy\", \"denoised\" or \"combined\", got \"" + w + "\"");
}

}  // namespace

extern "C" {

LFError lfGetError(const char** message) {
    const LFError e = g_error;
    g_returned = g_message;
    g_error = LF_ERROR_NONE;
    g_message.clear();
    if (message) *message = e == LF_ERROR_NONE ? nullptr : g_returned.c_str();
    return e;
}

const char* lfGetVersionString(void) { return "0.1.0"; }

LFPassSet lfReadPassSet(const char* path, int64_t maxPixels) {
    return guarded([&]() -> LFPassSet {
        if (!path || !*path) throw invalid("path is empty");
        auto ps = std::make_unique<LFPassSetImpl>();
        ps->file = lf::open_exr(path, maxPixels > 0 ? maxPixels : lf::kDefaultMaxPixels);
        ps->layers = ps->file.layers();
        ps->results.resize(ps->layers.size());
        return ps.release();
    }, LFPassSet(nullptr));
}

void lfRetainPassSet(LFPassSet p) {
    if (p) ++p->refs;
}
void lfReleasePassSet(LFPassSet p) {
    if (p && --p->refs == 0) delete p;
}

int lfGetPassSetInt(LFPassSet p, const char* name) {
    return guarded([&] {
        LFPassSetImpl* ps = check(p);
        const std::string n = name ? name : "";
        if (n == "width") return ps->file.width;
        if (n == "height") return ps->file.height;
        if (n == "layerCount") return int(ps->layers.size());
        if (n == "denoised") {
            for (const auto& r : ps->results)
                if (r) return 1;
            return 0;
        }
        throw invalid("unknown pass set value '" + n + "' (known: width, height, layerCount, denoised)");
    }, 0);
}

const char* lfGetPassSetLayerName(LFPassSet p, int index) {
    return guarded([&]() -> const char* {
        LFPassSetImpl* ps = check(p);
        ps->scratch = ps->layers.at(size_t(layer_index(ps, index))).display_name();
        return ps->scratch.c_str();
    }, (const char*)nullptr);
}

const char* lfGetPassSetAttribute(LFPassSet p, const char* name) {
    return guarded([&]() -> const char* {
        LFPassSetImpl* ps = check(p);
        if (!name) throw invalid("attribute name is NULL");
        ps->scratch = ps->file.attribute(name);
        return ps->scratch.c_str();
    }, (const char*)nullptr);
}

void lfWritePassSet(LFPassSet p, const char* path) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        if (!path || !*path) throw invalid("output path is empty");
        std::lock_guard<std::mutex> lock(ps->mutex);
        if (lf::same_file(path, ps->file.path) || std::string(path) == ps->file.path)
            throw invalid(std::string(path) + ": is the input render; refusing to overwrite it");
        lf::write_exr(path, ps->file, output_channels(ps));
    });
}

void lfWritePassSetPreview(LFPassSet p, const char* path, int layer, const char* which,
                           const char* view) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        if (!path || !*path) throw invalid("preview path is empty");
        if (lf::same_file(path, ps->file.path))
            throw invalid(std::string(path) + ": is the input render; refusing to overwrite it");
        std::lock_guard<std::mutex> lock(ps->mutex);
        lf::write_preview(path, image_of(ps, layer_index(ps, layer), which),
                          view && *view ? view : "Standard");
    });
}

void lfComparePassSet(LFPassSet p, LFPassSet reference, int layer, const char* which,
                      LFMetrics* metrics) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        LFPassSetImpl* ref = check(reference);
        if (!metrics) throw invalid("metrics pointer is NULL");
        std::lock_guard<std::mutex> lock(ps->mutex);
        const lf::Image x = image_of(ps, layer_index(ps, layer), which);
        if (ref->layers.empty())
            throw lf::Error(lf::Error::Kind::Io, ref->file.path + ": no Combined pass (nor R, G, B channels)");
        int rl = 0;
        for (size_t i = 0; i < ref->layers.size(); ++i)
            if (ref->layers[i].layer == ps->layers[size_t(layer)].layer &&
                ref->layers[i].view == ps->layers[size_t(layer)].view)
                rl = int(i);
        std::lock_guard<std::mutex> lock2(ref->mutex);
        const lf::Image& r = ref->rgb(rl, lf::Pass::Combined);
        if (!x.same_size(r))
            throw lf::Error(lf::Error::Kind::Io,
                            ref->file.path + ": reference is " + std::to_string(r.width) + "x" +
                                std::to_string(r.height) + " but the render is " +
                                std::to_string(x.width) + "x" + std::to_string(x.height));
        metrics->relmse = lf::relmse(x, r);
        metrics->relmseTrim = lf::relmse(x, r, 0.001);
        metrics->psnr = lf::psnr(x, r);
        metrics->ssim = lf::ssim(x, r);
    });
}

LFFilter lfNewFilter(const char* type) {
    return guarded([&]() -> LFFilter {
        const std::string t = type ? type : "";
        if (!kFilterTypes.count(t)) {
            std::string known;
            for (const auto& k : kFilterTypes) known += (known.empty() ? "" : ", ") + k;
            throw invalid("unknown filter type '" + t + "' (known: " + known + ")");
        }
        auto f = std::make_unique<LFFilterImpl>();
        f->type = t;
        f->params = default_params(t);
        return f.release();
    }, LFFilter(nullptr));
}

void lfRetainFilter(LFFilter f) {
    if (f) ++f->refs;
}
void lfReleaseFilter(LFFilter f) {
    if (f && --f->refs == 0) delete f;
}

void lfSetFilterImage(LFFilter filter, const char* name, float* data, int width, int height,
                      int channels) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        const std::string n = name ? name : "";
        static const std::set<std::string> names = {"color", "albedo", "normal", "depth", "output"};
        if (!names.count(n))
            throw invalid("unknown image '" + n + "' (known: color, albedo, normal, depth, output)");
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

void lfSetFilterInt(LFFilter filter, const char* name, int value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, 0) = value;
        f->committed = false;
    });
}
void lfSetFilterFloat(LFFilter filter, const char* name, float value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, 1) = value;
        f->committed = false;
    });
}
void lfSetFilterString(LFFilter filter, const char* name, const char* value) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        param(f, name, 2) = std::string(value ? value : "");
        f->committed = false;
    });
}
int lfGetFilterInt(LFFilter filter, const char* name) {
    return guarded([&] { return std::get<int>(param(check(filter), name, 0)); }, 0);
}
float lfGetFilterFloat(LFFilter filter, const char* name) {
    return guarded([&] { return std::get<float>(param(check(filter), name, 1)); }, 0.0f);
}
const char* lfGetFilterString(LFFilter filter, const char* name) {
    return guarded([&]() -> const char* {
        LFFilterImpl* f = check(filter);
        f->scratch = std::get<std::string>(param(f, name, 2));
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
        validate(f);
        f->committed = true;
    });
}

void lfExecuteFilter(LFFilter filter) {
    guarded_void([&] {
        LFFilterImpl* f = check(filter);
        if (!f->committed) throw bad_op("the filter must be committed (lfCommitFilter) before it is executed");
        struct Cb { LFProgressMonitorFunction fn; void* user; } cb{f->progress, f->progress_user};
        lf::ProgressSink sink;
        if (cb.fn) {
            sink.fn = [](void* u, double x) { auto* c = static_cast<Cb*>(u); return c->fn(c->user, x) != 0; };
            sink.user = &cb;
        }
        json rep = {{"filter", f->type}, {"params", params_json(*f)}};
        const int threads = std::get<int>(f->params["threads"]);
        tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
        arena.execute([&] {
            if (f->pass_set) execute_pass_set(f, sink, rep);
            else execute_images(f, sink, rep);
        });
        rep["threads"] = arena.max_concurrency();
        // What this run kept for reuse goes back now, unless the caller runs again soon: a
        // run's first touch of its planes costs more than its filtering on some machines.
        if (!std::get<int>(f->params["keep_buffers"])) lf::trim_buffer_pool();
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
