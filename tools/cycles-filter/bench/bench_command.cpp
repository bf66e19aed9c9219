// cycles-filter bench DIR --out OUT [--filters a,b,...] [--quick]
//
// For every scene x spp x filter x setting of DIR/<scene>/<scene>_<N>spp.exr against
// DIR/<scene>/reference.exr: the filter time (median of 3 runs), relMSE/PSNR/SSIM, and the
// render time Cycles wrote. Writes bench.json, bench.md, pareto_<scene>.svg/.png,
// crops_<scene>.svg/.png and report.html. Resumable (bench/journal.h).
#include "bench/bench_command.h"

#include <libfilter/filter.hpp>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <iterator>
#include <sstream>

#include "bench/journal.h"
#include "bench/measure.h"
#include "bench/report.h"

namespace fs = std::filesystem;

namespace cli {
namespace {

using namespace bench;

struct ProgressLine {
    bool tty = isatty(STDERR_FILENO);
    size_t done = 0, total = 0;
    void show(const std::string& what) const {
        if (!tty) return;
        const int width = 30, filled = total ? int(done * width / total) : width;
        std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu %-40.40s", filled, "##############################", width - filled, "",
                     done, total, what.c_str());
        std::fflush(stderr);
    }
    void end() const {
        if (tty) std::fprintf(stderr, "\n");
    }
};

// Every raw render and filter setting not in the journal yet, measured and journalled.
void measure_all(const BenchRun& run, Journal& journal) {
    ProgressLine bar;
    for (const auto& s : run.scenes) {
        bar.total += s.renders.size();  // the raw renders
        for (const auto& f : run.filters)
            bar.total += s.renders.size() * sweep(f, run.quick).size() + s.halves.size() +
                         std::size(kTemporalModes) * s.sequences.size();
    }
    for (const auto& scene : run.scenes) {
        for (const auto& seq : scene.sequences)  // each filter's default, frame by frame, with a window and online
            for (const auto& f : run.filters)
                for (Temporal t : kTemporalModes) {
                    const Setting st = sweep(f, true).front();
                    const std::string label = sequence_label(st.label, t);
                    bar.show(scene.name + " " + std::to_string(seq.first) + " spp " + f + " " + label);
                    if (!journal.find(scene.name, seq.first, f, label))
                        journal.add(measure_sequence(scene, seq.first, st, t, run.threads));
                    ++bar.done;
                }
        if (scene.renders.empty()) continue;
        lf::PassSet ref(scene.reference.string());
        for (const auto& [spp, path] : scene.renders) {
            const std::string at = scene.name + " " + std::to_string(spp) + " spp ";
            if (!journal.find(scene.name, spp, "raw", "")) journal.add(measure_raw(scene, spp, ref));
            ++bar.done;
            bar.show(at + "raw");
            const nlohmann::json render_s = (*journal.find(scene.name, spp, "raw", ""))["render_s"];
            for (const auto& f : run.filters)
                for (const Setting& st : sweep(f, run.quick)) {
                    bar.show(at + f + " " + st.label);
                    if (!journal.find(scene.name, spp, f, st.label))
                        journal.add(measure_setting(scene, spp, ref, st, run.threads, render_s));
                    ++bar.done;
                }
            if (!scene.halves.count(spp)) continue;
            for (const auto& f : run.filters) {  // the default setting on the halves of the budget
                const Setting st = sweep(f, true).front();
                bar.show(at + f + " " + halves_label(st.label));
                if (!journal.find(scene.name, spp, f, halves_label(st.label)))
                    journal.add(measure_halves(scene, spp, ref, st, run.threads, render_s));
                ++bar.done;
            }
        }
    }
    bar.end();
}

// The scenes of DIR, cut to one scene and two spp with --quick.
std::vector<Scene> scenes_of(const std::string& dir, bool quick) {
    std::vector<Scene> scenes = find_scenes(dir);
    if (quick) {  // the first scene with a ladder
        while (!scenes.empty() && scenes.front().renders.empty()) scenes.erase(scenes.begin());
        if (scenes.empty()) return scenes;
        scenes.resize(1);
        scenes[0].sequences.clear();
        while (scenes[0].renders.size() > 2) scenes[0].renders.erase(std::prev(scenes[0].renders.end()));
    }
    return scenes;
}

std::vector<std::string> split_commas(const std::string& s) {
    std::vector<std::string> out;
    std::string item;
    for (std::stringstream ss(s); std::getline(ss, item, ',');)
        if (!item.empty()) out.push_back(item);
    return out;
}

}  // namespace

int bench_main(int argc, char** argv) {
    std::string dir, out, filters_arg = "auto,separable,atrous,manifold,bilateral,regression";
    BenchRun run;
    CLI::App app{"Speed against error on real Blender renders.\n\n"
                 "DIR holds one folder per scene: DIR/<scene>/<scene>_<N>spp.exr for a ladder of sample\n"
                 "counts, and DIR/<scene>/reference.exr (multilayer with Combined, or plain RGB).\n"
                 "Two halves of a budget, DIR/<scene>/<scene>_<N>spp_A.exr and _B.exr (samples/render.py\n"
                 "--halves), are denoised too, each filter's default against the N-spp render. An animation,\n"
                 "DIR/<scene>/<scene>_<N>spp_####.exr with reference_####.exr (samples/render.py --frames),\n"
                 "is denoised frame by frame, with a window of frames and online: per-frame error and flicker.\n"
                 "samples/render_ladder.sh makes such a folder. Interrupted runs resume where they stopped.",
                 "cycles-filter bench"};
    app.add_option("DIR", dir, "folder of scenes")->required()->check(CLI::ExistingDirectory);
    app.add_option("--out", out, "folder for bench.json, bench.md, the plots and report.html")->required();
    app.add_option("--filters", filters_arg, "comma-separated filters")->capture_default_str();
    app.add_option("--threads", run.threads, "worker threads, 0 = all")->capture_default_str();
    app.add_flag("--quick", run.quick, "one scene, two spp, one setting per filter (a smoke test)");
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        std::cout << app.help();
        return 0;
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "cycles-filter bench: %s\n", e.what());
        return 2;
    }
    run.filters = split_commas(filters_arg);
    run.scenes = scenes_of(dir, run.quick);
    run.out = out;
    if (run.scenes.empty()) {
        std::fprintf(stderr, "cycles-filter bench: %s: no DIR/<scene>/<scene>_<N>spp.exr with a reference.exr\n", dir.c_str());
        return 1;
    }
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) {
        std::fprintf(stderr, "cycles-filter bench: %s: %s\n", out.c_str(), ec.message().c_str());
        return 1;
    }
    Journal journal(run.out / "bench.jsonl");
    if (journal.size())
        std::fprintf(stderr, "bench: resuming, %zu measurements already in %s\n", journal.size(),
                     (run.out / "bench.jsonl").c_str());
    run.journal = &journal;
    bool png_ok = true;
    try {
        measure_all(run, journal);
        collect_rows(run);
        flag_inconsistencies(run);
        write_bench_json(run);
        write_bench_md(run);
        png_ok = write_report_html(run);
    } catch (const lf::Exception& e) {
        std::fprintf(stderr, "cycles-filter bench: %s\n", e.what());
        return 1;
    }
    std::printf("bench: %zu measurements, %zu on animations, %zu flags; wrote %s/{bench.json,bench.md,report.html}\n",
                run.rows.size(), run.sequence_rows.size(), run.flags.size(), out.c_str());
    if (!png_ok) std::fprintf(stderr, "bench: warning: rsvg-convert failed or is missing; PNGs not written (the SVGs are)\n");
    return 0;
}

}  // namespace cli
