// cycles-filter bench DIR --out OUT [--filters a,b,...] [--quick]
//
// For every scene x spp x filter x setting of DIR/<scene>/<scene>_<N>spp.exr against
// DIR/<scene>/reference.exr: the filter time (median of 3 runs), relMSE/PSNR/SSIM, and the
// render time Cycles wrote. Writes bench.json, bench.md, pareto_<scene>.svg/.png,
// crops_<scene>.svg/.png and report.html. Resumable: each measurement is appended to
// OUT/bench.jsonl as it is made, and a rerun skips those already there.
#include "bench.h"

#include <libfilter/filter.hpp>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "plots.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Setting {
    std::string filter, label;
    json params;  // name -> value, set through the API
};

// A small sweep per filter: kernel size or levels, and strength.
std::vector<Setting> sweep(const std::string& f, bool quick) {
    std::vector<Setting> s;
    if (f == "auto") s = {{f, "strength 1", {{"strength", 1.0}}}, {f, "strength 0.5", {{"strength", 0.5}}},
                          {f, "strength 2", {{"strength", 2.0}}}};
    else if (f == "atrous") s = {{f, "levels 5", {{"levels", 5}}}, {f, "levels 3", {{"levels", 3}}}};
    else if (f == "separable") s = {{f, "radius 6", {{"radius", 6}}}, {f, "radius 3", {{"radius", 3}}}};
    else if (f == "bilateral") s = {{f, "radius 6", {{"radius", 6}}}, {f, "radius 3", {{"radius", 3}}}};
    else if (f == "manifold") s = {{f, "layers 2", {{"layers", 2}}}, {f, "layers 4", {{"layers", 4}}}};
    else s = {{f, "defaults", json::object()}};
    if (quick) s.resize(1);
    return s;
}

double parse_time(const std::string& t) {  // Cycles' "MM:SS.cc" or "HH:MM:SS.cc", in seconds
    double total = 0;
    std::stringstream ss(t);
    std::string part;
    while (std::getline(ss, part, ':')) {
        try {
            total = total * 60 + std::stod(part);
        } catch (...) {
            return -1;
        }
    }
    return t.empty() ? -1 : total;
}

std::string cpu_model() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown";
}

json metrics(const LFMetrics& m) {
    return {{"relmse", m.relmse}, {"relmse_trim", m.relmseTrim}, {"psnr", m.psnr}, {"ssim", m.ssim}};
}

struct Scene {
    std::string name;
    std::map<int, fs::path> renders;  // spp -> file
    fs::path reference;
};

std::vector<Scene> find_scenes(const fs::path& dir) {
    std::vector<Scene> out;
    for (const auto& e : fs::directory_iterator(dir)) {
        if (!e.is_directory()) continue;
        Scene s;
        s.name = e.path().filename().string();
        s.reference = e.path() / "reference.exr";
        const std::regex re(std::regex_replace(s.name, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)") +
                            R"(_(\d+)spp\.exr)");
        for (const auto& f : fs::directory_iterator(e.path())) {
            std::smatch m;
            const std::string fn = f.path().filename().string();
            if (std::regex_match(fn, m, re)) s.renders[std::stoi(m[1])] = f.path();
        }
        if (!s.renders.empty() && fs::exists(s.reference)) out.push_back(std::move(s));
    }
    std::sort(out.begin(), out.end(), [](auto& a, auto& b) { return a.name < b.name; });
    return out;
}

std::string key(const std::string& scene, int spp, const std::string& filter, const std::string& label) {
    return scene + "|" + std::to_string(spp) + "|" + filter + "|" + label;
}

void progress(bool tty, size_t done, size_t total, const std::string& what) {
    if (!tty) return;
    const int width = 30, filled = total ? int(done * width / total) : width;
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu %-40.40s", filled, "##############################", width - filled, "",
                 done, total, what.c_str());
    std::fflush(stderr);
}

const char* kColors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"};

}  // namespace

int bench_main(int argc, char** argv) {
    std::string dir, out, filters_arg = "auto,separable,atrous,manifold,bilateral";
    bool quick = false;
    int threads = 0;
    CLI::App app{"Speed against error on real Blender renders.\n\n"
                 "DIR holds one folder per scene: DIR/<scene>/<scene>_<N>spp.exr for a ladder of sample\n"
                 "counts, and DIR/<scene>/reference.exr (multilayer with Combined, or plain RGB).\n"
                 "samples/render_ladder.sh makes such a folder. Interrupted runs resume where they stopped.",
                 "cycles-filter bench"};
    app.add_option("DIR", dir, "folder of scenes")->required()->check(CLI::ExistingDirectory);
    app.add_option("--out", out, "folder for bench.json, bench.md, the plots and report.html")->required();
    app.add_option("--filters", filters_arg, "comma-separated filters")->capture_default_str();
    app.add_option("--threads", threads, "worker threads, 0 = all")->capture_default_str();
    app.add_flag("--quick", quick, "one scene, two spp, one setting per filter (a smoke test)");
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        std::cout << app.help();
        return 0;
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "cycles-filter bench: %s\n", e.what());
        return 2;
    }
    std::vector<std::string> filters;
    for (std::stringstream ss(filters_arg); std::getline(ss, filters_arg, ',');)
        if (!filters_arg.empty()) filters.push_back(filters_arg);
    std::vector<Scene> scenes = find_scenes(dir);
    if (scenes.empty()) {
        std::fprintf(stderr, "cycles-filter bench: %s: no DIR/<scene>/<scene>_<N>spp.exr with a reference.exr\n", dir.c_str());
        return 1;
    }
    if (quick) {
        scenes.resize(1);
        while (scenes[0].renders.size() > 2) scenes[0].renders.erase(std::prev(scenes[0].renders.end()));
    }
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec) {
        std::fprintf(stderr, "cycles-filter bench: %s: %s\n", out.c_str(), ec.message().c_str());
        return 1;
    }
    const fs::path journal = fs::path(out) / "bench.jsonl";
    std::map<std::string, json> done;  // resumed measurements
    {
        std::ifstream in(journal);
        std::string line;
        while (std::getline(in, line)) {
            try {
                json j = json::parse(line);
                done[j["key"].get<std::string>()] = j;
            } catch (...) {  // a line cut short by the interruption
            }
        }
    }
    if (!done.empty()) std::fprintf(stderr, "bench: resuming, %zu measurements already in %s\n", done.size(), journal.c_str());
    std::ofstream jout(journal, std::ios::app);
    const bool tty = isatty(STDERR_FILENO);
    size_t total = 0, count = 0;
    for (const auto& s : scenes)
        for (const auto& f : filters) total += s.renders.size() * sweep(f, quick).size();
    for (const auto& s : scenes) total += s.renders.size();  // the raw renders

    try {
        for (const auto& scene : scenes) {
            lf::PassSet ref(scene.reference.string());
            for (const auto& [spp, path] : scene.renders) {
                const std::string rk = key(scene.name, spp, "raw", "");
                if (!done.count(rk)) {
                    lf::PassSet in(path.string());
                    const std::string layer = in.layerName(0);
                    json j = {{"key", rk}, {"scene", scene.name}, {"spp", spp}, {"filter", "raw"}, {"setting", ""},
                              {"render_s", parse_time(in.attribute("cycles." + layer + ".render_time"))},
                              {"filter_ms", 0.0}, {"metrics", metrics(in.compare(ref, 0, "combined"))}};
                    jout << j.dump() << "\n" << std::flush;
                    done[rk] = j;
                }
                progress(tty, ++count, total, scene.name + " " + std::to_string(spp) + " spp raw");
                for (const auto& f : filters)
                    for (const Setting& st : sweep(f, quick)) {
                        const std::string k = key(scene.name, spp, f, st.label);
                        progress(tty, count, total, scene.name + " " + std::to_string(spp) + " spp " + f + " " + st.label);
                        if (done.count(k)) {
                            ++count;
                            continue;
                        }
                        std::vector<double> times;
                        LFMetrics m{};
                        for (int run = 0; run < 3; ++run) {
                            lf::PassSet in(path.string());
                            lf::Filter flt(f);
                            for (const auto& [name, v] : st.params.items()) {
                                if (v.is_number_integer()) flt.set(name.c_str(), v.get<int>());
                                else flt.set(name.c_str(), v.get<double>());
                            }
                            flt.set("threads", threads);
                            flt.setPassSet(in);
                            flt.commit();
                            flt.execute();
                            times.push_back(json::parse(flt.report())["timings_ms"]["filter"].get<double>());
                            if (run == 0) m = in.compare(ref, 0, "denoised");
                        }
                        std::sort(times.begin(), times.end());
                        json j = {{"key", k}, {"scene", scene.name}, {"spp", spp}, {"filter", f}, {"setting", st.label},
                                  {"params", st.params}, {"render_s", done[rk]["render_s"]}, {"filter_ms", times[1]},
                                  {"filter_ms_runs", times}, {"metrics", metrics(m)}};
                        jout << j.dump() << "\n" << std::flush;
                        done[k] = j;
                        ++count;
                    }
            }
        }
    } catch (const lf::Exception& e) {
        if (tty) std::fprintf(stderr, "\n");
        std::fprintf(stderr, "cycles-filter bench: %s\n", e.what());
        return 1;
    }
    if (tty) std::fprintf(stderr, "\n");

    // Everything measured for the scenes and filters of this run.
    std::vector<json> rows;
    std::set<std::string> wanted(filters.begin(), filters.end());
    wanted.insert("raw");
    for (const auto& scene : scenes)
        for (const auto& [spp, path] : scene.renders)
            for (const auto& [k, j] : done)
                if (j["scene"] == scene.name && j["spp"] == spp && wanted.count(j["filter"].get<std::string>()))
                    rows.push_back(j);
    auto find = [&](const std::string& scene, int spp, const std::string& f, const std::string& label) -> const json* {
        const std::string k = key(scene, spp, f, label);
        return done.count(k) ? &done[k] : nullptr;
    };

    // Consistency: error must fall as spp rises; flag rises, and stalls above the raw render.
    json flags = json::array();
    for (const auto& scene : scenes)
        for (const auto& f : filters) {
            const std::string label = sweep(f, quick)[0].label;
            double prev = -1;
            int prev_spp = 0;
            for (const auto& [spp, path] : scene.renders) {
                const json* j = find(scene.name, spp, f, label);
                const json* r = find(scene.name, spp, "raw", "");
                if (!j || !r) continue;
                const double e = (*j)["metrics"]["relmse"].get<double>();
                if (prev >= 0 && e > prev)
                    flags.push_back({{"scene", scene.name}, {"filter", f}, {"spp", spp},
                                     {"problem", "error rises from " + std::to_string(prev_spp) + " to " + std::to_string(spp) + " spp"}});
                if (spp == scene.renders.rbegin()->first && e > (*r)["metrics"]["relmse"].get<double>())
                    flags.push_back({{"scene", scene.name}, {"filter", f}, {"spp", spp},
                                     {"problem", "above the raw render's error at the highest spp (over-blurring bias)"}});
                prev = e, prev_spp = spp;
            }
        }

    unsigned hw = std::thread::hardware_concurrency();
    json bench = {{"machine", {{"cpu", cpu_model()}, {"threads", threads ? unsigned(threads) : hw}, {"hardware_threads", hw}}},
                  {"library_version", lfGetVersionString()}, {"quick", quick}, {"filters", filters},
                  {"measurements", rows}, {"flags", flags}};
    {
        std::ofstream f(fs::path(out) / "bench.json");
        f << bench.dump(2) << "\n";
    }

    // bench.md: per scene, then the summary.
    std::ostringstream md;
    char buf[512];
    md << "# cycles-filter bench\n\nMachine: " << cpu_model() << ", " << (threads ? unsigned(threads) : hw)
       << " threads; libfilter " << lfGetVersionString() << ". Filter time is the median of 3 runs; the\n"
       << "equal-time column names the raw render of the ladder whose render time is at most render + filter\n"
       << "time, and whether the denoised render beats it.\n";
    std::set<int> all_spp;
    for (const auto& scene : scenes) {
        md << "\n## " << scene.name << "\n\n| spp | filter | setting | relMSE | relMSE −0.1% | PSNR | SSIM | filter ms | render s | equal time |\n"
           << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
        for (const auto& [spp, path] : scene.renders) {
            all_spp.insert(spp);
            for (const auto& j : rows) {
                if (j["scene"] != scene.name || j["spp"] != spp) continue;
                const auto& m = j["metrics"];
                std::string eq;
                if (j["filter"] != "raw") {
                    const double budget = j["render_s"].get<double>() + j["filter_ms"].get<double>() / 1000.0;
                    const json* best = nullptr;
                    for (const auto& [s2, p2] : scene.renders) {
                        const json* r = find(scene.name, s2, "raw", "");
                        if (r && (*r)["render_s"].get<double>() <= budget) best = r;
                    }
                    if (best)
                        eq = std::string(m["relmse"].get<double>() < (*best)["metrics"]["relmse"].get<double>() ? "beats " : "loses to ") +
                             std::to_string((*best)["spp"].get<int>()) + " spp raw";
                }
                std::snprintf(buf, sizeof buf, "| %d | %s | %s | %.5f | %.5f | %.2f | %.4f | %.1f | %.2f | %s |\n", spp,
                              j["filter"].get<std::string>().c_str(), j["setting"].get<std::string>().c_str(),
                              m["relmse"].get<double>(), m["relmse_trim"].get<double>(), m["psnr"].get<double>(),
                              m["ssim"].get<double>(), j["filter_ms"].get<double>(), j["render_s"].get<double>(), eq.c_str());
                md << buf;
            }
        }
    }
    md << "\n## Summary: mean relMSE / mean filter time over " << scenes.size() << " scene(s), default setting\n\n| filter |";
    for (int spp : all_spp) md << " " << spp << " spp |";
    md << "\n| --- |";
    for (size_t i = 0; i < all_spp.size(); ++i) md << " --- |";
    md << "\n";
    std::vector<std::string> rows_f = {"raw"};
    rows_f.insert(rows_f.end(), filters.begin(), filters.end());
    for (const auto& f : rows_f) {
        md << "| " << f << " |";
        const std::string label = f == "raw" ? "" : sweep(f, quick)[0].label;
        for (int spp : all_spp) {
            double e = 0, t = 0;
            int n = 0;
            for (const auto& scene : scenes)
                if (const json* j = find(scene.name, spp, f, label)) {
                    e += (*j)["metrics"]["relmse"].get<double>(), t += (*j)["filter_ms"].get<double>(), ++n;
                }
            if (n) std::snprintf(buf, sizeof buf, " %.5f / %.0f ms |", e / n, t / n);
            else std::snprintf(buf, sizeof buf, " – |");
            md << buf;
        }
        md << "\n";
    }
    if (!flags.empty()) {
        md << "\n## Flags\n\n";
        for (const auto& fl : flags)
            md << "- " << fl["scene"].get<std::string>() << ", " << fl["filter"].get<std::string>() << ": "
               << fl["problem"].get<std::string>() << "\n";
    }
    {
        std::ofstream f(fs::path(out) / "bench.md");
        f << md.str();
    }

    // Plots and crops per scene; the HTML page that holds everything.
    std::ostringstream html;
    html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>cycles-filter bench</title>\n"
         << "<style>body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse}"
         << "td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}img{max-width:100%}</style></head><body>\n"
         << "<h1>cycles-filter bench</h1>\n<p>Machine: " << xml_escape(cpu_model()) << ", "
         << (threads ? unsigned(threads) : hw) << " threads; libfilter " << lfGetVersionString() << ".</p>\n";
    bool png_ok = true;
    try {
        for (const auto& scene : scenes) {
            std::vector<PlotSeries> series;
            PlotSeries raw{"raw renders", "#000", {}, true};
            for (const auto& [spp, path] : scene.renders)
                if (const json* r = find(scene.name, spp, "raw", ""))
                    raw.points.push_back({(*r)["render_s"].get<double>() * 1000.0, (*r)["metrics"]["relmse"].get<double>(),
                                          std::to_string(spp) + " spp"});
            series.push_back(raw);
            for (size_t fi = 0; fi < filters.size(); ++fi) {
                PlotSeries s{filters[fi], kColors[fi % 7], {}, false};
                for (const auto& j : rows)
                    if (j["scene"] == scene.name && j["filter"] == filters[fi])
                        s.points.push_back({j["render_s"].get<double>() * 1000.0 + j["filter_ms"].get<double>(),
                                            j["metrics"]["relmse"].get<double>(),
                                            std::to_string(j["spp"].get<int>()) + " spp, " + j["setting"].get<std::string>()});
                series.push_back(s);
            }
            const fs::path svg = fs::path(out) / ("pareto_" + scene.name + ".svg");
            std::ofstream(svg) << pareto_svg(scene.name + ": render + filter time against relMSE", series);
            png_ok &= svg_to_png(svg.string(), (fs::path(out) / ("pareto_" + scene.name + ".png")).string());

            // Crops: the lowest spp's input, each filter's output (default setting), the reference.
            const auto& [spp, path] = *scene.renders.begin();
            lf::PassSet in(path.string()), ref(scene.reference.string());
            const fs::path tiles_dir = fs::path(out) / "tiles";
            fs::create_directories(tiles_dir);
            std::vector<CropTile> tiles;
            const std::string base = (tiles_dir / scene.name).string();
            in.writePreview(base + "_input.png", 0, "noisy");
            tiles.push_back({"input " + std::to_string(spp) + " spp", base + "_input.png"});
            for (const auto& f : filters) {
                lf::PassSet one(path.string());
                lf::Filter flt(f);
                flt.set("threads", threads);
                flt.setPassSet(one);
                flt.commit();
                flt.execute();
                one.writePreview(base + "_" + f + ".png", 0, "denoised");
                tiles.push_back({f, base + "_" + f + ".png"});
            }
            ref.writePreview(base + "_reference.png", 0, "noisy");
            tiles.push_back({"reference", base + "_reference.png"});
            const int W = in.width(), H = in.height(), cw = std::min(W, 96), ch = std::min(H, 96);
            const fs::path csvg = fs::path(out) / ("crops_" + scene.name + ".svg");
            std::ofstream(csvg) << crops_svg(tiles, W, H, (W - cw) / 2, (H - ch) / 2, cw, ch, std::max(1, 192 / cw));
            png_ok &= svg_to_png(csvg.string(), (fs::path(out) / ("crops_" + scene.name + ".png")).string());
            html << "<h2>" << xml_escape(scene.name) << "</h2>\n<img src=\"pareto_" << xml_escape(scene.name)
                 << ".svg\" alt=\"Pareto plot\">\n<p><img src=\"crops_" << xml_escape(scene.name) << ".png\" alt=\"crops\"></p>\n";
        }
    } catch (const lf::Exception& e) {
        std::fprintf(stderr, "cycles-filter bench: %s\n", e.what());
        return 1;
    }
    // The tables, from bench.md's rows.
    html << "<h2>Measurements</h2>\n<table><tr><th>scene</th><th>spp</th><th>filter</th><th>setting</th><th>relMSE</th>"
         << "<th>relMSE −0.1%</th><th>PSNR</th><th>SSIM</th><th>filter ms</th><th>render s</th></tr>\n";
    for (const auto& j : rows) {
        const auto& m = j["metrics"];
        std::snprintf(buf, sizeof buf, "<tr><td>%s</td><td>%d</td><td>%s</td><td>%s</td><td>%.5f</td><td>%.5f</td>"
                      "<td>%.2f</td><td>%.4f</td><td>%.1f</td><td>%.2f</td></tr>\n",
                      xml_escape(j["scene"].get<std::string>()).c_str(), j["spp"].get<int>(),
                      j["filter"].get<std::string>().c_str(), xml_escape(j["setting"].get<std::string>()).c_str(),
                      m["relmse"].get<double>(), m["relmse_trim"].get<double>(), m["psnr"].get<double>(),
                      m["ssim"].get<double>(), j["filter_ms"].get<double>(), j["render_s"].get<double>());
        html << buf;
    }
    html << "</table>\n";
    if (!flags.empty()) {
        html << "<h2>Flags</h2><ul>\n";
        for (const auto& fl : flags)
            html << "<li>" << xml_escape(fl["scene"].get<std::string>() + ", " + fl["filter"].get<std::string>() + ": " +
                                         fl["problem"].get<std::string>()) << "</li>\n";
        html << "</ul>\n";
    }
    html << "</body></html>\n";
    std::ofstream(fs::path(out) / "report.html") << html.str();
    std::printf("bench: %zu measurements, %zu flags; wrote %s/{bench.json,bench.md,report.html}\n", rows.size(),
                flags.size(), out.c_str());
    if (!png_ok) std::fprintf(stderr, "bench: warning: rsvg-convert failed or is missing; PNGs not written (the SVGs are)\n");
    return 0;
}
