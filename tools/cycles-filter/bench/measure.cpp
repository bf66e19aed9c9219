#include "bench/measure.h"

#include <algorithm>
#include <functional>
#include <map>
#include <vector>

#include "bench/journal.h"
#include "denoise_command.h"
#include "metrics_json.h"
#include "open_frames.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace cli::bench {

json measure_raw(const Scene& scene, int spp, const lf::PassSet& reference) {
    lf::PassSet in(scene.renders.at(spp).string());
    const std::string layer = in.layerName(0);
    return {{"key", Journal::key(scene.name, spp, "raw", "")},
            {"scene", scene.name},
            {"spp", spp},
            {"filter", "raw"},
            {"setting", ""},
            {"render_s", parse_time(in.attribute("cycles." + layer + ".render_time"))},
            {"filter_ms", 0.0},
            {"metrics", metrics_json(in.compare(reference, 0, "combined"))}};
}

namespace {

// Runs setting `st` on `in` (with `neighbours`, a window of frames; online with `history`);
// its filter time in ms.
// Runs setting `st` on `in` and returns the filter's report.
json execute_setting(const Setting& st, int threads, lf::PassSet& in, const std::map<int, lf::PassSet>& neighbours = {},
                     int history = 0) {
    lf::Filter flt(st.filter);
    for (const auto& [name, v] : st.params.items()) {
        if (v.is_number_integer()) flt.set(name.c_str(), v.get<int>());
        else flt.set(name.c_str(), v.get<double>());
    }
    flt.set("threads", threads);
    if (history > 0) flt.set("history", history);
    flt.setPassSet(in);
    set_neighbours(flt, neighbours);
    flt.commit();
    flt.execute();
    return json::parse(flt.report());
}

// The same; its filter time.
double run_setting(const Setting& st, int threads, lf::PassSet& in, const std::map<int, lf::PassSet>& neighbours = {},
                   int history = 0) {
    return execute_setting(st, threads, in, neighbours, history)["timings_ms"]["filter"].get<double>();
}

// A setting's measurement on the pass sets `open` gives (a fresh one per run), under `label`.
json measure(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& st, int threads,
             const json& render_s, const std::string& label, const std::function<lf::PassSet()>& open) {
    std::vector<double> times;
    LFMetrics m{};
    for (int run = 0; run < 3; ++run) {
        lf::PassSet in = open();
        times.push_back(run_setting(st, threads, in));
        if (run == 0) m = in.compare(reference, 0, "denoised");
    }
    std::sort(times.begin(), times.end());
    return {{"key", Journal::key(scene.name, spp, st.filter, label)},
            {"scene", scene.name},
            {"spp", spp},
            {"filter", st.filter},
            {"setting", label},
            {"params", st.params},
            {"render_s", render_s},
            {"filter_ms", times[1]},
            {"filter_ms_runs", times},
            {"metrics", metrics_json(m)}};
}

}  // namespace

json measure_setting(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& st, int threads,
                     const json& render_s) {
    return measure(scene, spp, reference, st, threads, render_s, st.label,
                   [&] { return lf::PassSet(scene.renders.at(spp).string()); });
}

json measure_halves(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& st, int threads,
                    const json& render_s) {
    const auto& [a, b] = scene.halves.at(spp);
    return measure(scene, spp, reference, st, threads, render_s, halves_label(st.label),
                   [&] { return lf::PassSet::halves(a.string(), b.string()); });
}

json measure_sequence(const Scene& scene, int spp, const Setting& st, Temporal t, int threads) {
    const std::map<int, fs::path>& frames = scene.sequences.at(spp);
    OpenFrames open;
    const int radius = lf::Filter(st.filter).getInt("window");
    const bool window = t == Temporal::Window;
    std::vector<LFMetrics> scored;
    std::vector<double> flicker, input_flicker, times;
    lf::PassSet previous, previous_ref, last;  // last: the frame denoised before, with its history online
    int previous_frame = -1, last_frame = -1;
    for (const auto& [frame, path] : frames) {
        std::vector<std::pair<int, FrameFile>> around;
        for (int step : {-1, 1})
            for (int d = 1; window && d <= radius && frames.count(frame + step * d); ++d)
                around.emplace_back(step * d, FrameFile{frames.at(frame + step * d).string(), ""});
        std::vector<std::string> warnings;
        std::map<int, lf::PassSet> neighbours = open.window(path.string(), around, 1ll << 28, warnings);
        if (t == Temporal::Online && last_frame == frame - 1) neighbours[-1] = last;
        lf::PassSet in(path.string());
        times.push_back(run_setting(st, threads, in, neighbours, t == Temporal::Online ? kOnlineHistory : 0));
        last = in, last_frame = frame;
        auto ref = scene.reference_frames.find(frame);
        if (ref == scene.reference_frames.end()) continue;
        lf::PassSet reference(ref->second.string());
        scored.push_back(in.compare(reference, 0, "denoised"));
        if (previous_frame == frame - 1) {
            flicker.push_back(in.compareChange(previous, previous_ref, reference, 0, "denoised"));
            input_flicker.push_back(in.compareChange(previous, previous_ref, reference, 0, "noisy"));
        }
        previous = in, previous_ref = reference, previous_frame = frame;
    }
    auto mean = [](const std::vector<double>& v) {
        double s = 0;
        for (double x : v) s += x;
        return v.empty() ? -1.0 : s / double(v.size());
    };
    auto mean_of = [&](double LFMetrics::*field) {
        std::vector<double> v;
        for (const LFMetrics& m : scored) v.push_back(m.*field);
        return mean(v);
    };
    const std::string label = sequence_label(st.label, t);
    return {{"key", Journal::key(scene.name, spp, st.filter, label)},
            {"sequence", true},
            {"scene", scene.name},
            {"spp", spp},
            {"filter", st.filter},
            {"setting", label},
            {"params", st.params},
            {"frames", frames.size()},
            {"frames_scored", scored.size()},
            {"filter_ms", mean(times)},
            {"flicker", mean(flicker)},
            {"input_flicker", mean(input_flicker)},
            {"metrics",
             {{"relmse", mean_of(&LFMetrics::relmse)},
              {"relmse_trim", mean_of(&LFMetrics::relmseTrim)},
              {"psnr", mean_of(&LFMetrics::psnr)},
              {"ssim", mean_of(&LFMetrics::ssim)},
              {"bias", mean_of(&LFMetrics::bias)},
              {"relmse_lowfreq", mean_of(&LFMetrics::relmseLowFreq)}}}};
}

void denoise_with_defaults(lf::PassSet& in, const std::string& filter, int threads) {
    run_setting({filter, "defaults", json::object()}, threads, in);
}

std::vector<std::string> regression_with_windows(lf::PassSet& halves, int threads) {
    const json report = execute_setting({"regression", "defaults", json{{"passes", 1}}}, threads, halves);
    std::vector<std::string> filtered;
    for (const json& t : report["layers"].at(0)["terms"])
        if (t.value("filtered", false)) filtered.push_back(t["pass"].get<std::string>());
    return filtered;
}

}  // namespace cli::bench
