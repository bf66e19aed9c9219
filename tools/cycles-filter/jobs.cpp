#include "jobs.h"

#include <libfilter/filter.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "frame_sequence.h"

namespace fs = std::filesystem;

namespace cli {
namespace {

bool is_folder_name(const std::string& p) { return fs::is_directory(p) || (!p.empty() && p.back() == '/'); }

std::string into_folder(const std::string& folder, const std::string& input) {
    return (fs::path(folder) / (fs::path(input).stem().string() + ".denoised.exr")).string();
}

// The renders the outputs are named after: every INPUT, or with --halves the first half.
std::vector<std::string> primary_inputs(const DenoiseOptions& o) {
    if (o.halves) return {o.inputs.begin(), o.inputs.begin() + std::min<long>(1, long(o.inputs.size()))};
    return o.inputs;
}

// --halves A B: two renders, or two '#' patterns, one frame of A beside the same of B.
void check_halves_inputs(const DenoiseOptions& o) {
    if (o.inputs.size() != 2)
        throw std::invalid_argument("--halves takes two INPUTs, the halves A and B of one render (" +
                                    std::to_string(o.inputs.size()) + " given)");
    if (has_frame_pattern(o.inputs[0]) != has_frame_pattern(o.inputs[1]))
        throw std::invalid_argument("--halves: give both halves as '#' patterns, or neither");
    if (!o.full.empty() && has_frame_pattern(o.full) != has_frame_pattern(o.inputs[0]))
        throw std::invalid_argument("--full: give the whole render as a '#' pattern where the halves are, else a file");
}

}  // namespace

bool several_outputs(const DenoiseOptions& o) {
    const std::vector<std::string> in = primary_inputs(o);
    return in.size() > 1 || std::any_of(in.begin(), in.end(), has_frame_pattern);
}

JobList expand_jobs(const DenoiseOptions& o) {
    if (!o.full.empty() && !o.halves) throw std::invalid_argument("--full needs --halves: it is the whole render of the halves");
    if (o.halves) check_halves_inputs(o);
    const std::vector<std::string> inputs = primary_inputs(o);
    const bool patterned = std::any_of(inputs.begin(), inputs.end(), has_frame_pattern);
    if (!o.frames.empty() && !patterned)
        throw std::invalid_argument("--frames needs an INPUT with a '#' frame pattern, such as render_####.exr");
    if (has_frame_pattern(o.output) && !patterned)
        throw std::invalid_argument("-o " + o.output + ": a '#' pattern output needs a '#' pattern INPUT");
    JobList list;
    const std::string half_b = o.halves ? o.inputs[1] : "";
    for (const std::string& input : inputs) {
        if (!has_frame_pattern(input)) {
            list.jobs.push_back({input, several_outputs(o) || is_folder_name(o.output) ? into_folder(o.output, input) : o.output,
                                 half_b, o.full, -1, ""});
            continue;
        }
        const std::vector<int> frames = o.frames.empty() ? frames_on_disk(input) : parse_frames(o.frames);
        if (frames.empty()) list.missing.push_back(input + " (no frame matches the pattern)");
        for (int f : frames) {
            const std::string path = frame_path(input, f);
            if (!fs::exists(path)) {
                (o.skip_missing ? list.skipped : list.missing).push_back(path);
                continue;
            }
            list.jobs.push_back({path, has_frame_pattern(o.output) ? frame_path(o.output, f) : into_folder(o.output, path),
                                 o.halves ? frame_path(half_b, f) : "", o.full.empty() ? "" : frame_path(o.full, f), f,
                                 input});
        }
    }
    list.total = list.jobs.size();
    list.all = list.jobs;
    if (!o.shard.empty()) {
        const auto [b, e] = shard_range(o.shard, list.jobs.size());
        list.jobs = std::vector<Job>(list.jobs.begin() + long(b), list.jobs.begin() + long(e));
        list.first = b;
    }
    return list;
}

std::vector<std::pair<int, const Job*>> window_of(const std::vector<Job>& all, size_t at, int k) {
    std::vector<std::pair<int, const Job*>> out;
    const Job& here = all[at];
    for (int step : {-1, 1})
        for (int d = 1; d <= k; ++d) {
            const Job* n = nullptr;
            if (here.frame < 0) {
                const long i = long(at) + step * d;
                if (i >= 0 && i < long(all.size()) && all[size_t(i)].frame < 0) n = &all[size_t(i)];
            } else {
                for (const Job& j : all)
                    if (j.frame == here.frame + step * d && j.pattern == here.pattern) n = &j;
            }
            if (!n) break;
            out.emplace_back(step * d, n);
        }
    return out;
}

std::string settings_record(const DenoiseOptions& o, const std::string& input, const std::string& half_b) {
    std::vector<std::pair<std::string, std::string>> params = o.params;
    std::sort(params.begin(), params.end());
    std::error_code ec;
    const auto bytes = fs::file_size(input, ec);
    const auto when = fs::last_write_time(input, ec).time_since_epoch().count();
    nlohmann::json r = {{"libfilter", lfGetVersionString()},
                        {"filter", o.filter},
                        {"params", params},
                        {"layer", o.layer},
                        {"passes", o.passes},
                        {"compression", o.compression},
                        {"zip_level", o.zip_level},
                        {"temporal", temporal_mode(o)},
                        {"input", {{"bytes", ec ? 0 : bytes}, {"modified", ec ? 0 : when}}}};
    if (!half_b.empty()) {
        const auto b_bytes = fs::file_size(half_b, ec);
        const auto b_when = fs::last_write_time(half_b, ec).time_since_epoch().count();
        r["half_b"] = {{"bytes", ec ? 0 : b_bytes}, {"modified", ec ? 0 : b_when}};
    }
    return r.dump();
}

}  // namespace cli
