// Header-only C++ wrapper over filter.h: RAII handles, typed set(), and errors as exceptions.
//
//   lf::PassSet in("render.exr");
//   lf::Filter f("bilateral");
//   f.setPassSet(in);
//   f.set("radius", 8);
//   f.commit();
//   f.execute();
//   in.write("render.denoised.exr");
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

#include "filter.h"

namespace lf {

/// A libfilter error: code() is the LFError, what() the one-line message.
class Exception : public std::runtime_error {
public:
    Exception(LFError code, const char* msg) : std::runtime_error(msg ? msg : "error"), code_(code) {}
    LFError code() const { return code_; }

private:
    LFError code_;
};

/// Throws the pending error of this thread, if any.
inline void checkError() {
    const char* msg = nullptr;
    const LFError e = lfGetError(&msg);
    if (e != LF_ERROR_NONE) throw Exception(e, msg);
}

class PassSet {
public:
    PassSet() = default;
    explicit PassSet(const std::string& path, int64_t maxPixels = 0)
        : h_(lfReadPassSet(path.c_str(), maxPixels)) { checkError(); }
    /// Two half renders of one frame as one pass set (lfReadPassSetHalves).
    static PassSet halves(const std::string& a, const std::string& b, int64_t maxPixels = 0) {
        PassSet p;
        p.h_ = lfReadPassSetHalves(a.c_str(), b.c_str(), maxPixels);
        checkError();
        return p;
    }
    /// Fails unless `path` is the whole render of these halves (lfCheckPassSetWholeRender).
    void checkWholeRender(const std::string& path, int64_t maxPixels = 0) const {
        lfCheckPassSetWholeRender(h_, path.c_str(), maxPixels);
        checkError();
    }
    PassSet(const PassSet& o) : h_(o.h_) { lfRetainPassSet(h_); }
    PassSet(PassSet&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
    PassSet& operator=(PassSet o) { std::swap(h_, o.h_); return *this; }
    ~PassSet() { lfReleasePassSet(h_); }

    LFPassSet handle() const { return h_; }
    int get(const char* name) const { int v = lfGetPassSetInt(h_, name); checkError(); return v; }
    int width() const { return get("width"); }
    int height() const { return get("height"); }
    int layerCount() const { return get("layerCount"); }
    std::string layerName(int i) const { const char* s = lfGetPassSetLayerName(h_, i); checkError(); return s; }
    std::string attribute(const std::string& n) const {
        const char* s = lfGetPassSetAttribute(h_, n.c_str()); checkError(); return s;
    }
    void set(const char* name, const std::string& v) { lfSetPassSetString(h_, name, v.c_str()); checkError(); }
    void set(const char* name, int v) { lfSetPassSetInt(h_, name, v); checkError(); }
    void setProgressMonitorFunction(LFProgressMonitorFunction fn, void* user) {
        lfSetPassSetProgressMonitorFunction(h_, fn, user); checkError();
    }
    void write(const std::string& path) const { lfWritePassSet(h_, path.c_str()); checkError(); }
    void writePreview(const std::string& path, int layer, const char* which, const char* view = "Standard") const {
        lfWritePassSetPreview(h_, path.c_str(), layer, which, view); checkError();
    }
    LFMetrics compare(const PassSet& ref, int layer, const char* which) const {
        LFMetrics m{};
        lfComparePassSet(h_, ref.h_, layer, which, &m);
        checkError();
        return m;
    }
    /// Flicker from `previous` to this frame against the reference's (lfComparePassSetChange).
    double compareChange(const PassSet& previous, const PassSet& refPrevious, const PassSet& ref, int layer,
                         const char* which) const {
        const double v = lfComparePassSetChange(previous.h_, h_, refPrevious.h_, ref.h_, layer, which);
        checkError();
        return v;
    }

private:
    LFPassSet h_ = nullptr;
};

class Filter {
public:
    explicit Filter(const std::string& type) : h_(lfNewFilter(type.c_str())) { checkError(); }
    Filter(const Filter& o) : h_(o.h_) { lfRetainFilter(h_); }
    Filter(Filter&& o) noexcept : h_(std::exchange(o.h_, nullptr)) {}
    Filter& operator=(Filter o) { std::swap(h_, o.h_); return *this; }
    ~Filter() { lfReleaseFilter(h_); }

    LFFilter handle() const { return h_; }
    void set(const char* n, int v) { lfSetFilterInt(h_, n, v); checkError(); }
    void set(const char* n, bool v) { set(n, int(v)); }
    void set(const char* n, float v) { lfSetFilterFloat(h_, n, v); checkError(); }
    void set(const char* n, double v) { set(n, float(v)); }
    void set(const char* n, const std::string& v) { lfSetFilterString(h_, n, v.c_str()); checkError(); }
    void set(const char* n, const char* v) { lfSetFilterString(h_, n, v); checkError(); }
    int getInt(const char* n) const { int v = lfGetFilterInt(h_, n); checkError(); return v; }
    float getFloat(const char* n) const { float v = lfGetFilterFloat(h_, n); checkError(); return v; }
    std::string getString(const char* n) const { const char* s = lfGetFilterString(h_, n); checkError(); return s; }
    void setImage(const char* n, float* data, int w, int h, int c) {
        lfSetFilterImage(h_, n, data, w, h, c); checkError();
    }
    void setPassSet(const PassSet& p) { lfSetFilterPassSet(h_, p.handle()); checkError(); }
    void setNeighbour(int offset, const PassSet& p) { lfSetFilterNeighbour(h_, offset, p.handle()); checkError(); }
    void unsetNeighbour(int offset) { lfSetFilterNeighbour(h_, offset, nullptr); checkError(); }
    void setProgressMonitorFunction(LFProgressMonitorFunction fn, void* user) {
        lfSetFilterProgressMonitorFunction(h_, fn, user); checkError();
    }
    void commit() { lfCommitFilter(h_); checkError(); }
    void execute() { lfExecuteFilter(h_); checkError(); }
    std::string report() const { const char* s = lfGetFilterReport(h_); checkError(); return s; }

private:
    LFFilter h_ = nullptr;
};

}  // namespace lf
