// What libfilter asks of OpenImageIO: the EXRs OpenEXR Core does not read chunk by chunk
// (tiled or deep parts, several parts written as one) and PNG previews.
//
// OpenImageIO pulls in some 250 libraries (its codecs), and loading and relocating them costs a
// quarter of a second and about 100 MiB of resident memory in every process, whether a file
// needs them or not. So this part lives in a module of its own, libfilter_oiio.so, which
// libfilter opens (dlopen) the first time a file needs it; a Cycles render, one scanline part,
// never does.
//
// The module is built with libfilter and found beside it (or in the build tree, for the
// tests). Its functions catch everything and report failure as text: no exception crosses
// the boundary.
#pragma once

#include <OpenImageIO/typedesc.h>

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace lf {

/// A plane the module writes: a channel of the input replaced, or one added after them.
struct OiioPlane {
    std::string name;
    const float* plane = nullptr;  // width x height floats
    OIIO::TypeDesc format;
};

/// One channel the module reads: channel `name` of part `part` into `plane`.
struct OiioRead {
    int part = 0;
    std::string name;
    float* plane = nullptr;  // width x height floats
};

struct OiioModule {
    /// Reads `channels` of the EXR at `path`, whose parts are width x height, in strips of rows.
    bool (*read_channels)(const std::string& path, int width, int height, const std::vector<OiioRead>& channels,
                          std::string& error);
    /// Writes every channel of every part of the EXR at `src` into one scanline part at `tmp`,
    /// with the input's header, `attributes` (string attributes set over it) and `planes`.
    bool (*write_exr)(const std::string& src, const std::string& tmp, const std::vector<OiioPlane>& planes,
                      const std::vector<std::pair<std::string, std::string>>& attributes,
                      const std::function<void(double)>& progress, std::string& error);
    /// Writes an 8-bit RGB image (interleaved, width x height) as a PNG at `path`.
    bool (*write_png)(const std::string& path, int width, int height, const unsigned char* rgb, std::string& error);
};

/// The module's symbol: a function returning the table.
constexpr const char* kOiioModuleSymbol = "lf_oiio_module_v1";
constexpr const char* kOiioModuleFile = "libfilter_oiio.so";

/// The module, opened at the first call. Throws Error (Io) naming the paths tried and what
/// the loader said, where it cannot be opened; `why` says what needed it.
const OiioModule& oiio_module(const std::string& why);

}  // namespace lf
