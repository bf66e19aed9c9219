// The C API's pass sets: read the headers of a Cycles EXR, name its view layers, write the
// denoised file and its previews, compare against a reference.
#include <algorithm>
#include <memory>

#include "api/errors.h"
#include "api/handles.h"
#include "core/parallel.h"
#include "cycles/half_renders.h"
#include "cycles/output_layout.h"
#include "quality/metrics.h"
#include "quality/preview.h"

using namespace lf::api;

const lf::Image& LFPassSetImpl::rgb(int layer, lf::Pass pass) {
    const lf::ViewLayerPasses& lp = layers.at(size_t(layer));
    if (pass == lf::Pass::None) pass = lp.has(lf::Pass::NoisyImage) ? lf::Pass::NoisyImage : lf::Pass::Combined;
    auto it = cache.find({layer, pass});
    if (it != cache.end()) return it->second;
    if (!lp.has(pass)) throw io_error(file.path + ": no Combined pass in layer '" + lp.display_name() + "'");
    lf::Image im;
    lf::run_on_threads(threads, [&] { im = lf::load_pass(file, lp, pass, 3); });
    return cache[{layer, pass}] = std::move(im);
}

namespace lf::api {

LFPassSetImpl* check(LFPassSet p) {
    if (!p) throw invalid("pass set handle is NULL");
    return p;
}

}  // namespace lf::api

namespace {

// The output channels of every denoised view layer.
std::vector<lf::OutChannel> output_channels(const LFPassSetImpl& ps) {
    std::vector<lf::DenoisedViewLayer> layers;
    for (size_t i = 0; i < ps.layers.size(); ++i) {
        if (!ps.results[i]) continue;
        const lf::ViewLayerResult& r = *ps.results[i];
        lf::DenoisedViewLayer l{&ps.layers[i], r.plan.source, &r.denoised, &r.noisy, {}, {}};
        for (const auto& t : r.terms) {
            if (t.filtered && !t.estimate.empty()) l.terms.emplace_back(t.name, &t.estimate);
            if (t.filtered && !t.radius.empty()) l.radii.emplace_back(t.name, &t.radius);
        }
        layers.push_back(std::move(l));
    }
    return lf::output_channels(ps.file, layers);
}

int layer_index(const LFPassSetImpl* ps, int layer) {
    if (layer < 0 || size_t(layer) >= ps->layers.size())
        throw invalid("layer index " + std::to_string(layer) + " out of range (file has " +
                      std::to_string(ps->layers.size()) + " layers)");
    return layer;
}

lf::Image image_of(LFPassSetImpl* ps, int layer, const char* which) {
    const std::string w = which ? which : "";
    const auto& result = ps->results[size_t(layer)];
    if (w == "noisy") {
        if (!result) return ps->rgb(layer, lf::Pass::None);
        lf::Image rgb(result->noisy.width, result->noisy.height, 3);
        std::copy(result->noisy.data.begin(), result->noisy.data.begin() + long(rgb.data.size()), rgb.data.begin());
        return rgb;
    }
    if (w == "combined") return ps->rgb(layer, lf::Pass::Combined);
    if (w == "denoised") {
        if (!result)
            throw bad_op("layer '" + ps->layers[size_t(layer)].display_name() +
                         "' has not been denoised: execute a filter on the pass set first");
        return result->denoised;
    }
    if (w.rfind("radius ", 0) == 0) {  // regression's window per pixel, as grey: white is the widest
        if (!result)
            throw bad_op("layer '" + ps->layers[size_t(layer)].display_name() +
                         "' has not been denoised: execute a filter on the pass set first");
        const std::string pass = w.substr(7);
        for (const auto& t : result->terms) {
            if (t.name != pass || t.radius.empty()) continue;
            const float widest = *std::max_element(t.radius.data.begin(), t.radius.data.end());
            lf::Image rgb(t.radius.width, t.radius.height, 3);
            for (int c = 0; c < 3; ++c)
                for (size_t i = 0; i < rgb.pixels(); ++i) rgb.plane(c)[i] = widest > 0 ? t.radius.data[i] / widest : 0.0f;
            return rgb;
        }
        throw invalid("no window per pixel for '" + pass + "': regression chooses one on two halves, with passes 1");
    }
    throw invalid("which must be \"noisy\", \"denoised\", \"combined\" or \"radius <Pass>\", got \"" + w + "\"");
}

// The reference's view layer of the same name and view as `layer`, else its first.
int matching_layer(const LFPassSetImpl* ps, const LFPassSetImpl* ref, int layer) {
    int rl = 0;
    for (size_t i = 0; i < ref->layers.size(); ++i)
        if (ref->layers[i].layer == ps->layers[size_t(layer)].layer && ref->layers[i].view == ps->layers[size_t(layer)].view)
            rl = int(i);
    return rl;
}

// An output must not replace the render it is made from (either half of two).
void refuse_input(const LFPassSetImpl& ps, const std::string& path) {
    for (const lf::ExrFile* f = &ps.file; f; f = f->second_half.get())
        if (lf::same_file(path, f->path) || path == f->path)
            throw invalid(path + ": is the input render; refusing to overwrite it");
}

LFPassSet pass_set_of(lf::ExrFile file) {
    auto ps = std::make_unique<LFPassSetImpl>();
    ps->file = std::move(file);
    ps->layers = ps->file.layers();
    ps->results.resize(ps->layers.size());
    return ps.release();
}

}  // namespace

extern "C" {

LFPassSet lfReadPassSet(const char* path, int64_t maxPixels) {
    return guarded([&]() -> LFPassSet {
        if (!path || !*path) throw invalid("path is empty");
        return pass_set_of(lf::open_exr(path, maxPixels > 0 ? maxPixels : lf::kDefaultMaxPixels));
    }, LFPassSet(nullptr));
}

LFPassSet lfReadPassSetHalves(const char* pathA, const char* pathB, int64_t maxPixels) {
    return guarded([&]() -> LFPassSet {
        if (!pathA || !*pathA || !pathB || !*pathB) throw invalid("a half's path is empty");
        return pass_set_of(lf::open_exr_halves(pathA, pathB, maxPixels > 0 ? maxPixels : lf::kDefaultMaxPixels));
    }, LFPassSet(nullptr));
}

void lfCheckPassSetWholeRender(LFPassSet p, const char* path, int64_t maxPixels) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        if (!path || !*path) throw invalid("the whole render's path is empty");
        const lf::ExrFile full = lf::open_exr(path, maxPixels > 0 ? maxPixels : lf::kDefaultMaxPixels);
        lf::check_whole_render(ps->file, full);
    });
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
        if (n == "channelCount") return int(ps->file.channels.size());
        if (n == "denoised") {
            for (const auto& r : ps->results)
                if (r) return 1;
            return 0;
        }
        throw invalid("unknown pass set value '" + n + "' (known: width, height, layerCount, channelCount, denoised)");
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

void lfSetPassSetString(LFPassSet p, const char* name, const char* value) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        const std::string n = name ? name : "", v = value ? value : "";
        if (n == "settings") {
            std::lock_guard<std::mutex> lock(ps->mutex);
            ps->write_options.settings = v;
            return;
        }
        if (n != "compression") throw invalid("unknown pass set string '" + n + "' (known: compression, settings)");
        static const std::pair<const char*, lf::ExrCompression> kinds[] = {
            {"input", lf::ExrCompression::Input}, {"none", lf::ExrCompression::None}, {"rle", lf::ExrCompression::Rle},
            {"zips", lf::ExrCompression::Zips}, {"zip", lf::ExrCompression::Zip}, {"piz", lf::ExrCompression::Piz}};
        for (const auto& [word, kind] : kinds)
            if (v == word) {
                std::lock_guard<std::mutex> lock(ps->mutex);
                ps->write_options.compression = kind;
                return;
            }
        throw invalid("compression '" + v + "' is not one of input, none, rle, zips, zip, piz (all lossless)");
    });
}

void lfSetPassSetInt(LFPassSet p, const char* name, int value) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        const std::string n = name ? name : "";
        std::lock_guard<std::mutex> lock(ps->mutex);
        if (n == "threads") {
            if (value < 0) throw invalid("threads " + std::to_string(value) + " is negative");
            ps->threads = value;
        } else if (n == "zipLevel") {
            if (value < 0 || value > 12) throw invalid("zipLevel " + std::to_string(value) + " is outside 0-12");
            ps->write_options.zip_level = value;
        } else {
            throw invalid("unknown pass set value '" + n + "' to set (known: threads, zipLevel)");
        }
    });
}

void lfSetPassSetProgressMonitorFunction(LFPassSet p, LFProgressMonitorFunction fn, void* user) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        std::lock_guard<std::mutex> lock(ps->mutex);
        ps->write_progress = {fn, user};
    });
}

void lfWritePassSet(LFPassSet p, const char* path) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        if (!path || !*path) throw invalid("output path is empty");
        std::lock_guard<std::mutex> lock(ps->mutex);
        refuse_input(*ps, path);
        const ApiProgress progress = ps->write_progress;
        lf::run_on_threads(ps->threads, [&] {
            lf::write_exr(path, ps->file, output_channels(*ps), progress.sink(), ps->write_options);
        });
    });
}

void lfWritePassSetPreview(LFPassSet p, const char* path, int layer, const char* which, const char* view) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        if (!path || !*path) throw invalid("preview path is empty");
        refuse_input(*ps, path);
        std::lock_guard<std::mutex> lock(ps->mutex);
        lf::write_preview(path, image_of(ps, layer_index(ps, layer), which), view && *view ? view : "Standard");
    });
}

void lfComparePassSet(LFPassSet p, LFPassSet reference, int layer, const char* which, LFMetrics* metrics) {
    guarded_void([&] {
        LFPassSetImpl* ps = check(p);
        LFPassSetImpl* ref = check(reference);
        if (!metrics) throw invalid("metrics pointer is NULL");
        std::lock_guard<std::mutex> lock(ps->mutex);
        const lf::Image x = image_of(ps, layer_index(ps, layer), which);
        if (ref->layers.empty()) throw io_error(ref->file.path + ": no Combined pass (nor R, G, B channels)");
        std::lock_guard<std::mutex> lock2(ref->mutex);
        const lf::Image& r = ref->rgb(matching_layer(ps, ref, layer), lf::Pass::Combined);
        if (!x.same_size(r))
            throw io_error(ref->file.path + ": reference is " + std::to_string(r.width) + "x" + std::to_string(r.height) +
                           " but the render is " + std::to_string(x.width) + "x" + std::to_string(x.height));
        metrics->relmse = lf::relmse(x, r);
        metrics->relmseTrim = lf::relmse(x, r, 0.001);
        metrics->psnr = lf::psnr(x, r);
        metrics->ssim = lf::ssim(x, r);
        metrics->relmseLowFreq = lf::relmse_low_frequency(x, r);
        metrics->bias = lf::bias(x, image_of(ps, layer, "noisy"));
    });
}

double lfComparePassSetChange(LFPassSet previous, LFPassSet current, LFPassSet referencePrevious,
                              LFPassSet referenceCurrent, int layer, const char* which) {
    return guarded([&] {
        LFPassSetImpl* frames[2] = {check(previous), check(current)};
        LFPassSetImpl* refs[2] = {check(referencePrevious), check(referenceCurrent)};
        lf::Image x[2], r[2];
        for (int k = 0; k < 2; ++k) {
            {
                std::lock_guard<std::mutex> lock(frames[k]->mutex);
                x[k] = image_of(frames[k], layer_index(frames[k], layer), which);
            }
            if (refs[k]->layers.empty()) throw io_error(refs[k]->file.path + ": no Combined pass (nor R, G, B channels)");
            std::lock_guard<std::mutex> lock(refs[k]->mutex);
            r[k] = refs[k]->rgb(matching_layer(frames[k], refs[k], layer), lf::Pass::Combined);
            if (!x[k].same_size(r[k]))
                throw io_error(refs[k]->file.path + ": reference is " + std::to_string(r[k].width) + "x" +
                               std::to_string(r[k].height) + " but the render is " + std::to_string(x[k].width) + "x" +
                               std::to_string(x[k].height));
        }
        if (!x[0].same_size(x[1])) throw io_error(frames[1]->file.path + ": not the size of the previous frame");
        return lf::relmse_of_change(x[0], x[1], r[0], r[1]);
    }, -1.0);
}

}  // extern "C"
