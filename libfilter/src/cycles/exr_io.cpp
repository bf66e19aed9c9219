#include "cycles/exr_io.h"

#include "core/error.h"
#include "core/parallel.h"
#include "cycles/half_renders.h"
#include "cycles/oiio_module.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace lf {
namespace {

Error io_error(const std::string& path, const std::string& what) {
    return Error(Error::Kind::Io, path + ": " + what);
}

// An Error's message without a leading "<path>: " (to name another file instead).
std::string without_path(const Error& e, const std::string& path) {
    const std::string why = e.what();
    return why.rfind(path + ": ", 0) == 0 ? why.substr(path.size() + 2) : why;
}

// Refuses what is plainly not an EXR before Core parses it, with the reason.
void check_exr_file(const std::string& path) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0) throw io_error(path, std::string(std::strerror(errno)));
    if (S_ISDIR(st.st_mode)) throw io_error(path, "is a directory, not an EXR file");
    if (st.st_size == 0) throw io_error(path, "empty file (0 bytes), not an EXR");
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
        unsigned char magic[4] = {0, 0, 0, 0};
        const size_t n = std::fread(magic, 1, 4, f);
        std::fclose(f);
        if (n < 4 || magic[0] != 0x76 || magic[1] != 0x2f || magic[2] != 0x31 || magic[3] != 0x01)
            throw io_error(path, "not an OpenEXR file");
    } else {
        throw io_error(path, std::string("cannot open: ") + std::strerror(errno));
    }
}

std::shared_ptr<const ExrChunkReader> open_reader(const std::string& path) {
    try {
        return std::make_shared<const ExrChunkReader>(path);
    } catch (const Error& e) {
        throw io_error(path, "unreadable or truncated EXR header: " + without_path(e, path));
    }
}

OIIO::TypeDesc type_of(ExrPixel p) {
    return p == ExrPixel::Half ? OIIO::TypeHalf : p == ExrPixel::Uint ? OIIO::TypeUInt : OIIO::TypeFloat;
}

// read_channels through Core: each part's chunks decoded in parallel, straight into the
// planes; the planes of an index asked for twice are copied from the first.
void read_channels_by_chunk(const ExrFile& file, const std::vector<int>& indices, const std::vector<float*>& planes,
                            std::vector<ValueScan>* scans) {
    const ExrChunkReader& r = *file.chunks;
    const size_t W = size_t(file.width);
    std::vector<std::pair<size_t, size_t>> copies;  // (k, from k)
    for (int part = 0; part < r.parts(); ++part) {
        std::vector<float*> dst(r.channels(part).size(), nullptr);
        std::vector<size_t> ks;  // the indices[k] read from this part
        for (size_t k = 0; k < indices.size(); ++k) {
            if (indices[k] < 0 || file.channels.at(size_t(indices[k])).subimage != part) continue;
            float*& slot = dst[size_t(file.channels[size_t(indices[k])].index)];
            if (slot) {
                const size_t from = size_t(std::find(planes.begin(), planes.end(), slot) - planes.begin());
                copies.push_back({k, from});
                continue;
            }
            slot = planes[k];
            ks.push_back(k);
        }
        if (ks.empty()) continue;
        const int chunks = r.chunk_count(part), lines = r.lines_per_chunk(part);
        std::vector<std::vector<ValueScan>> found(size_t(chunks), std::vector<ValueScan>(ks.size()));
        tbb::parallel_for(0, chunks, [&](int c) {
            const size_t y0 = size_t(c) * size_t(lines), y1 = std::min(size_t(file.height), y0 + size_t(lines));
            std::vector<float*> rows(dst.size(), nullptr);
            for (size_t i = 0; i < dst.size(); ++i)
                if (dst[i]) rows[i] = dst[i] + y0 * W;
            r.decode(part, c, rows);
            if (!scans) return;
            for (size_t j = 0; j < ks.size(); ++j)  // while it is in cache
                found[size_t(c)][j] = scan_values(planes[ks[j]] + y0 * W, (y1 - y0) * W);
        });
        if (scans)
            for (const auto& chunk : found)
                for (size_t j = 0; j < ks.size(); ++j) (*scans)[ks[j]].add(chunk[j]);
    }
    for (auto [k, from] : copies) {
        std::copy(planes[from], planes[from] + W * size_t(file.height), planes[k]);
        if (scans) (*scans)[k] = (*scans)[from];
    }
}

// Half B's chunks decoded in parallel, each into a scratch of its own thread, and combined
// into half A's planes `a` (by file channel; null: not read) over the chunk's rows.
void combine_half_b(const ExrFile& half_b, const std::vector<HalfCombine>& rules, const std::vector<float*>& a,
                    const std::vector<float*>& diff) {
    const ExrChunkReader& r = *half_b.chunks;
    const size_t W = size_t(half_b.width), lines = size_t(r.lines_per_chunk(0));
    tbb::enumerable_thread_specific<Buffer> scratch;
    tbb::parallel_for(0, r.chunk_count(0), [&](int c) {
        const size_t y0 = size_t(c) * lines, rows = std::min(size_t(half_b.height), y0 + lines) - y0;
        Buffer& buf = scratch.local();
        buf.resize(a.size() * lines * W);
        std::vector<float*> dst(r.channels(0).size(), nullptr), a_rows(a.size(), nullptr), d_rows(a.size(), nullptr);
        std::vector<const float*> b_rows(a.size(), nullptr);
        for (size_t i = 0; i < a.size(); ++i) {
            if (!a[i]) continue;
            float* b = buf.data() + i * lines * W;
            dst[size_t(half_b.channels[i].index)] = b;
            b_rows[i] = b;
            a_rows[i] = a[i] + y0 * W;
            if (diff[i]) d_rows[i] = diff[i] + y0 * W;
        }
        r.decode(0, c, dst);
        combine_halves(rules, a_rows, b_rows, d_rows, 0, rows * W);
    });
}

}  // namespace

std::vector<ViewLayerPasses> ExrFile::layers() const {
    std::vector<ViewLayerPasses> out;
    for (size_t i = 0; i < channels.size(); ++i) {
        const ChannelName& c = channels[i].parsed;
        if (c.id == Pass::None) continue;
        auto it = std::find_if(out.begin(), out.end(), [&](const ViewLayerPasses& l) {
            return l.layer == c.layer && l.view == c.view;
        });
        if (it == out.end()) {
            out.push_back({c.layer, c.view, {}, {}});
            it = out.end() - 1;
        }
        const std::string letters = pass_channels(c.id);
        auto& idx = it->passes[c.id];
        idx.resize(letters.size(), -1);
        size_t pos = letters.find(c.channel);
        // Plain images spell channels in lower case now and then; depth may be "Z" or "V".
        if (pos == std::string::npos && c.channel.size() == 1)
            pos = letters.find(char(std::toupper(static_cast<unsigned char>(c.channel[0]))));
        if (pos == std::string::npos && letters.size() == 1) pos = 0;
        if (pos != std::string::npos && idx[pos] < 0) idx[pos] = int(i);
        it->written_names[c.id] = c.pass;
    }
    // A layer that only holds unknown passes, or a plain image's channels, still counts; drop
    // layers with nothing we could filter.
    out.erase(std::remove_if(out.begin(), out.end(),
                             [](const ViewLayerPasses& l) { return l.passes.empty(); }),
              out.end());
    return out;
}

std::string ExrFile::attribute(const std::string& name) const {
    for (const auto& [key, value] : attribute_overrides)
        if (key == name) return value;
    return header_attribute(name);
}

std::string ExrFile::header_attribute(const std::string& name) const {
    for (const auto& [key, value] : header)
        if (key == name) return value;
    return "";
}

ExrFile open_exr(const std::string& path, long long max_pixels) {
    check_exr_file(path);
    std::shared_ptr<const ExrChunkReader> r = open_reader(path);
    ExrFile f;
    f.path = path;
    f.parts = r->parts();
    bool scanline = true;
    for (int part = 0; part < r->parts(); ++part) {
        const int w = r->width(part), h = r->height(part);
        if (part == 0) {
            f.width = w;
            f.height = h;
            if (w <= 0 || h <= 0) throw io_error(path, "invalid image size in header");
            if ((long long)w * h > max_pixels)
                throw io_error(path, std::to_string(w) + "x" + std::to_string(h) + " pixels is over the limit of " +
                                         std::to_string(max_pixels) + " (--max-pixels)");
        } else if (w != f.width || h != f.height) {
            throw io_error(path, "part " + std::to_string(part) + " is " + std::to_string(w) + "x" + std::to_string(h) +
                                     ", part 0 is " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                                     ": passes of different sizes are not supported");
        }
        const auto& list = r->channels(part);
        for (size_t c = 0; c < list.size(); ++c) {
            ExrChannel ch;
            ch.name = list[c].name;
            ch.parsed = parse_channel(ch.name);
            ch.subimage = part;
            ch.index = int(c);
            ch.format = type_of(list[c].type);
            f.channels.push_back(std::move(ch));
        }
        scanline = scanline && r->scanline(part);
    }
    if (f.parts == 0 || f.channels.empty()) throw io_error(path, "has no channels");
    f.header = r->text_attributes(0);
    if (scanline) f.chunks = std::move(r);
    return f;
}

Image read_channels(const ExrFile& file, const std::vector<int>& indices) {
    Image out(file.width, file.height, int(indices.size()));
    std::vector<float*> planes;
    for (int k = 0; k < out.channels; ++k) planes.push_back(out.plane(k));
    read_channels(file, indices, planes);
    return out;
}

ExrFile open_exr_halves(const std::string& path_a, const std::string& path_b, long long max_pixels) {
    ExrFile a = open_exr(path_a, max_pixels);
    auto b = std::make_shared<const ExrFile>(open_exr(path_b, max_pixels));
    check_halves(a, *b);
    a.second_half = std::move(b);
    a.attribute_overrides = whole_render_attributes(a);
    return a;
}

void read_halves(const ExrFile& file, const std::vector<int>& indices, const std::vector<float*>& planes,
                 const std::vector<float*>& diffs, std::vector<ValueScan>* scans) {
    const ExrFile& half_b = *file.second_half;
    const std::vector<HalfCombine> rules = half_rules(file);
    const std::vector<int> needed = channels_to_combine(rules, indices);
    const size_t W = size_t(file.width), n = W * size_t(file.height);
    // Half A straight into the planes (the colours they do not hold into planes of their
    // own); then half B chunk by chunk, each combined into them as it is decoded.
    std::vector<float*> a(file.channels.size(), nullptr), diff(file.channels.size(), nullptr);
    std::vector<std::pair<size_t, size_t>> copies;  // (k, from k): an index asked for twice
    for (size_t k = 0; k < indices.size(); ++k) {
        if (indices[k] < 0) continue;
        float*& slot = a[size_t(indices[k])];
        if (slot) {
            copies.push_back({k, size_t(std::find(planes.begin(), planes.end(), slot) - planes.begin())});
            continue;
        }
        slot = planes[k];
        if (k < diffs.size()) diff[size_t(indices[k])] = diffs[k];
    }
    std::vector<Buffer> own;
    own.reserve(needed.size());
    std::vector<float*> a_planes;
    for (int i : needed) {
        if (!a[size_t(i)]) a[size_t(i)] = own.emplace_back(n).data();
        a_planes.push_back(a[size_t(i)]);
    }
    read_channels_by_chunk(file, needed, a_planes, nullptr);  // half A alone (check_halves: scanline)
    combine_half_b(half_b, rules, a, diff);
    if (scans) {
        scans->assign(indices.size(), ValueScan{});
        tbb::parallel_for(size_t(0), indices.size(), [&](size_t k) {
            if (indices[k] >= 0 && a[size_t(indices[k])] == planes[k]) (*scans)[k] = scan_values(planes[k], n);
        });
    }
    for (auto [k, from] : copies) {
        std::copy(planes[from], planes[from] + n, planes[k]);
        if (scans) (*scans)[k] = (*scans)[from];
        if (k < diffs.size() && diffs[k] && from < diffs.size() && diffs[from])
            std::copy(diffs[from], diffs[from] + n, diffs[k]);
    }
}

void read_channels(const ExrFile& file, const std::vector<int>& indices, const std::vector<float*>& planes,
                   std::vector<ValueScan>* scans) {
    if (file.second_half) return read_halves(file, indices, planes, {}, scans);
    if (scans) scans->assign(indices.size(), ValueScan{});
    if (file.chunks) return read_channels_by_chunk(file, indices, planes, scans);
    std::vector<OiioRead> reads;
    for (size_t k = 0; k < indices.size(); ++k) {
        if (indices[k] < 0) continue;
        const ExrChannel& c = file.channels.at(size_t(indices[k]));
        reads.push_back({c.subimage, c.name, planes[k]});
    }
    std::string error;
    if (!oiio_module("reading " + file.path + " (tiled or deep)").read_channels(file.path, file.width, file.height, reads, error))
        throw io_error(file.path, error);
    if (scans)
        tbb::parallel_for(size_t(0), indices.size(), [&](size_t k) {
            if (indices[k] >= 0) (*scans)[k] = scan_values(planes[k], size_t(file.width) * size_t(file.height));
        });
}

bool same_file(const std::string& a, const std::string& b) {
    struct stat sa {}, sb {};
    if (stat(a.c_str(), &sa) != 0 || stat(b.c_str(), &sb) != 0) return false;
    return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

std::string temp_path_for(const std::string& path) {
    static std::atomic<unsigned> counter{0};
    return path + ".partial-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
}

void commit_file(const std::string& tmp, const std::string& path) {
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = std::strerror(errno);
        std::remove(tmp.c_str());
        throw io_error(path, "cannot move the finished file into place: " + why);
    }
}

namespace {

ExrPixel pixel_of(OIIO::TypeDesc t) {
    return t == OIIO::TypeHalf ? ExrPixel::Half : t == OIIO::TypeUInt ? ExrPixel::Uint : ExrPixel::Float;
}

// Decodes rows [y0, y1) of the wanted channels (Core indices) into buf: channel i's rows at
// buf + i * unit * W.
void decode_unit(const ExrChunkReader& in, const std::vector<bool>& wanted, int lines, size_t y0, size_t y1,
                 size_t unit, size_t W, float* buf) {
    for (size_t y = y0; y < y1; y += size_t(lines)) {
        std::vector<float*> rows(wanted.size(), nullptr);
        for (size_t i = 0; i < wanted.size(); ++i)
            if (wanted[i]) rows[i] = buf + (i * unit + (y - y0)) * W;
        in.decode(0, int(y / size_t(lines)), rows);
    }
}

// write_exr through Core. The image goes in units of rows that hold whole chunks of both the
// input and the output: each unit decodes its input chunks into a scratch of its own (only
// where a channel passes through), encodes its output chunks, and the encoded chunks of a
// batch of units are written in order.
void write_exr_by_chunk(const std::string& tmp, const ExrFile& src, const std::vector<OutChannel>& planes,
                        const ProgressSink& progress, const WriteOptions& options) {
    const ExrChunkReader& in = *src.chunks;
    std::vector<ExrChunkChannel> channels;
    std::map<std::string, const float*> given;
    for (size_t i = 0; i < src.channels.size(); ++i)
        channels.push_back({src.channels[i].name, in.channels(0)[size_t(src.channels[i].index)].type});
    for (const OutChannel& p : planes) {
        if (!given.count(p.name) && std::none_of(channels.begin(), channels.end(),
                                                 [&](const ExrChunkChannel& c) { return c.name == p.name; }))
            channels.push_back({p.name, pixel_of(p.format)});
        given[p.name] = p.plane;
    }
    std::vector<std::pair<std::string, std::string>> extra;
    if (!options.settings.empty()) extra.emplace_back(kSettingsAttribute, options.settings);
    extra.insert(extra.end(), src.attribute_overrides.begin(), src.attribute_overrides.end());
    ExrChunkWriter out(tmp, in, 0, channels, options.compression, options.zip_level, extra);

    // Where each output channel comes from: a given plane, or input channel `from`.
    const auto& order = out.channel_names();
    const auto& in_list = in.channels(0);
    std::vector<const float*> plane(order.size(), nullptr);
    std::vector<int> from(order.size(), -1);
    std::vector<bool> wanted(in_list.size(), false);
    for (size_t c = 0; c < order.size(); ++c) {
        if (given.count(order[c].name)) {
            plane[c] = given.at(order[c].name);
            continue;
        }
        auto it = std::find_if(in_list.begin(), in_list.end(), [&](const ExrChunkChannel& x) { return x.name == order[c].name; });
        from[c] = int(it - in_list.begin());
        wanted[size_t(from[c])] = true;
    }
    // Two halves: the whole render's pass-through channels are combined from both, as they
    // are decoded (the colours of the colour-weighted ones decoded too).
    const ExrChunkReader* half_b = src.second_half ? src.second_half->chunks.get() : nullptr;
    std::vector<HalfCombine> rules;  // by Core index
    if (half_b) {
        const std::vector<HalfCombine> by_file = half_rules(src);
        rules.resize(in_list.size());
        for (size_t i = 0; i < by_file.size(); ++i) {
            const int at = src.channels[i].index;
            rules[size_t(at)] = by_file[i];
            if (by_file[i].colour >= 0) rules[size_t(at)].colour = src.channels[size_t(by_file[i].colour)].index;
        }
        for (size_t i = 0; i < in_list.size(); ++i)
            if (wanted[i] && rules[i].rule == HalfCombine::Rule::ColourWeighted) wanted[size_t(rules[i].colour)] = true;
    }
    const bool pass_through = std::find(wanted.begin(), wanted.end(), true) != wanted.end();

    const size_t W = size_t(src.width), H = size_t(src.height);
    const int in_lines = in.lines_per_chunk(0), out_lines = out.lines_per_chunk();
    const size_t unit = size_t(std::max(in_lines, out_lines));  // chunk heights are 1, 16 or 32
    const size_t units = (H + unit - 1) / unit;
    struct Scratch { std::vector<float> data, half_b; };
    tbb::enumerable_thread_specific<Scratch> scratch;
    const size_t batch = 4 * size_t(std::max(1, tbb::this_task_arena::max_concurrency()));
    for (size_t b0 = 0; b0 < units; b0 += batch) {
        const size_t b1 = std::min(units, b0 + batch);
        std::vector<std::vector<std::vector<uint8_t>>> encoded(b1 - b0);
        tbb::parallel_for(b0, b1, [&](size_t u) {
            const size_t y0 = u * unit, y1 = std::min(H, y0 + unit);
            std::vector<float>& buf = scratch.local().data;
            if (pass_through) {
                buf.resize(in_list.size() * unit * W);
                decode_unit(in, wanted, in_lines, y0, y1, unit, W, buf.data());
                if (half_b) {
                    std::vector<float>& other = scratch.local().half_b;
                    other.resize(buf.size());
                    decode_unit(*half_b, wanted, in_lines, y0, y1, unit, W, other.data());
                    std::vector<float*> a(in_list.size(), nullptr);
                    std::vector<const float*> b(in_list.size(), nullptr);
                    for (size_t i = 0; i < in_list.size(); ++i)
                        if (wanted[i]) a[i] = buf.data() + i * unit * W, b[i] = other.data() + i * unit * W;
                    combine_halves(rules, a, b, {}, 0, (y1 - y0) * W);
                }
            }
            for (size_t y = y0; y < y1; y += size_t(out_lines)) {
                std::vector<const float*> rows(order.size());
                for (size_t c = 0; c < order.size(); ++c)
                    rows[c] = plane[c] ? plane[c] + y * W : buf.data() + (size_t(from[c]) * unit + (y - y0)) * W;
                encoded[u - b0].push_back(out.encode(int(y / size_t(out_lines)), rows));
            }
        });
        for (size_t u = b0; u < b1; ++u)
            for (size_t k = 0; k < encoded[u - b0].size(); ++k)
                out.write(int(u * unit / size_t(out_lines) + k), encoded[u - b0][k]);
        progress.report(double(b1) / double(units));
    }
    out.finish();
}

// write_exr through OpenImageIO, for inputs Core does not read (tiled parts) and those of
// several parts: every input channel read back in strips of rows and written with the planes
// given, into one part.
void write_exr_by_strip(const std::string& path, const std::string& tmp, const ExrFile& src,
                        const std::vector<OutChannel>& planes, const ProgressSink& progress,
                        const WriteOptions& options) {
    std::vector<OiioPlane> given;
    for (const OutChannel& p : planes) given.push_back({p.name, p.plane, p.format});
    std::vector<std::pair<std::string, std::string>> attributes;
    if (!options.settings.empty()) attributes.emplace_back(kSettingsAttribute, options.settings);
    attributes.insert(attributes.end(), src.attribute_overrides.begin(), src.attribute_overrides.end());
    std::string error;
    const OiioModule& m = oiio_module("writing " + path + " (from a tiled or multi-part EXR)");
    if (!m.write_exr(src.path, tmp, given, attributes, [&](double f) { progress.report(f); }, error))
        throw io_error(path, error);
}

}  // namespace

void write_exr(const std::string& path, const ExrFile& src, const std::vector<OutChannel>& planes,
               const ProgressSink& progress, const WriteOptions& options) {
    const std::string tmp = temp_path_for(path);
    try {
        if (src.chunks && src.parts == 1)
            write_exr_by_chunk(tmp, src, planes, progress, options);
        else
            write_exr_by_strip(path, tmp, src, planes, progress, options);
    } catch (const Error& e) {
        std::remove(tmp.c_str());
        const std::string why = without_path(e, tmp);  // name the output, not its temporary
        if (why.rfind(path + ": ", 0) == 0) throw;
        throw Error(e.kind, path + ": " + why);
    }
    commit_file(tmp, path);
}

}  // namespace lf
