#include "bench/measure.h"

#include <algorithm>
#include <functional>
#include <vector>

#include "bench/journal.h"
#include "metrics_json.h"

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

// A setting's measurement on the pass sets `open` gives (a fresh one per run), under `label`.
json measure(const Scene& scene, int spp, const lf::PassSet& reference, const Setting& st, int threads,
             const json& render_s, const std::string& label, const std::function<lf::PassSet()>& open) {
    std::vector<double> times;
    LFMetrics m{};
    for (int run = 0; run < 3; ++run) {
        lf::PassSet in = open();
        lf::Filter flt(st.filter);
        for (const auto& [name, v] : st.params.items()) {
            if (v.is_number_integer()) flt.set(name.c_str(), v.get<int>());
            else flt.set(name.c_str(), v.get<double>());
        }
        flt.set("threads", threads);
        flt.setPassSet(in);
        flt.commit();
        flt.execute();
        times.push_back(json::parse(flt.report())["timings_ms"]["filter"].get<double>());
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

void denoise_with_defaults(lf::PassSet& in, const std::string& filter, int threads) {
    lf::Filter flt(filter);
    flt.set("threads", threads);
    flt.setPassSet(in);
    flt.commit();
    flt.execute();
}

}  // namespace cli::bench
