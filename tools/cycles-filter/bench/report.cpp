#include "bench/report.h"

#include <libfilter/filter.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "bench/measure.h"
#include "bench/plots.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace cli::bench {
namespace {
const char* kColors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2"};
}  // namespace

std::string BenchRun::default_label(const std::string& filter) const {
    return filter == "raw" ? "" : sweep(filter, quick)[0].label;
}

unsigned BenchRun::threads_used() const { return threads ? unsigned(threads) : std::thread::hardware_concurrency(); }

void collect_rows(BenchRun& run) {
    std::set<std::string> wanted(run.filters.begin(), run.filters.end());
    wanted.insert("raw");
    for (const auto& scene : run.scenes) {
        for (const auto& [spp, path] : scene.renders)
            for (const auto& [k, j] : run.journal->all())
                if (j["scene"] == scene.name && j["spp"] == spp && wanted.count(j["filter"].get<std::string>()) &&
                    !j.value("sequence", false))
                    run.rows.push_back(j);
        for (const auto& seq : scene.sequences)
            for (const auto& [k, j] : run.journal->all())
                if (j["scene"] == scene.name && j["spp"] == seq.first && wanted.count(j["filter"].get<std::string>()) &&
                    j.value("sequence", false))
                    run.sequence_rows.push_back(j);
    }
}

void flag_inconsistencies(BenchRun& run) {
    // Consistency: error must fall as spp rises; flag rises, and stalls above the raw render.
    json flags = json::array();
    for (const auto& scene : run.scenes)
        for (const auto& f : run.filters) {
            const std::string label = run.default_label(f);
            double prev = -1;
            int prev_spp = 0;
            for (const auto& [spp, path] : scene.renders) {
                const json* j = run.journal->find(scene.name, spp, f, label);
                const json* r = run.journal->find(scene.name, spp, "raw", "");
                if (!j || !r) continue;
                const double e = (*j)["metrics"]["relmse"].get<double>();
                if (prev >= 0 && e > prev)
                    run.flags.push_back({{"scene", scene.name}, {"filter", f}, {"spp", spp},
                                     {"problem", "error rises from " + std::to_string(prev_spp) + " to " + std::to_string(spp) + " spp"}});
                if (spp == scene.renders.rbegin()->first && e > (*r)["metrics"]["relmse"].get<double>())
                    run.flags.push_back({{"scene", scene.name}, {"filter", f}, {"spp", spp},
                                     {"problem", "above the raw render's error at the highest spp (over-blurring bias)"}});
                prev = e, prev_spp = spp;
                // A denoiser keeps the render's light: its output's mean within 1% of its input's.
                const double bias = (*j)["metrics"].value("bias", 0.0);
                if (std::abs(bias) > 0.01) {
                    char what[96];
                    std::snprintf(what, sizeof what, "changes the image's mean by %+.2f%% (more than 1%%)", 100.0 * bias);
                    run.flags.push_back({{"scene", scene.name}, {"filter", f}, {"spp", spp}, {"problem", what}});
                }
            }
        }

}

std::string cpu_model() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown";
}

void write_bench_json(const BenchRun& run) {
    const unsigned hw = std::thread::hardware_concurrency();
    json bench = {{"machine", {{"cpu", cpu_model()}, {"threads", run.threads_used()}, {"hardware_threads", hw}}},
                  {"library_version", lfGetVersionString()}, {"quick", run.quick}, {"filters", run.filters},
                  {"measurements", run.rows}, {"sequences", run.sequence_rows}, {"flags", run.flags}};
    std::ofstream(run.out / "bench.json") << bench.dump(2) << "\n";
}

// bench.md's comparison of each filter's default on an animation, frame by frame against a
// window of frames and online: the means over the frames of their error against their reference frames,
// the flicker, and the filter time per frame; "" if no scene has an animation.
std::string sequence_table(const BenchRun& run) {
    if (run.sequence_rows.empty()) return "";
    std::ostringstream md;
    char buf[512];
    md << "\n## Animations: frame by frame, with a window of frames and online, default settings\n\n"
       << "Means over the frames scored against their reference frames; flicker: the relMSE of the change from\n"
       << "one frame to the next against the reference's change (the noisy input's in brackets).\n\n"
       << "| scene | spp | filter | setting | frames | relMSE | relMSE −0.1% | SSIM | bias | low-freq relMSE | flicker | "
          "filter ms/frame |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for (const auto& j : run.sequence_rows) {
        const auto& m = j["metrics"];
        std::snprintf(buf, sizeof buf, "| %s | %d | %s | %s | %d/%d | %.5f | %.5f | %.4f | %+.2f%% | %.5f | %.5f (%.5f) | %.1f |\n",
                      j["scene"].get<std::string>().c_str(), j["spp"].get<int>(), j["filter"].get<std::string>().c_str(),
                      j["setting"].get<std::string>().c_str(), j["frames_scored"].get<int>(), j["frames"].get<int>(),
                      m["relmse"].get<double>(), m["relmse_trim"].get<double>(), m["ssim"].get<double>(),
                      100.0 * m["bias"].get<double>(), m["relmse_lowfreq"].get<double>(), j["flicker"].get<double>(),
                      j["input_flicker"].get<double>(), j["filter_ms"].get<double>());
        md << buf;
    }
    return md.str();
}

// bench.md's comparison of each filter's default on two halves against the same on the
// render of their budget, per cell, and the geometric mean of the relMSE ratios; "" if no
// scene has halves.
std::string halves_table(const BenchRun& run) {
    std::ostringstream md;
    char buf[512];
    std::map<std::string, std::vector<double>> ratios;
    for (const auto& scene : run.scenes)
        for (const auto& [spp, pair] : scene.halves)
            for (const auto& f : run.filters) {
                const json* one = run.journal->find(scene.name, spp, f, run.default_label(f));
                const json* two = run.journal->find(scene.name, spp, f, halves_label(run.default_label(f)));
                if (!one || !two) continue;
                if (ratios.empty())
                    md << "\n## Two halves against one render of the same samples, default settings\n\n"
                       << "| scene | spp | filter | relMSE one / halves | SSIM one / halves | bias one / halves | "
                          "low-freq relMSE one / halves | filter ms one / halves | relMSE halves / one |\n"
                       << "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
                const json &a = (*one)["metrics"], &b = (*two)["metrics"];
                const double r = b["relmse"].get<double>() / a["relmse"].get<double>();
                ratios[f].push_back(r);
                std::snprintf(buf, sizeof buf, "| %s | %d | %s | %.5f / %.5f | %.4f / %.4f | %+.2f%% / %+.2f%% | %.5f / %.5f | %.1f / %.1f | %.3f |\n",
                              scene.name.c_str(), spp, f.c_str(), a["relmse"].get<double>(), b["relmse"].get<double>(),
                              a["ssim"].get<double>(), b["ssim"].get<double>(), 100.0 * a.value("bias", 0.0),
                              100.0 * b.value("bias", 0.0), a.value("relmse_lowfreq", 0.0), b.value("relmse_lowfreq", 0.0),
                              (*one)["filter_ms"].get<double>(), (*two)["filter_ms"].get<double>(), r);
                md << buf;
            }
    if (ratios.empty()) return "";
    md << "\nGeometric mean of relMSE halves / one:";
    for (const auto& [f, rs] : ratios) {
        double lg = 0;
        for (double r : rs) lg += std::log(r);
        std::snprintf(buf, sizeof buf, " %s %.3f (%zu cells);", f.c_str(), std::exp(lg / double(rs.size())), rs.size());
        md << buf;
    }
    md << "\n";
    return md.str();
}

// bench.md's summary: per filter and spp, the mean relMSE and filter time over the scenes'
// ladders, default setting.
void write_summary(const BenchRun& run, size_t ladders, const std::set<int>& all_spp, std::ostringstream& md) {
    char buf[512];
    md << "\n## Summary: mean relMSE / mean filter time over " << ladders << " scene(s), default setting\n\n| filter |";
    for (int spp : all_spp) md << " " << spp << " spp |";
    md << "\n| --- |";
    for (size_t i = 0; i < all_spp.size(); ++i) md << " --- |";
    md << "\n";
    std::vector<std::string> rows_f = {"raw"};
    rows_f.insert(rows_f.end(), run.filters.begin(), run.filters.end());
    for (const auto& f : rows_f) {
        md << "| " << f << " |";
        const std::string label = f == "raw" ? "" : run.default_label(f);
        for (int spp : all_spp) {
            double e = 0, t = 0;
            int n = 0;
            for (const auto& scene : run.scenes)
                if (const json* j = run.journal->find(scene.name, spp, f, label)) {
                    e += (*j)["metrics"]["relmse"].get<double>(), t += (*j)["filter_ms"].get<double>(), ++n;
                }
            if (n) std::snprintf(buf, sizeof buf, " %.5f / %.0f ms |", e / n, t / n);
            else std::snprintf(buf, sizeof buf, " – |");
            md << buf;
        }
        md << "\n";
    }
}

void write_bench_md(const BenchRun& run) {
    // bench.md: per scene, then the summary.
    std::ostringstream md;
    char buf[512];
    md << "# cycles-filter bench\n\nMachine: " << cpu_model() << ", " << run.threads_used()
       << " threads; libfilter " << lfGetVersionString() << ". Filter time is the median of 3 runs; the\n"
       << "equal-time column names the raw render of the ladder whose render time is at most render + filter\n"
       << "time, and whether the denoised render beats it.\n";
    std::set<int> all_spp;
    size_t ladders = 0;
    for (const auto& scene : run.scenes) {
        if (scene.renders.empty()) continue;  // an animation only: its own table below
        ++ladders;
        md << "\n## " << scene.name
           << "\n\n| spp | filter | setting | relMSE | relMSE −0.1% | PSNR | SSIM | bias | low-freq relMSE | filter ms | render s | equal time |\n"
           << "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
        for (const auto& [spp, path] : scene.renders) {
            all_spp.insert(spp);
            for (const auto& j : run.rows) {
                if (j["scene"] != scene.name || j["spp"] != spp) continue;
                const auto& m = j["metrics"];
                std::string eq;
                if (j["filter"] != "raw") {
                    const double budget = j["render_s"].get<double>() + j["filter_ms"].get<double>() / 1000.0;
                    const json* best = nullptr;
                    for (const auto& [s2, p2] : scene.renders) {
                        const json* r = run.journal->find(scene.name, s2, "raw", "");
                        if (r && (*r)["render_s"].get<double>() <= budget) best = r;
                    }
                    if (best)
                        eq = std::string(m["relmse"].get<double>() < (*best)["metrics"]["relmse"].get<double>() ? "beats " : "loses to ") +
                             std::to_string((*best)["spp"].get<int>()) + " spp raw";
                }
                std::snprintf(buf, sizeof buf, "| %d | %s | %s | %.5f | %.5f | %.2f | %.4f | %+.2f%% | %.5f | %.1f | %.2f | %s |\n", spp,
                              j["filter"].get<std::string>().c_str(), j["setting"].get<std::string>().c_str(),
                              m["relmse"].get<double>(), m["relmse_trim"].get<double>(), m["psnr"].get<double>(),
                              m["ssim"].get<double>(), 100.0 * m.value("bias", 0.0), m.value("relmse_lowfreq", 0.0),
                              j["filter_ms"].get<double>(), j["render_s"].get<double>(), eq.c_str());
                md << buf;
            }
        }
    }
    if (ladders) write_summary(run, ladders, all_spp, md);
    md << halves_table(run);
    md << sequence_table(run);
    if (!run.flags.empty()) {
        md << "\n## Flags\n\n";
        for (const auto& fl : run.flags)
            md << "- " << fl["scene"].get<std::string>() << ", " << fl["filter"].get<std::string>() << ": "
               << fl["problem"].get<std::string>() << "\n";
    }
    {
        std::ofstream f(run.out / "bench.md");
        f << md.str();
    }

}

// Where regression chose its window from two halves (the lowest spp with halves): one grey map
// per light pass it filtered so: white the widest window, grey half as wide, black unfiltered.
bool write_window_map(const BenchRun& run, const Scene& scene, const fs::path& tiles_dir, std::ostringstream& html) {
    if (scene.halves.empty() || std::find(run.filters.begin(), run.filters.end(), "regression") == run.filters.end())
        return true;
    const auto& [spp, pair] = *scene.halves.begin();
    lf::PassSet halves = lf::PassSet::halves(pair.first.string(), pair.second.string());
    std::vector<CropTile> tiles;
    const std::string base = (tiles_dir / scene.name).string();
    for (const std::string& pass : regression_with_windows(halves, run.threads)) {
        const std::string png = base + "_radius_" + pass + ".png";
        try {
            halves.writePreview(png, 0, ("radius " + pass).c_str());
        } catch (const lf::Exception&) {
            continue;  // filtered with one window (a volume's light, by a-trous)
        }
        tiles.push_back({pass, png});
    }
    if (tiles.empty()) return true;
    const int W = halves.width(), H = halves.height(), scale = std::max(1, 192 / std::max(W, H));
    const fs::path svg = run.out / ("windows_" + scene.name + ".svg");
    std::ofstream(svg) << crops_svg(tiles, W, H, 0, 0, W, H, scale);
    html << "<p>regression's window per pixel on the two halves of " << spp
         << " spp (white: the widest, grey: half as wide):</p>\n<p><img src=\"windows_" << xml_escape(scene.name)
         << ".png\" alt=\"windows\"></p>\n";
    return svg_to_png(svg.string(), (run.out / ("windows_" + scene.name + ".png")).string());
}

bool write_report_html(const BenchRun& run) {
    char buf[512];
    // Plots and crops per scene; the HTML page that holds everything.
    std::ostringstream html;
    html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>cycles-filter bench</title>\n"
         << "<style>body{font-family:sans-serif;margin:2em;max-width:1200px}table{border-collapse:collapse}"
         << "td,th{border:1px solid #ccc;padding:2px 6px;font-size:13px}img{max-width:100%}</style></head><body>\n"
         << "<h1>cycles-filter bench</h1>\n<p>Machine: " << xml_escape(cpu_model()) << ", "
         << run.threads_used() << " threads; libfilter " << lfGetVersionString() << ".</p>\n";
    bool png_ok = true;
    try {
        for (const auto& scene : run.scenes) {
            if (scene.renders.empty()) continue;  // an animation only: in bench.md's table
            std::vector<PlotSeries> series;
            PlotSeries raw{"raw renders", "#000", {}, true};
            for (const auto& [spp, path] : scene.renders)
                if (const json* r = run.journal->find(scene.name, spp, "raw", ""))
                    raw.points.push_back({(*r)["render_s"].get<double>() * 1000.0, (*r)["metrics"]["relmse"].get<double>(),
                                          std::to_string(spp) + " spp"});
            series.push_back(raw);
            for (size_t fi = 0; fi < run.filters.size(); ++fi) {
                PlotSeries s{run.filters[fi], kColors[fi % 7], {}, false};
                for (const auto& j : run.rows)
                    if (j["scene"] == scene.name && j["filter"] == run.filters[fi])
                        s.points.push_back({j["render_s"].get<double>() * 1000.0 + j["filter_ms"].get<double>(),
                                            j["metrics"]["relmse"].get<double>(),
                                            std::to_string(j["spp"].get<int>()) + " spp, " + j["setting"].get<std::string>()});
                series.push_back(s);
            }
            const fs::path svg = run.out / ("pareto_" + scene.name + ".svg");
            std::ofstream(svg) << pareto_svg(scene.name + ": render + filter time against relMSE", series);
            png_ok &= svg_to_png(svg.string(), (run.out / ("pareto_" + scene.name + ".png")).string());

            // Crops: the lowest spp's input, each filter's output (default setting), the reference.
            const auto& [spp, path] = *scene.renders.begin();
            lf::PassSet in(path.string()), ref(scene.reference.string());
            const fs::path tiles_dir = run.out / "tiles";
            fs::create_directories(tiles_dir);
            std::vector<CropTile> tiles;
            const std::string base = (tiles_dir / scene.name).string();
            in.writePreview(base + "_input.png", 0, "noisy");
            tiles.push_back({"input " + std::to_string(spp) + " spp", base + "_input.png"});
            for (const auto& f : run.filters) {
                lf::PassSet one(path.string());
                denoise_with_defaults(one, f, run.threads);
                one.writePreview(base + "_" + f + ".png", 0, "denoised");
                tiles.push_back({f, base + "_" + f + ".png"});
            }
            ref.writePreview(base + "_reference.png", 0, "noisy");
            tiles.push_back({"reference", base + "_reference.png"});
            const int W = in.width(), H = in.height(), cw = std::min(W, 96), ch = std::min(H, 96);
            const fs::path csvg = run.out / ("crops_" + scene.name + ".svg");
            std::ofstream(csvg) << crops_svg(tiles, W, H, (W - cw) / 2, (H - ch) / 2, cw, ch, std::max(1, 192 / cw));
            png_ok &= svg_to_png(csvg.string(), (run.out / ("crops_" + scene.name + ".png")).string());
            html << "<h2>" << xml_escape(scene.name) << "</h2>\n<img src=\"pareto_" << xml_escape(scene.name)
                 << ".svg\" alt=\"Pareto plot\">\n<p><img src=\"crops_" << xml_escape(scene.name) << ".png\" alt=\"crops\"></p>\n";
            png_ok &= write_window_map(run, scene, tiles_dir, html);
        }
    } catch (const lf::Exception&) {
        throw;
    }
    // The tables, from bench.md's rows.
    html << "<h2>Measurements</h2>\n<table><tr><th>scene</th><th>spp</th><th>filter</th><th>setting</th><th>relMSE</th>"
         << "<th>relMSE −0.1%</th><th>PSNR</th><th>SSIM</th><th>filter ms</th><th>render s</th></tr>\n";
    for (const auto& j : run.rows) {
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
    if (!run.flags.empty()) {
        html << "<h2>Flags</h2><ul>\n";
        for (const auto& fl : run.flags)
            html << "<li>" << xml_escape(fl["scene"].get<std::string>() + ", " + fl["filter"].get<std::string>() + ": " +
                                         fl["problem"].get<std::string>()) << "</li>\n";
        html << "</ul>\n";
    }
    html << "</body></html>\n";
    std::ofstream(run.out / "report.html") << html.str();
    return png_ok;
}

}  // namespace cli::bench
