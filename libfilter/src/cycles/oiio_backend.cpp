// The OpenImageIO module (oiio_module.h): libfilter_oiio.so. Everything here is OpenImageIO
// and plain buffers; nothing of libfilter's own is linked in.
#include "cycles/oiio_module.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <memory>

namespace lf {
namespace {

std::string message(const std::string& m) {
    std::string s = m;
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    std::replace(s.begin(), s.end(), '\n', ' ');
    return s;
}

std::unique_ptr<OIIO::ImageInput> open(const std::string& path, std::string& error) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) error = "unreadable or truncated EXR (" + message(OIIO::geterror()) + ")";
    return in;
}

// Rows of a strip: at least 64, and whole tiles.
int strip_rows(const OIIO::ImageSpec& spec) {
    return spec.tile_height > 0 ? std::max(64, (64 / spec.tile_height + 1) * spec.tile_height) : 64;
}

// Reads rows [y0, y1) (relative to the data window) of channels [cb, ce) as interleaved float.
bool read_rows(OIIO::ImageInput& in, int sub, const OIIO::ImageSpec& spec, int y0, int y1, int cb, int ce,
               float* out) {
    if (spec.tile_width == 0)
        return in.read_scanlines(sub, 0, spec.y + y0, spec.y + y1, 0, cb, ce, OIIO::TypeFloat, out);
    return in.read_tiles(sub, 0, spec.x, spec.x + spec.width, spec.y + y0, spec.y + y1, 0, 1, cb, ce,
                         OIIO::TypeFloat, out);
}

// OpenEXR decompresses whole blocks of scanlines, every channel at once: each part is decoded
// once, over the range of channels that covers the wanted ones, in strips of rows (so the
// buffer stays small), and only the wanted planes are kept.
bool read_channels(const std::string& path, int width, int height, const std::vector<OiioRead>& channels,
                   std::string& error) try {
    auto in = open(path, error);
    if (!in) return false;
    const size_t W = size_t(width);
    for (int sub = 0; in->seek_subimage(sub, 0); ++sub) {
        const OIIO::ImageSpec spec = in->spec();
        std::vector<std::pair<int, float*>> wanted;  // (channel index, plane)
        for (const OiioRead& r : channels) {
            if (r.part != sub) continue;
            auto it = std::find(spec.channelnames.begin(), spec.channelnames.end(), r.name);
            if (it == spec.channelnames.end()) {
                error = "the file changed while it was being read (no channel " + r.name + ")";
                return false;
            }
            wanted.emplace_back(int(it - spec.channelnames.begin()), r.plane);
        }
        if (wanted.empty()) continue;
        if (spec.width != width || spec.height != height) {
            error = "the file changed while it was being read";
            return false;
        }
        int cb = spec.nchannels, ce = 0;
        for (auto [c, plane] : wanted) cb = std::min(cb, c), ce = std::max(ce, c + 1);
        const int nc = ce - cb, strip = strip_rows(spec);
        std::vector<float> buf(W * size_t(strip) * size_t(nc));
        for (int y0 = 0; y0 < height; y0 += strip) {
            const int y1 = std::min(height, y0 + strip);
            if (!read_rows(*in, sub, spec, y0, y1, cb, ce, buf.data())) {
                error = "cannot read pixels, truncated or corrupt file (" + message(in->geterror()) + ")";
                return false;
            }
            const size_t count = W * size_t(y1 - y0);
            for (auto [c, plane] : wanted) {
                float* dst = plane + size_t(y0) * W;
                for (size_t i = 0; i < count; ++i) dst[i] = buf[i * size_t(nc) + size_t(c - cb)];
            }
        }
    }
    return true;
} catch (const std::exception& e) {
    error = e.what();
    return false;
}

// Every input channel of every part in file order, then the added ones, in strips of rows.
bool write_exr(const std::string& src, const std::string& tmp, const std::vector<OiioPlane>& planes,
               const std::vector<std::pair<std::string, std::string>>& attributes,
               const std::function<void(double)>& progress, std::string& error) try {
    auto in = open(src, error);
    if (!in) return false;
    std::vector<OIIO::ImageSpec> specs;
    for (int sub = 0; in->seek_subimage(sub, 0); ++sub) specs.push_back(in->spec());
    if (specs.empty()) {
        error = "cannot read " + src;
        return false;
    }
    struct Slot { const float* plane = nullptr; };
    std::vector<Slot> slots;
    OIIO::ImageSpec spec = specs[0];
    spec.channelnames.clear();
    spec.channelformats.clear();
    spec.tile_width = spec.tile_height = spec.tile_depth = 0;
    spec.erase_attribute("oiio:subimages");
    for (const auto& [key, value] : attributes) spec.attribute(key, value);
    for (const OIIO::ImageSpec& s : specs)
        for (int c = 0; c < s.nchannels; ++c) {
            slots.push_back({});
            spec.channelnames.push_back(s.channelnames[size_t(c)]);
            spec.channelformats.push_back(s.channelformat(c));
        }
    for (const OiioPlane& p : planes) {
        auto it = std::find(spec.channelnames.begin(), spec.channelnames.end(), p.name);
        if (it != spec.channelnames.end()) {
            slots[size_t(it - spec.channelnames.begin())].plane = p.plane;
        } else {
            slots.push_back({p.plane});
            spec.channelnames.push_back(p.name);
            spec.channelformats.push_back(p.format);
        }
    }
    spec.nchannels = int(slots.size());
    spec.alpha_channel = spec.z_channel = -1;
    spec.format = OIIO::TypeFloat;
    if (std::all_of(spec.channelformats.begin(), spec.channelformats.end(),
                    [&](OIIO::TypeDesc t) { return t == spec.channelformats[0]; })) {
        spec.format = spec.channelformats[0];
        spec.channelformats.clear();
    }

    auto out = OIIO::ImageOutput::create("openexr");
    if (!out) {
        error = "OpenImageIO has no OpenEXR writer";
        return false;
    }
    if (!out->open(tmp, spec)) {
        error = "cannot write (" + message(out->geterror()) + ")";
        return false;
    }
    int strip = 64;
    for (const OIIO::ImageSpec& s : specs) strip = std::max(strip, strip_rows(s));
    const size_t W = size_t(spec.width);
    const int H = spec.height;
    std::vector<float> inbuf, outbuf(W * size_t(strip) * slots.size());
    for (int y0 = 0; y0 < H; y0 += strip) {
        const int y1 = std::min(H, y0 + strip);
        const size_t rows = size_t(y1 - y0);
        // Input channels of every part, interleaved per part, copied into their output slots.
        size_t base = 0;
        for (size_t sub = 0; sub < specs.size(); ++sub) {
            const int nc = specs[sub].nchannels;
            inbuf.resize(W * rows * size_t(nc));
            if (!in->seek_subimage(int(sub), 0) || !read_rows(*in, int(sub), specs[sub], y0, y1, 0, nc, inbuf.data())) {
                error = "cannot read pixels of " + src + ", truncated or corrupt file (" + message(in->geterror()) + ")";
                return false;
            }
            for (size_t p = 0; p < W * rows; ++p)
                for (int c = 0; c < nc; ++c) outbuf[p * slots.size() + base + size_t(c)] = inbuf[p * size_t(nc) + size_t(c)];
            base += size_t(nc);
        }
        for (size_t s = 0; s < slots.size(); ++s) {
            if (!slots[s].plane) continue;
            const float* pl = slots[s].plane + size_t(y0) * W;
            for (size_t p = 0; p < W * rows; ++p) outbuf[p * slots.size() + s] = pl[p];
        }
        if (!out->write_scanlines(spec.y + y0, spec.y + y1, 0, OIIO::TypeFloat, outbuf.data())) {
            error = "cannot write (" + message(out->geterror()) + ")";
            return false;
        }
        if (progress) progress(double(y1) / H);
    }
    if (!out->close()) {
        error = "cannot finish writing (" + message(out->geterror()) + ")";
        return false;
    }
    return true;
} catch (const std::exception& e) {
    error = e.what();
    return false;
}

bool write_png(const std::string& path, int width, int height, const unsigned char* rgb, std::string& error) try {
    auto out = OIIO::ImageOutput::create("png");
    const OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::UINT8);
    if (!out || !out->open(path, spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb) || !out->close()) {
        error = out ? message(out->geterror()) : "no PNG writer";
        return false;
    }
    return true;
} catch (const std::exception& e) {
    error = e.what();
    return false;
}

const OiioModule kModule{read_channels, write_exr, write_png};

}  // namespace
}  // namespace lf

extern "C" __attribute__((visibility("default"))) const lf::OiioModule* lf_oiio_module_v1() { return &lf::kModule; }
