// Reading and writing Cycles multilayer EXRs: headers, and the pixels of scanline files,
// through OpenEXR Core, every chunk on its own thread (exr_chunks.h); the pixels of tiled
// files, and outputs of several input parts, through OpenImageIO in strips (oiio_module.h).
// The file stays open from open_exr() on, so a file replaced under its name while it is
// denoised is read as it was opened, never mixed (the OpenImageIO path opens it again).
#pragma once

#include <OpenImageIO/typedesc.h>

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"
#include "core/progress.h"
#include "core/value_scan.h"
#include "cycles/exr_chunks.h"
#include "cycles/pass_names.h"

namespace lf {

struct ExrChannel {
    std::string name;       // full name as written
    ChannelName parsed;
    int subimage = 0;       // part of a multi-part file
    int index = 0;          // channel index within that part, as Core lists them (sorted)
    OIIO::TypeDesc format;  // HALF, FLOAT or UINT
};

struct ExrFile {
    std::string path;
    int width = 0, height = 0;
    std::vector<ExrChannel> channels;
    int parts = 0;
    /// Part 0's header attributes that read as text, in file order.
    std::vector<std::pair<std::string, std::string>> header;
    /// The open file, where every part is a scanline image; null where OpenImageIO reads the
    /// pixels (tiled or deep parts).
    std::shared_ptr<const ExrChunkReader> chunks;
    /// Half B of a render read as two halves (open_exr_halves): this file is half A, and every
    /// read and write of its pixels gives the whole render (half_renders.h).
    std::shared_ptr<const ExrFile> second_half;
    /// Header attributes this file gives, and writes, in place of its own (two halves: the
    /// whole render's sample counts).
    std::vector<std::pair<std::string, std::string>> attribute_overrides;

    /// The view layers (and views) found, each with its passes, in file order.
    std::vector<ViewLayerPasses> layers() const;
    /// A header attribute as text ("" if absent), e.g. "cycles.ViewLayer.samples"; an
    /// attribute override first.
    std::string attribute(const std::string& name) const;
    /// The same from the file's own header, overrides aside.
    std::string header_attribute(const std::string& name) const;
};

/// Default limit on width x height, checked before any pixel is allocated.
constexpr long long kDefaultMaxPixels = 1ll << 28;

/// Reads the header of every part. Throws Error naming the file and the problem: missing,
/// not an EXR, no channels, parts of different sizes, over `max_pixels`.
ExrFile open_exr(const std::string& path, long long max_pixels = kDefaultMaxPixels);

/// Opens two half renders (half_renders.h) as one file: half A's header (with the whole
/// render's sample counts) and path, with half B as its second_half. Throws Error naming the files where they are not two halves of one
/// render (check_halves).
ExrFile open_exr_halves(const std::string& path_a, const std::string& path_b, long long max_pixels = kDefaultMaxPixels);

/// Decodes the channels with these indices (into ExrFile::channels) as planar floats; channel
/// k of the result is indices[k]. An index of -1 gives a plane of zeros.
Image read_channels(const ExrFile& file, const std::vector<int>& indices);
/// The same into planes of width x height floats (planes[k] receives indices[k]; a plane for
/// an index of -1 is left as it is). If `scans` is given, each plane is scanned as it is
/// decoded (scan_values: NaN/Inf counted, denormals flushed, peak) into (*scans)[k].
void read_channels(const ExrFile& file, const std::vector<int>& indices, const std::vector<float*>& planes,
                   std::vector<ValueScan>* scans = nullptr);
/// The same for a file of two halves: planes[k] receives the whole render, and diffs[k], where
/// diffs is given and diffs[k] is not null, the halves' difference (A - B) / 2.
void read_halves(const ExrFile& file, const std::vector<int>& indices, const std::vector<float*>& planes,
                 const std::vector<float*>& diffs, std::vector<ValueScan>* scans = nullptr);

/// A plane to write, replacing the input channel of the same name or added after the others.
struct OutChannel {
    std::string name;
    const float* plane;
    OIIO::TypeDesc format;
};

/// How an output is written.
struct WriteOptions {
    ExrCompression compression = ExrCompression::Input;  // lossless; Input keeps the input's
    int zip_level = 0;                                   // ZIP and ZIPS: 0 fastest; 1-12 libdeflate's levels
    std::string settings;  // if set, written as the string attribute kSettingsAttribute
};

/// The header attribute that records what made a denoised file (the caller's text), so a
/// later run can tell an output made with the same settings.
constexpr const char* kSettingsAttribute = "cyclesFilter.settings";

/// Writes every channel and header attribute of `src`, with `planes` replacing or adding
/// channels, to `path` through a temporary file renamed into place on success. On failure
/// nothing is left at `path` (an existing file there is kept) and Error is thrown.
void write_exr(const std::string& path, const ExrFile& src, const std::vector<OutChannel>& planes,
               const ProgressSink& progress = {}, const WriteOptions& options = {});

/// True if the two paths name the same file (also through links); false if either is missing.
bool same_file(const std::string& a, const std::string& b);

/// Renames `tmp` onto `path` (atomic on one file system); removes `tmp` and throws on failure.
void commit_file(const std::string& tmp, const std::string& path);
/// A temporary name beside `path`, unique to this process and call.
std::string temp_path_for(const std::string& path);

}  // namespace lf
