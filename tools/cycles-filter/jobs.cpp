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

}  // namespace

bool several_outputs(const DenoiseOptions& o) {
    return o.inputs.size() > 1 || std::any_of(o.inputs.begin(), o.inputs.end(), has_frame_pattern);
}

JobList expand_jobs(const DenoiseOptions& o) {
    const bool patterned = std::any_of(o.inputs.begin(), o.inputs.end(), has_frame_pattern);
    if (!o.frames.empty() && !patterned)
        throw std::invalid_argument("--frames needs an INPUT with a '#' frame pattern, such as render_####.exr");
    if (has_frame_pattern(o.output) && !patterned)
        throw std::invalid_argument("-o " + o.output + ": a '#' pattern output needs a '#' pattern INPUT");
    JobList list;
    for (const std::string& input : o.inputs) {
        if (!has_frame_pattern(input)) {
            list.jobs.push_back({input, several_outputs(o) || is_folder_name(o.output) ? into_folder(o.output, input) : o.output});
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
            list.jobs.push_back({path, has_frame_pattern(o.output) ? frame_path(o.output, f) : into_folder(o.output, path)});
        }
    }
    list.total = list.jobs.size();
    if (!o.shard.empty()) {
        const auto [b, e] = shard_range(o.shard, list.jobs.size());
        list.jobs = std::vector<Job>(list.jobs.begin() + long(b), list.jobs.begin() + long(e));
    }
    return list;
}

std::string settings_record(const DenoiseOptions& o, const std::string& input) {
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
                        {"input", {{"bytes", ec ? 0 : bytes}, {"modified", ec ? 0 : when}}}};
    return r.dump();
}

}  // namespace cli
