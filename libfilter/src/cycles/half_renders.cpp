#include "cycles/half_renders.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <tuple>

#include "core/error.h"
#include "cycles/exr_io.h"
#include "cycles/header_note.h"

namespace lf {
namespace {

using Rule = HalfCombine::Rule;

// The colour pass a light pass is written divided by; None for the others.
Pass colour_of(Pass light) {
    switch (light) {
        case Pass::DiffDir: case Pass::DiffInd: return Pass::DiffCol;
        case Pass::GlossDir: case Pass::GlossInd: return Pass::GlossCol;
        case Pass::TransDir: case Pass::TransInd: return Pass::TransCol;
        case Pass::SubsurfaceDir: case Pass::SubsurfaceInd: return Pass::SubsurfaceCol;
        default: return Pass::None;
    }
}

// The passes Cycles writes from a pixel's first sample only, not as a mean over its samples.
bool first_sample_only(const ExrChannel& c) {
    if (c.format == OIIO::TypeUInt || c.parsed.id == Pass::Depth) return true;
    const std::string& p = c.parsed.pass;
    return p == "IndexOB" || p == "IndexMA" || p == "Position" || p.rfind("Crypto", 0) == 0;
}

Error halves_error(const ExrFile& a, const ExrFile& b, const std::string& why) {
    return Error(Error::Kind::Io, a.path + " and " + b.path + ": " + why);
}

// Where both headers' notes say which samples they hold (the add-on's halves, header_note.h):
// one seed (animated or not), and consecutive runs of the sequence it gives, one after the
// other. Halves of two seeds are independent renders, but their mean is not the frame's
// N-sample render, which is what a pipeline renders halves in its place for.
void check_sample_ranges(const ExrFile& a, const ExrFile& b) {
    const std::optional<SampleRange> sa = samples_of(a), sb = samples_of(b);
    if (!sa || !sb) return;
    auto seed = [](const SampleRange& r) { return std::to_string(r.seed) + (r.animated_seed ? " animated" : ""); };
    if (sa->seed != sb->seed || sa->animated_seed != sb->animated_seed)
        throw halves_error(a, b, "halves of different seeds (" + seed(*sa) + " and " + seed(*sb) +
                                     "): their mean is not one render of the frame");
    if (sa->offset == sb->offset)
        throw halves_error(a, b, "halves rendered from the same sample offset (" + std::to_string(sa->offset) + ")");
    if (sa->offset + sa->count != sb->offset && sb->offset + sb->count != sa->offset)
        throw halves_error(a, b, "halves that are not one run of samples (" + std::to_string(sa->count) +
                                     " from sample " + std::to_string(sa->offset) + ", " + std::to_string(sb->count) +
                                     " from sample " + std::to_string(sb->offset) + ")");
}

}  // namespace

std::vector<HalfCombine> half_rules(const ExrFile& file) {
    std::map<std::tuple<std::string, std::string, Pass, std::string>, int> by_name;
    for (size_t i = 0; i < file.channels.size(); ++i) {
        const ChannelName& n = file.channels[i].parsed;
        by_name[{n.layer, n.view, n.id, n.channel}] = int(i);
    }
    std::vector<HalfCombine> rules(file.channels.size());
    for (size_t i = 0; i < file.channels.size(); ++i) {
        const ExrChannel& c = file.channels[i];
        if (first_sample_only(c)) {
            rules[i].rule = Rule::First;
            continue;
        }
        const Pass col = colour_of(c.parsed.id);
        auto it = by_name.find({c.parsed.layer, c.parsed.view, col, c.parsed.channel});
        if (col != Pass::None && it != by_name.end()) rules[i] = {Rule::ColourWeighted, it->second};
    }
    return rules;
}

std::vector<int> channels_to_combine(const std::vector<HalfCombine>& rules, const std::vector<int>& wanted) {
    std::vector<int> out;
    auto add = [&](int i) {
        if (i >= 0 && std::find(out.begin(), out.end(), i) == out.end()) out.push_back(i);
    };
    for (int i : wanted) add(i);
    for (int i : wanted)
        if (i >= 0 && rules.at(size_t(i)).rule == Rule::ColourWeighted) add(rules[size_t(i)].colour);
    return out;
}

void combine_halves(const std::vector<HalfCombine>& rules, const std::vector<float*>& a,
                    const std::vector<const float*>& b, const std::vector<float*>& diff, size_t begin, size_t end) {
    auto note_diff = [&](size_t c) {
        if (c < diff.size() && diff[c])
            for (size_t i = begin; i < end; ++i) diff[c][i] = 0.5f * (a[c][i] - b[c][i]);
    };
    // The colour-weighted channels first, while their colours still hold half A's values.
    for (size_t c = 0; c < rules.size(); ++c) {
        if (!a[c] || rules[c].rule != Rule::ColourWeighted) continue;
        note_diff(c);
        const float* ca = a.at(size_t(rules[c].colour));
        const float* cb = b.at(size_t(rules[c].colour));
        float* la = a[c];
        const float* lb = b[c];
        for (size_t i = begin; i < end; ++i) {
            const float w = ca[i] + cb[i];
            la[i] = w != 0.0f ? (la[i] * ca[i] + lb[i] * cb[i]) / w : 0.5f * (la[i] + lb[i]);
        }
    }
    for (size_t c = 0; c < rules.size(); ++c) {
        if (!a[c] || rules[c].rule == Rule::ColourWeighted) continue;
        note_diff(c);
        if (rules[c].rule == Rule::First) continue;
        float* la = a[c];
        const float* lb = b[c];
        for (size_t i = begin; i < end; ++i) la[i] = 0.5f * (la[i] + lb[i]);
    }
}

std::vector<std::pair<std::string, std::string>> whole_render_attributes(const ExrFile& file) {
    std::vector<std::pair<std::string, std::string>> out;
    for (const ViewLayerPasses& l : file.layers()) {
        const std::string key = "cycles." + l.layer + ".samples";
        if (std::any_of(out.begin(), out.end(), [&](const auto& kv) { return kv.first == key; })) continue;
        try {
            const long n = std::stol(file.header_attribute(key)) + std::stol(file.second_half->header_attribute(key));
            out.emplace_back(key, std::to_string(n));
        } catch (const std::exception&) {  // absent or not a number: left as it is
        }
    }
    // The note's samples: the halves' run together.
    const std::optional<SampleRange> sa = samples_of(file), sb = samples_of(*file.second_half);
    if (sa && sb) {
        SampleRange whole = *sa;
        whole.offset = std::min(sa->offset, sb->offset), whole.count = sa->count + sb->count;
        if (std::string note = note_with_samples(file, whole); !note.empty()) out.emplace_back("Note", std::move(note));
    }
    return out;
}

void check_halves(const ExrFile& a, const ExrFile& b) {
    if (a.path == b.path || same_file(a.path, b.path))
        throw Error(Error::Kind::InvalidArgument, a.path + ": the same file given as both halves");
    if (a.width != b.width || a.height != b.height)
        throw halves_error(a, b, "halves of different sizes (" + std::to_string(a.width) + "x" + std::to_string(a.height) +
                                     " and " + std::to_string(b.width) + "x" + std::to_string(b.height) + ")");
    for (size_t i = 0; i < std::max(a.channels.size(), b.channels.size()); ++i) {
        const std::string na = i < a.channels.size() ? a.channels[i].name : "nothing";
        const std::string nb = i < b.channels.size() ? b.channels[i].name : "nothing";
        if (na != nb || a.channels[i].format != b.channels[i].format)
            throw halves_error(a, b, "halves with different channels (channel " + std::to_string(i) + " is " + na +
                                         " in the first, " + nb + " in the second)");
    }
    for (const ExrFile* f : {&a, &b})
        if (!f->chunks || f->parts != 1)
            throw Error(Error::Kind::Io, f->path + ": halves must be one-part scanline EXRs, as Blender writes them");
    if (a.chunks->lines_per_chunk(0) != b.chunks->lines_per_chunk(0))
        throw halves_error(a, b, "halves written with different compressions");
    for (const char* attr : {"Frame", "Scene"})
        if (a.attribute(attr) != b.attribute(attr))
            throw halves_error(a, b, std::string("halves of different ") + (attr[0] == 'F' ? "frames" : "scenes") +
                                         " ('" + a.attribute(attr) + "' and '" + b.attribute(attr) + "')");
    for (const ViewLayerPasses& l : a.layers()) {
        const std::string key = "cycles." + l.layer + ".samples";
        if (a.attribute(key) != b.attribute(key))
            throw halves_error(a, b, "halves of different sample counts in layer '" + l.layer + "' (" +
                                         a.attribute(key) + " and " + b.attribute(key) + ")");
    }
    check_sample_ranges(a, b);
}

namespace {

// The RGB channels of `pass` in the view layer of `file` matching `l` (empty if it has none).
std::vector<int> rgb_of(const ExrFile& file, const ViewLayerPasses& l, Pass pass) {
    for (const ViewLayerPasses& m : file.layers()) {
        if (m.layer != l.layer || m.view != l.view) continue;
        auto it = m.passes.find(pass);
        if (it == m.passes.end() || it->second.size() < 3) return {};
        std::vector<int> rgb(it->second.begin(), it->second.begin() + 3);
        return std::find(rgb.begin(), rgb.end(), -1) == rgb.end() ? rgb : std::vector<int>();
    }
    return {};
}

}  // namespace

void check_whole_render(const ExrFile& halves, const ExrFile& full) {
    if (!halves.second_half)
        throw Error(Error::Kind::InvalidArgument, halves.path + ": not two halves, so no whole render to check");
    const std::string names = halves.path + " and " + halves.second_half->path;
    auto refuse = [&](const std::string& why) {
        return Error(Error::Kind::Io, full.path + ": not the whole render of " + names + ": " + why);
    };
    if (full.width != halves.width || full.height != halves.height)
        throw refuse(std::to_string(full.width) + "x" + std::to_string(full.height) + ", the halves are " +
                     std::to_string(halves.width) + "x" + std::to_string(halves.height));
    const size_t n = size_t(halves.width) * size_t(halves.height);
    bool compared = false;
    for (const ViewLayerPasses& l : halves.layers()) {
        const std::vector<int> mine = rgb_of(halves, l, Pass::Combined), theirs = rgb_of(full, l, Pass::Combined);
        if (mine.empty()) continue;
        if (theirs.empty()) throw refuse("it has no Combined in view layer '" + l.display_name() + "'");
        Image mean(halves.width, halves.height, 3), diff(halves.width, halves.height, 3), whole(full.width, full.height, 3);
        read_halves(halves, mine, {mean.plane(0), mean.plane(1), mean.plane(2)},
                    {diff.plane(0), diff.plane(1), diff.plane(2)});
        read_channels(full, theirs, {whole.plane(0), whole.plane(1), whole.plane(2)});
        double off = 0.0, spread = 0.0, level = 0.0;  // mean |whole - mean|, |(A - B) / 2|, |whole|
        for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < n; ++i) {
                const double w = whole.plane(c)[i], m = mean.plane(c)[i], d = diff.plane(c)[i];
                if (!std::isfinite(w) || !std::isfinite(m) || !std::isfinite(d)) continue;
                off += std::abs(w - m), spread += std::abs(d), level += std::abs(w);
            }
        if (off > 0.1 * spread + 1e-6 * level) {
            char buf[400];
            std::snprintf(buf, sizeof buf,
                          "its Combined differs from their mean by %.3g on average in view layer '%s', where the "
                          "halves differ from each other by %.3g (another render of the frame, or another seed?)",
                          off / double(3 * n), l.display_name().c_str(), spread / double(3 * n));
            throw refuse(buf);
        }
        compared = true;
    }
    if (!compared) throw refuse("the halves have no Combined pass to compare");
}

}  // namespace lf
