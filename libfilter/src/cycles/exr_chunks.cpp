#include "cycles/exr_chunks.h"

#include "core/error.h"
#include "cycles/exr_zip.h"

#include <Imath/half.h>

#include <openexr.h>
#include <tbb/enumerable_thread_specific.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <map>

namespace lf {
namespace {

// Core reports the details of an error through a callback on the failing thread; the
// result code alone says little ("corrupt chunk"), so keep the last message per thread.
thread_local std::string t_last_message;

void keep_message(exr_const_context_t, exr_result_t, const char* msg) { t_last_message = msg ? msg : ""; }

exr_context_initializer_t initializer() {
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = keep_message;
    init.flags = EXR_CONTEXT_FLAG_SILENT_HEADER_PARSE;
    return init;
}

[[noreturn]] void fail(const std::string& path, const std::string& what, exr_result_t rv) {
    std::string msg = t_last_message.empty() ? exr_get_default_error_message(rv) : t_last_message;
    t_last_message.clear();
    throw Error(Error::Kind::Io, path + ": " + what + " (" + msg + ")");
}

void check(exr_result_t rv, const std::string& path, const char* what) {
    if (rv != EXR_ERR_SUCCESS) fail(path, what, rv);
}

ExrPixel pixel_of(exr_pixel_type_t t) {
    return t == EXR_PIXEL_HALF ? ExrPixel::Half : t == EXR_PIXEL_UINT ? ExrPixel::Uint : ExrPixel::Float;
}

exr_pixel_type_t core_pixel(ExrPixel t) {
    return t == ExrPixel::Half ? EXR_PIXEL_HALF : t == ExrPixel::Uint ? EXR_PIXEL_UINT : EXR_PIXEL_FLOAT;
}

struct PartInfo {
    bool scanline = false;
    bool own_codec = false;  // ZIP, ZIPS or none, every channel sampled at every pixel: exr_zip.h
    exr_compression_t compression = EXR_COMPRESSION_NONE;
    int x0 = 0, y0 = 0, width = 0, height = 0, lines = 1, chunks = 0;
    std::vector<ExrChunkChannel> channels;
};

size_t bytes_of(ExrPixel t) { return t == ExrPixel::Half ? 2 : 4; }

size_t packed_row_bytes(const PartInfo& p) {
    size_t n = 0;
    for (const ExrChunkChannel& c : p.channels) n += size_t(p.width) * bytes_of(c.type);
    return n;
}

// A chunk's packed bytes, as OpenEXR lays them out: row by row, and in each row every
// channel's values in turn, little-endian (as x86-64 holds them).
void unpack_rows(const uint8_t* in, const PartInfo& p, int rows, const std::vector<float*>& dst) {
    const size_t W = size_t(p.width);
    for (int r = 0; r < rows; ++r)
        for (size_t c = 0; c < p.channels.size(); ++c) {
            const ExrPixel t = p.channels[c].type;
            if (float* o = dst[c] ? dst[c] + size_t(r) * W : nullptr) {
                if (t == ExrPixel::Float) {
                    std::memcpy(o, in, W * 4);
                } else if (t == ExrPixel::Half) {
                    for (size_t x = 0; x < W; ++x) {
                        uint16_t h;
                        std::memcpy(&h, in + 2 * x, 2);
                        o[x] = imath_half_to_float(h);
                    }
                } else {
                    for (size_t x = 0; x < W; ++x) {
                        uint32_t u;
                        std::memcpy(&u, in + 4 * x, 4);
                        o[x] = float(u);
                    }
                }
            }
            in += W * bytes_of(t);
        }
}

void pack_rows(const std::vector<const float*>& src, const PartInfo& p, int rows, uint8_t* out) {
    const size_t W = size_t(p.width);
    for (int r = 0; r < rows; ++r)
        for (size_t c = 0; c < p.channels.size(); ++c) {
            const ExrPixel t = p.channels[c].type;
            const float* s = src[c] + size_t(r) * W;
            if (t == ExrPixel::Float) {
                std::memcpy(out, s, W * 4);
            } else if (t == ExrPixel::Half) {
                for (size_t x = 0; x < W; ++x) {
                    const uint16_t h = imath_float_to_half(s[x]);
                    std::memcpy(out + 2 * x, &h, 2);
                }
            } else {
                for (size_t x = 0; x < W; ++x) {
                    const uint32_t u = s[x] > 0.0f ? uint32_t(s[x]) : 0u;
                    std::memcpy(out + 4 * x, &u, 4);
                }
            }
            out += W * bytes_of(t);
        }
}

PartInfo read_part(exr_context_t ctx, int part, const std::string& path) {
    PartInfo p;
    exr_storage_t storage;
    check(exr_get_storage(ctx, part, &storage), path, "cannot read the part's storage");
    exr_attr_box2i_t dw;
    check(exr_get_data_window(ctx, part, &dw), path, "cannot read the data window");
    p.x0 = dw.min.x;
    p.y0 = dw.min.y;
    p.width = dw.max.x - dw.min.x + 1;
    p.height = dw.max.y - dw.min.y + 1;
    p.scanline = storage == EXR_STORAGE_SCANLINE;
    if (p.scanline) {
        check(exr_get_scanlines_per_chunk(ctx, part, &p.lines), path, "cannot read the chunk size");
        p.chunks = (p.height + p.lines - 1) / p.lines;
    }
    check(exr_get_compression(ctx, part, &p.compression), path, "cannot read the compression");
    const exr_attr_chlist_t* list = nullptr;
    check(exr_get_channels(ctx, part, &list), path, "cannot read the channel list");
    bool every_pixel = true;
    for (int c = 0; c < list->num_channels; ++c) {
        const exr_attr_chlist_entry_t& e = list->entries[c];
        p.channels.push_back({std::string(e.name.str, size_t(e.name.length)), pixel_of(e.pixel_type)});
        every_pixel = every_pixel && e.x_sampling == 1 && e.y_sampling == 1;
    }
    p.own_codec = p.scanline && every_pixel &&
                  (p.compression == EXR_COMPRESSION_ZIP || p.compression == EXR_COMPRESSION_ZIPS ||
                   p.compression == EXR_COMPRESSION_NONE);
    return p;
}

}  // namespace

struct ExrChunkReader::Impl {
    std::string path;
    exr_context_t ctx = nullptr;
    std::vector<PartInfo> parts;
    // One decode pipeline per thread and part: Core keeps its buffers between chunks, which
    // spares a fresh (page-faulting) allocation of every chunk's buffers.
    mutable tbb::enumerable_thread_specific<std::map<int, exr_decode_pipeline_t>> pipes;

    ~Impl() {
        for (auto& m : pipes)
            for (auto& [part, pipe] : m) exr_decoding_destroy(ctx, &pipe);
        if (ctx) exr_finish(&ctx);
    }
};

ExrChunkReader::ExrChunkReader(const std::string& path) : impl_(std::make_unique<Impl>()) {
    impl_->path = path;
    const exr_context_initializer_t init = initializer();
    check(exr_start_read(&impl_->ctx, path.c_str(), &init), path, "cannot open for reading");
    int n = 0;
    check(exr_get_count(impl_->ctx, &n), path, "cannot count the parts");
    for (int p = 0; p < n; ++p) impl_->parts.push_back(read_part(impl_->ctx, p, path));
}

ExrChunkReader::~ExrChunkReader() = default;

int ExrChunkReader::parts() const { return int(impl_->parts.size()); }
bool ExrChunkReader::scanline(int part) const { return impl_->parts.at(size_t(part)).scanline; }
int ExrChunkReader::width(int part) const { return impl_->parts.at(size_t(part)).width; }
int ExrChunkReader::height(int part) const { return impl_->parts.at(size_t(part)).height; }
int ExrChunkReader::lines_per_chunk(int part) const { return impl_->parts.at(size_t(part)).lines; }
int ExrChunkReader::chunk_count(int part) const { return impl_->parts.at(size_t(part)).chunks; }
const std::vector<ExrChunkChannel>& ExrChunkReader::channels(int part) const {
    return impl_->parts.at(size_t(part)).channels;
}

std::vector<std::pair<std::string, std::string>> ExrChunkReader::text_attributes(int part) const {
    std::vector<std::pair<std::string, std::string>> out;
    int32_t count = 0;
    check(exr_get_attribute_count(impl_->ctx, part, &count), impl_->path, "cannot read the header");
    for (int32_t i = 0; i < count; ++i) {
        const exr_attribute_t* a = nullptr;
        if (exr_get_attribute_by_index(impl_->ctx, part, EXR_ATTR_LIST_FILE_ORDER, i, &a) != EXR_ERR_SUCCESS || !a)
            continue;
        std::string value;
        if (a->type == EXR_ATTR_STRING && a->string)
            value.assign(a->string->str ? a->string->str : "", size_t(std::max(0, a->string->length)));
        else if (a->type == EXR_ATTR_INT)
            value = std::to_string(a->i);
        else if (a->type == EXR_ATTR_FLOAT || a->type == EXR_ATTR_DOUBLE) {
            char buf[32];
            std::snprintf(buf, sizeof buf, "%.9g", a->type == EXR_ATTR_FLOAT ? double(a->f) : a->d);
            value = buf;
        } else {
            continue;
        }
        out.emplace_back(std::string(a->name, a->name_length), std::move(value));
    }
    return out;
}

void ExrChunkReader::decode(int part, int chunk, const std::vector<float*>& rows) const {
    const PartInfo& p = impl_->parts.at(size_t(part));
    const std::string& path = impl_->path;
    exr_chunk_info_t info;
    check(exr_read_scanline_chunk_info(impl_->ctx, part, p.y0 + chunk * p.lines, &info), path,
          "cannot read pixels, truncated or corrupt file");
    if (p.own_codec) {
        thread_local std::vector<uint8_t> stored, packed;
        stored.resize(info.packed_size);
        packed.resize(info.unpacked_size);
        check(exr_read_chunk(impl_->ctx, part, &info, stored.data()), path, "cannot read pixels, truncated or corrupt file");
        if (info.unpacked_size != uint64_t(info.height) * packed_row_bytes(p) ||
            !zip_decompress(stored.data(), stored.size(), packed.data(), packed.size()))
            fail(path, "cannot read pixels, truncated or corrupt file", EXR_ERR_CORRUPT_CHUNK);
        unpack_rows(packed.data(), p, info.height, rows);
        return;
    }
    // Initialised where it stays: a pipeline of up to five channels points into itself.
    auto& mine = impl_->pipes.local();
    auto [it, fresh] = mine.try_emplace(part);
    if (fresh) {
        it->second = EXR_DECODE_PIPELINE_INITIALIZER;
        const exr_result_t rv = exr_decoding_initialize(impl_->ctx, part, &info, &it->second);
        if (rv != EXR_ERR_SUCCESS) {
            mine.erase(it);
            fail(path, "cannot decode pixels", rv);
        }
    } else {
        check(exr_decoding_update(impl_->ctx, part, &info, &it->second), path, "cannot decode pixels");
    }
    exr_decode_pipeline_t& pipe = it->second;
    for (int c = 0; c < pipe.channel_count; ++c) {
        exr_coding_channel_info_t& ch = pipe.channels[c];
        ch.decode_to_ptr = reinterpret_cast<uint8_t*>(rows.at(size_t(c)));
        ch.user_pixel_stride = int32_t(sizeof(float));
        ch.user_line_stride = int32_t(sizeof(float)) * p.width;
        ch.user_data_type = EXR_PIXEL_FLOAT;
        ch.user_bytes_per_element = sizeof(float);
    }
    check(exr_decoding_choose_default_routines(impl_->ctx, part, &pipe), path, "cannot decode pixels");
    check(exr_decoding_run(impl_->ctx, part, &pipe), path, "cannot read pixels, truncated or corrupt file");
}

struct ExrChunkWriter::Impl {
    std::string path;
    exr_context_t ctx = nullptr;
    int part = 0;
    PartInfo info;
    int deflate_level = 0;  // zip_compress' level: 0 is ISA-L's fast one
    mutable tbb::enumerable_thread_specific<std::pair<bool, exr_encode_pipeline_t>> pipes;

    ~Impl() {
        for (auto& [live, pipe] : pipes)
            if (live) exr_encoding_destroy(ctx, &pipe);
        if (ctx) exr_finish(&ctx);
    }
};

namespace {

exr_compression_t chosen_compression(ExrCompression c, exr_compression_t input) {
    switch (c) {
        case ExrCompression::None: return EXR_COMPRESSION_NONE;
        case ExrCompression::Rle: return EXR_COMPRESSION_RLE;
        case ExrCompression::Zips: return EXR_COMPRESSION_ZIPS;
        case ExrCompression::Zip: return EXR_COMPRESSION_ZIP;
        case ExrCompression::Piz: return EXR_COMPRESSION_PIZ;
        case ExrCompression::Input: break;
    }
    // The denoised channels are new data: never write them lossily.
    const bool lossless = input == EXR_COMPRESSION_NONE || input == EXR_COMPRESSION_RLE ||
                          input == EXR_COMPRESSION_ZIPS || input == EXR_COMPRESSION_ZIP ||
                          input == EXR_COMPRESSION_PIZ;
    return lossless ? input : EXR_COMPRESSION_ZIP;
}

// The encoder hands over each compressed chunk instead of writing it, so chunks can be
// compressed on many threads and written in order on one.
exr_result_t keep_chunk(exr_encode_pipeline_t* pipe) {
    auto* out = static_cast<std::vector<uint8_t>*>(pipe->encoding_user_data);
    const auto* bytes = static_cast<const uint8_t*>(pipe->compressed_buffer);
    out->assign(bytes, bytes + pipe->compressed_bytes);
    return EXR_ERR_SUCCESS;
}

}  // namespace

ExrChunkWriter::ExrChunkWriter(const std::string& path, const ExrChunkReader& header_from, int part,
                               const std::vector<ExrChunkChannel>& channels, ExrCompression compression,
                               int zip_level, const std::vector<std::pair<std::string, std::string>>& extra)
    : impl_(std::make_unique<Impl>()) {
    impl_->path = path;
    exr_context_t in = header_from.impl_->ctx;
    const exr_context_initializer_t init = initializer();
    check(exr_start_write(&impl_->ctx, path.c_str(), EXR_WRITE_FILE_DIRECTLY, &init), path, "cannot write");
    exr_context_t ctx = impl_->ctx;
    check(exr_set_longname_support(ctx, 1), path, "cannot write");  // Cycles' names pass 31 characters
    check(exr_add_part(ctx, "", EXR_STORAGE_SCANLINE, &impl_->part), path, "cannot write");
    for (const ExrChunkChannel& c : channels)
        if (exr_add_channel(ctx, impl_->part, c.name.c_str(), core_pixel(c.type), EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1) !=
            EXR_ERR_SUCCESS)
            fail(path, "cannot add channel '" + c.name + "'", EXR_ERR_INVALID_ARGUMENT);
    exr_compression_t input_compression = EXR_COMPRESSION_ZIP;
    check(exr_get_compression(in, part, &input_compression), header_from.impl_->path, "cannot read the compression");
    check(exr_set_compression(ctx, impl_->part, chosen_compression(compression, input_compression)), path,
          "cannot set the compression");
    check(exr_set_lineorder(ctx, impl_->part, EXR_LINEORDER_INCREASING_Y), path, "cannot set the line order");
    if (zip_level > 0) {
        check(exr_set_zip_compression_level(ctx, impl_->part, std::min(zip_level, 9)), path, "cannot set the zip level");
        impl_->deflate_level = std::min(zip_level, 12);
    }
    for (const auto& [name, value] : extra)
        check(exr_attr_set_string(ctx, impl_->part, name.c_str(), value.c_str()), path, "cannot set an attribute");
    // Everything else (windows, Blender's and Cycles' attributes) as the input has it.
    check(exr_copy_unset_attributes(ctx, impl_->part, in, part), path, "cannot copy the header");
    check(exr_write_header(ctx), path, "cannot write the header");
    impl_->info = read_part(ctx, impl_->part, path);
}

ExrChunkWriter::~ExrChunkWriter() = default;

int ExrChunkWriter::lines_per_chunk() const { return impl_->info.lines; }
int ExrChunkWriter::chunk_count() const { return impl_->info.chunks; }
const std::vector<ExrChunkChannel>& ExrChunkWriter::channel_names() const { return impl_->info.channels; }

std::vector<uint8_t> ExrChunkWriter::encode(int chunk, const std::vector<const float*>& rows) const {
    const PartInfo& p = impl_->info;
    exr_chunk_info_t info;
    check(exr_write_scanline_chunk_info(impl_->ctx, impl_->part, p.y0 + chunk * p.lines, &info), impl_->path,
          "cannot write");
    if (p.own_codec) {
        thread_local std::vector<uint8_t> packed;
        packed.resize(size_t(info.height) * packed_row_bytes(p));
        pack_rows(rows, p, info.height, packed.data());
        if (p.compression == EXR_COMPRESSION_NONE) return packed;
        return zip_compress(packed.data(), packed.size(), impl_->deflate_level);
    }
    auto& [live, pipe] = impl_->pipes.local();
    if (!live) {
        pipe = EXR_ENCODE_PIPELINE_INITIALIZER;
        check(exr_encoding_initialize(impl_->ctx, impl_->part, &info, &pipe), impl_->path, "cannot encode pixels");
        live = true;
    } else {
        check(exr_encoding_update(impl_->ctx, impl_->part, &info, &pipe), impl_->path, "cannot encode pixels");
    }
    for (int c = 0; c < pipe.channel_count; ++c) {
        exr_coding_channel_info_t& ch = pipe.channels[c];
        ch.encode_from_ptr = reinterpret_cast<const uint8_t*>(rows.at(size_t(c)));
        ch.user_pixel_stride = int32_t(sizeof(float));
        ch.user_line_stride = int32_t(sizeof(float)) * p.width;
        ch.user_data_type = EXR_PIXEL_FLOAT;
        ch.user_bytes_per_element = sizeof(float);
    }
    check(exr_encoding_choose_default_routines(impl_->ctx, impl_->part, &pipe), impl_->path, "cannot encode pixels");
    std::vector<uint8_t> bytes;
    pipe.encoding_user_data = &bytes;
    pipe.yield_until_ready_fn = nullptr;
    pipe.write_fn = keep_chunk;
    check(exr_encoding_run(impl_->ctx, impl_->part, &pipe), impl_->path, "cannot encode pixels");
    return bytes;
}

void ExrChunkWriter::write(int chunk, const std::vector<uint8_t>& bytes) {
    const PartInfo& p = impl_->info;
    check(exr_write_scanline_chunk(impl_->ctx, impl_->part, p.y0 + chunk * p.lines, bytes.data(), bytes.size()),
          impl_->path, "cannot write");
}

void ExrChunkWriter::finish() {
    for (auto& [live, pipe] : impl_->pipes)
        if (live) exr_encoding_destroy(impl_->ctx, &pipe), live = false;
    exr_context_t ctx = impl_->ctx;
    impl_->ctx = nullptr;
    check(exr_finish(&ctx), impl_->path, "cannot finish writing");
}

}  // namespace lf
