// Scanline EXR pixels chunk by chunk through the OpenEXR Core library (openexr.h).
//
// OpenEXR stores a scanline image as chunks of 1 to 32 rows, each compressed on its own. Core
// decodes and encodes any chunk independently of the others, so the callers here run whole
// images over every core, straight between the file and planar float planes, with no copy
// through an interleaved buffer.
//
// Shared rules:
// - Chunk k holds rows [k * lines_per_chunk, ...) of the part's data window. A channel's
//   target or source is a pointer to the chunk's first row; rows follow at `width` floats.
// - Channels are indexed as the file stores them (sorted by name); see channel_names().
// - Errors throw lf::Error naming the file and what Core reported.
// - decode() and encode() may run on any number of threads at once; write() takes the
//   chunks in order, on one thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace lf {

/// The pixel type of one channel in a file.
enum class ExrPixel { Uint, Half, Float };

/// One channel of a part, as the file lays it out.
struct ExrChunkChannel {
    std::string name;
    ExrPixel type = ExrPixel::Float;
};

/// A file opened for reading chunks.
class ExrChunkReader {
public:
    /// Opens `path`; throws Error if Core cannot read its header.
    explicit ExrChunkReader(const std::string& path);
    ~ExrChunkReader();
    ExrChunkReader(const ExrChunkReader&) = delete;
    ExrChunkReader& operator=(const ExrChunkReader&) = delete;

    int parts() const;
    /// True if `part` is a flat scanline image (not tiled, not deep).
    bool scanline(int part) const;
    int width(int part) const;
    int height(int part) const;
    int lines_per_chunk(int part) const;
    int chunk_count(int part) const;
    const std::vector<ExrChunkChannel>& channels(int part) const;
    /// The header attributes of `part` that read as text, in file order: strings as they are,
    /// ints and floats printed; other types are left out.
    std::vector<std::pair<std::string, std::string>> text_attributes(int part) const;

    /// Decodes chunk `chunk` of `part`, converting to float. rows[c] receives channel c; a null
    /// rows[c] skips it. rows.size() must equal channels(part).size().
    void decode(int part, int chunk, const std::vector<float*>& rows) const;

    struct Impl;

private:
    friend class ExrChunkWriter;
    std::unique_ptr<Impl> impl_;
};

/// Lossless EXR compressions an output may be written with.
enum class ExrCompression { Input, None, Rle, Zips, Zip, Piz };

/// A one-part scanline file being written to `path`.
class ExrChunkWriter {
public:
    /// Starts `path` with `channels`, the size, line order and every header attribute of
    /// part `part` of `header_from`, and `compression` (Input: that part's own; a lossy one
    /// becomes ZIP). `zip_level` for ZIP and ZIPS: 0, the fastest (exr_zip.h); 1-12,
    /// libdeflate's levels, from fast to smallest.
    /// `extra`: string attributes to set, replacing the input's of the same name.
    ExrChunkWriter(const std::string& path, const ExrChunkReader& header_from, int part,
                   const std::vector<ExrChunkChannel>& channels, ExrCompression compression, int zip_level = 0,
                   const std::vector<std::pair<std::string, std::string>>& extra = {});
    ~ExrChunkWriter();
    ExrChunkWriter(const ExrChunkWriter&) = delete;
    ExrChunkWriter& operator=(const ExrChunkWriter&) = delete;

    int lines_per_chunk() const;
    int chunk_count() const;
    /// The channels in the order the file stores them (src of encode() follows it).
    const std::vector<ExrChunkChannel>& channel_names() const;

    /// Encodes chunk `chunk` from rows[c] (float; converted to each channel's type).
    std::vector<uint8_t> encode(int chunk, const std::vector<const float*>& rows) const;
    /// Writes an encoded chunk; chunks must come in order 0, 1, 2, ...
    void write(int chunk, const std::vector<uint8_t>& bytes);
    /// Finishes the file; throws if it cannot be completed (a full disk shows here at the latest).
    void finish();

    struct Impl;

private:
    std::unique_ptr<Impl> impl_;
};

}  // namespace lf
