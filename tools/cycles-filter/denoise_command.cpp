#include "denoise_command.h"

#include <libfilter/filter.hpp>
#include <sys/resource.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <set>
#include <nlohmann/json.hpp>

#include "filter_options.h"
#include "frame_sequence.h"
#include "jobs.h"
#include "metrics_json.h"
#include "open_frames.h"
#include "progress_bar.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace cli {
namespace {

const char* kDescription = R"(Denoise Blender Cycles renders saved as multilayer OpenEXR.

cycles-filter reads the passes Cycles wrote (Combined, the light passes Diffuse/Glossy/
Transmission Direct/Indirect/Color, Emit, Env, and the Denoising Albedo/Normal/Depth data),
filters each light layer guided by the noise-free features, and writes a multilayer EXR that
Blender loads back like any render: <layer>.Combined is replaced by the denoised image, the
original goes to <layer>.Noisy Image, and every other channel and header attribute is kept.

For the best result render with View Layer > Passes > Data > Denoising Data on, and the
Light passes (Diffuse, Glossy, Transmission: Direct, Indirect, Color; Emission; Environment);
for an animation also Passes > Data > Vector (motion blur off) and Sampling > Seed animated.
With only Denoising Data, Combined is demodulated by the albedo; with neither, it is filtered
on colour alone (a warning says so).

Examples:
  cycles-filter render.exr -o render.denoised.exr
  cycles-filter render.exr -o out.exr --reference ref.exr --json
  cycles-filter frames/*.exr -o denoised/            (a frame sequence into a folder)
  cycles-filter render_####.exr --frames 1-48 -o out_####.exr --resume --shard 2/4
      (each frame with the 2 either side of it, through the Vector pass: --window K, --temporal off;
       --temporal online: each frame with the history of the frames before it, faster)
  cycles-filter r_####.exr -o o_####.exr --reference ref_####.exr   (per frame error, flicker)
  cycles-filter --halves frame_A.exr frame_B.exr -o frame.denoised.exr
  cycles-filter render.exr -o out.exr --png out.png --png-noisy in.png --view Filmic
  cycles-filter --compare out.exr --reference ref.exr    (score a file as it is)
  cycles-filter bench renders/ --out bench/          (speed against error; bench --help)
  cycles-filter params                               (every filter and its parameters)

Exit status: 0 on success, 1 for a problem with an input or output file, 2 for a usage error.)";

// The most memory the process has held so far (Linux reports it in KiB).
double peak_rss_mib() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// What the frames of a sequence must share with its first: size, view layers, channels.
struct FrameShape {
    std::string from;
    int width = 0, height = 0, channels = 0;
    std::vector<std::string> layers;

    static FrameShape of(const lf::PassSet& p, const std::string& path) {
        FrameShape s{path, p.width(), p.height(), p.get("channelCount"), {}};
        for (int i = 0; i < p.layerCount(); ++i) s.layers.push_back(p.layerName(i));
        return s;
    }
    std::string describe() const {
        std::string l;
        for (const std::string& n : layers) l += (l.empty() ? "" : ", ") + n;
        return std::to_string(width) + "x" + std::to_string(height) + ", " + std::to_string(channels) +
               " channels, view layers " + l;
    }
};

// An output made from the same input with the same settings, under --resume.
bool up_to_date(const std::string& output, const std::string& record) {
    if (!fs::exists(output)) return false;
    try {
        lf::PassSet done(output);
        return done.attribute("cyclesFilter.settings") == record;
    } catch (const lf::Exception&) {
        return false;  // not a valid EXR: made again
    }
}

// k, the frames each side of a frame in its window: --window, else the library's default.
int window_radius(const DenoiseOptions& o) {
    for (const auto& [name, value] : o.params)
        if (name == "window") return std::stoi(value);
    return lf::Filter(o.filter).getInt("window");
}

// The previous frame of a sequence scored against a reference pattern: its denoised pass set
// and its reference, for the flicker from it to the next frame.
struct ScoredFrame {
    lf::PassSet in, ref;
    int frame = -1;
};

// The reference of `job`: --reference, or its frame of a '#' pattern --reference.
std::string reference_of(const DenoiseOptions& o, const Job& job) {
    return job.frame >= 0 && has_frame_pattern(o.reference) ? frame_path(o.reference, job.frame) : o.reference;
}

// Denoises and writes one job; `denoised`, where given, receives its pass set (online: it keeps
// the history the next frame averages with).
json denoise_one(const DenoiseOptions& o, const Job& job, const std::string& label, FrameShape* shape,
                 const std::map<int, lf::PassSet>& neighbours = {}, const std::vector<std::string>& window_warnings = {},
                 ScoredFrame* previous = nullptr, lf::PassSet* denoised = nullptr) {
    using clock = std::chrono::steady_clock;
    const std::string &input = job.input, &output = job.output;
    for (const std::string& from : {input, job.half_b})
        if (!from.empty() && fs::exists(output) && fs::exists(from) && fs::equivalent(output, from))
            throw lf::Exception(LF_ERROR_INVALID_ARGUMENT,
                                (output + ": is the input render; refusing to overwrite it").c_str());
    const std::string record = settings_record(o, input, job.half_b);
    if (o.resume && up_to_date(output, record))
        return {{"input_file", input}, {"output_file", output}, {"skipped", "up to date (--resume)"}};
    auto t0 = clock::now();
    lf::PassSet in = job.half_b.empty() ? lf::PassSet(input, o.max_pixels) : lf::PassSet::halves(input, job.half_b, o.max_pixels);
    if (!job.full.empty()) in.checkWholeRender(job.full, o.max_pixels);
    const double header_ms = ms_since(t0);
    if (shape) {  // a frame of a sequence: like the first
        const FrameShape mine = FrameShape::of(in, input);
        if (shape->from.empty()) *shape = mine;
        else if (mine.describe() != shape->describe())
            throw lf::Exception(LF_ERROR_INVALID_ARGUMENT,
                                (input + ": does not match the sequence's first frame: it is " + mine.describe() +
                                 ", " + shape->from + " is " + shape->describe())
                                    .c_str());
    }
    lf::PassSet ref;
    const std::string reference = reference_of(o, job);
    if (!o.reference.empty()) ref = lf::PassSet(reference, o.max_pixels);

    lf::Filter f(o.filter);
    for (const auto& [name, value] : o.params) set_param(f, o.filter, name, value);
    f.set("threads", o.threads);
    f.set("passes", o.passes);
    f.set("view_layer", o.layer);
    // A sequence reuses one frame's planes for the next: faulting them in anew per frame took
    // longer than filtering it (1080p atrous: 1.1 s for a first run, 0.3 s for the next).
    f.set("keep_buffers", several_outputs(o) ? 1 : 0);
    f.setPassSet(in);
    set_neighbours(f, neighbours);
    ProgressBar bar;
    bar.enabled = !o.quiet && isatty(STDERR_FILENO);
    bar.label = label + fs::path(input).filename().string();
    f.setProgressMonitorFunction(&ProgressBar::callback, &bar);
    f.commit();
    try {
        f.execute();
    } catch (...) {
        bar.done();
        throw;
    }
    bar.done();
    json rep = json::parse(f.report());
    for (auto& l : rep["layers"]) {  // the frames the CLI could not open, before those the library left out
        if (window_warnings.empty()) break;
        json& w = l["window"];
        if (w.is_null()) w = {{"used", false}, {"frames", json::array()}, {"mean_samples", 1.0}, {"warnings", json::array()}};
        json warnings = window_warnings;
        for (const auto& m : w["warnings"]) warnings.push_back(m);
        w["warnings"] = warnings;
    }

    t0 = clock::now();
    in.set("compression", o.compression);
    in.set("zipLevel", o.zip_level);
    in.set("threads", o.threads);
    in.set("settings", record);
    bar.label = label + "writing " + fs::path(output).filename().string();
    in.setProgressMonitorFunction(&ProgressBar::callback, &bar);
    try {
        in.write(output);
    } catch (...) {
        bar.done();
        throw;
    }
    bar.done();
    const double write_ms = ms_since(t0);
    rep["timings_ms"]["load"] = rep["timings_ms"]["load"].get<double>() + header_ms;
    rep["timings_ms"]["write"] = write_ms;
    rep["input_file"] = input;
    if (!job.half_b.empty()) rep["half_b_file"] = job.half_b;
    rep["output_file"] = output;
    rep["peak_rss_mib"] = peak_rss_mib();

    // The layer the metrics and previews are about: --layer, else the first.
    int layer = 0;
    for (int i = 0; i < in.layerCount(); ++i)
        if (in.layerName(i) == o.layer) layer = i;
    const std::string lname = in.layerName(layer);
    rep["render"] = {{"samples", in.attribute("cycles." + lname + ".samples")},
                     {"render_time", in.attribute("cycles." + lname + ".render_time")}};
    if (!o.reference.empty()) {
        rep["reference_file"] = reference;
        rep["input"] = metrics_json(in.compare(ref, layer, "noisy"));
        rep["output"] = metrics_json(in.compare(ref, layer, "denoised"));
        if (previous && previous->frame >= 0 && previous->frame == job.frame - 1) {
            rep["input"]["flicker"] = in.compareChange(previous->in, previous->ref, ref, layer, "noisy");
            rep["output"]["flicker"] = in.compareChange(previous->in, previous->ref, ref, layer, "denoised");
        }
        if (previous) *previous = {in, ref, job.frame};
    }
    if (!o.png.empty()) in.writePreview(o.png, layer, "denoised", o.view.c_str());
    if (!o.png_noisy.empty()) in.writePreview(o.png_noisy, layer, "noisy", o.view.c_str());
    if (denoised) *denoised = in;
    return rep;
}

// The means over a sequence scored against a reference: per-frame relMSE and trimmed relMSE,
// and the flicker between consecutive frames, of the input and the output.
struct SequenceScore {
    int frames = 0, pairs = 0;
    double sum[2][3] = {};  // input, output: relMSE, relMSE-0.1%, flicker
    void add(const json& r) {
        if (!r.contains("output")) return;
        ++frames;
        const bool flicker = r["output"].contains("flicker");
        pairs += flicker;
        for (int k = 0; k < 2; ++k) {
            const json& m = r[k ? "output" : "input"];
            sum[k][0] += m["relmse"].get<double>();
            sum[k][1] += m["relmse_trim"].get<double>();
            if (flicker) sum[k][2] += m["flicker"].get<double>();
        }
    }
    void print() const {
        std::printf("sequence: %d frames scored, means       relMSE  relMSE-0.1%%     flicker\n", frames);
        for (int k = 0; k < 2; ++k)
            std::printf("  %-8s %36.5f %12.5f %11.5f\n", k ? "output" : "input", sum[k][0] / frames, sum[k][1] / frames,
                        pairs ? sum[k][2] / pairs : 0.0);
    }
};

// Prints a run's report. A warning given in the same words for an earlier frame (a sequence
// without a Vector pass) is not repeated: `said` holds those printed.
void print_text(const json& r, std::set<std::string>& said) {
    auto warn = [&](const std::string& w) {
        if (said.insert(w).second) std::fprintf(stderr, "warning: %s\n", w.c_str());
    };
    const std::string half_b = r.contains("half_b_file") ? " + " + r["half_b_file"].get<std::string>() : "";
    std::printf("%s%s -> %s  (%dx%d, filter %s", r["input_file"].get<std::string>().c_str(), half_b.c_str(),
                r["output_file"].get<std::string>().c_str(), r["width"].get<int>(),
                r["height"].get<int>(), r["filter"].get<std::string>().c_str());
    const auto& rd = r["render"];
    if (!rd["samples"].get<std::string>().empty())
        std::printf(", rendered at %s spp in %s", rd["samples"].get<std::string>().c_str(),
                    rd["render_time"].get<std::string>().c_str());
    std::printf(")\n");
    for (const auto& l : r["layers"]) {
        const std::string variance = l.value("variance", "") == "halves" ? ", variance from the halves" : "";
        std::printf("  layer %-12s %s%s:", l["name"].get<std::string>().c_str(), l["path"].get<std::string>().c_str(),
                    variance.c_str());
        for (const auto& t : l["terms"])
            if (t["filtered"].get<bool>()) std::printf(" %s", t["pass"].get<std::string>().c_str());
        std::printf("\n");
        for (const auto& t : l["terms"])
            if (t.contains("note"))
                std::printf("    %-10s %s\n", t["pass"].get<std::string>().c_str(), t["note"].get<std::string>().c_str());
        for (const auto& w : l["warnings"]) warn(w.get<std::string>());
        if (!l.contains("window")) continue;
        const auto& w = l["window"];
        if (w["used"].get<bool>()) {
            std::printf("    %-10s %.2f frames per pixel:", w.contains("history") ? "online" : "window",
                        w["mean_samples"].get<double>());
            for (const auto& n : w["frames"]) {
                const auto& rj = n["rejected"];
                const long long rejected = rj["vector"].get<long long>() + rj["outside"].get<long long>() +
                                           rj["other_surface"].get<long long>();
                std::printf(" %+d kept %lld, rejected %lld;", n["offset"].get<int>(), n["kept"].get<long long>(), rejected);
            }
            std::printf("\n");
        }
        for (const auto& m : w["warnings"]) warn(m.get<std::string>());
    }
    const auto& t = r["timings_ms"];
    std::printf("  time: load %.0f ms, filter %.0f ms, write %.0f ms; peak memory %.0f MiB\n",
                t["load"].get<double>(), t["filter"].get<double>(), t["write"].get<double>(),
                r["peak_rss_mib"].get<double>());
    if (r.contains("input")) {
        const bool flicker = r["input"].contains("flicker");
        std::printf("  %-8s %10s %12s %8s %7s %8s %10s%s\n", "", "relMSE", "relMSE-0.1%", "PSNR", "SSIM", "bias", "lowfreq",
                    flicker ? "    flicker" : "");
        for (const char* k : {"input", "output"}) {
            const auto& m = r[k];
            std::printf("  %-8s %10.5f %12.5f %8.2f %7.4f %+7.2f%% %10.5f", k, m["relmse"].get<double>(),
                        m["relmse_trim"].get<double>(), m["psnr"].get<double>(), m["ssim"].get<double>(),
                        100.0 * m["bias"].get<double>(), m["relmse_lowfreq"].get<double>());
            if (flicker) std::printf(" %10.5f", m["flicker"].get<double>());
            std::printf("\n");
        }
    }
}

int compare_all(const DenoiseOptions& o) {
    int failures = 0;
    try {
        lf::PassSet ref(o.reference, o.max_pixels);
        for (const std::string& input : o.inputs) {
            try {
                lf::PassSet in(input, o.max_pixels);
                json r = {{"input_file", input}, {"reference_file", o.reference},
                          {"metrics", metrics_json(in.compare(ref, 0, "combined"))}};
                if (o.json) {
                    std::cout << r.dump(2) << std::endl;
                } else {
                    const auto& m = r["metrics"];
                    std::printf("%s: relMSE %.5f  relMSE-0.1%% %.5f  PSNR %.2f  SSIM %.4f\n", input.c_str(),
                                m["relmse"].get<double>(), m["relmse_trim"].get<double>(),
                                m["psnr"].get<double>(), m["ssim"].get<double>());
                }
            } catch (const lf::Exception& e) {
                std::fprintf(stderr, "cycles-filter: %s\n", e.what());
                ++failures;
            }
        }
    } catch (const lf::Exception& e) {
        std::fprintf(stderr, "cycles-filter: %s\n", e.what());
        return 1;
    }
    return failures ? 1 : 0;
}

}  // namespace

bool uses_window(const DenoiseOptions& o) {
    // A '#' pattern is a sequence of frames; files listed may be unrelated renders.
    const bool frames = std::any_of(o.inputs.begin(), o.inputs.end(), has_frame_pattern);
    return (o.temporal == "window" || (o.temporal.empty() && frames)) && window_radius(o) > 0;
}

bool uses_online(const DenoiseOptions& o) { return o.temporal == "online"; }

std::string temporal_mode(const DenoiseOptions& o) { return uses_online(o) ? "online" : uses_window(o) ? "window" : "off"; }

namespace {

// --history N alone means --temporal online; --temporal online alone, a history of
// kOnlineHistory. Returns why not where --history is given to another --temporal.
std::string set_history(DenoiseOptions& o) {
    const bool given = std::any_of(o.params.begin(), o.params.end(), [](const auto& p) { return p.first == "history"; });
    if (given && o.temporal.empty()) o.temporal = "online";
    if (given && !uses_online(o)) return "--history is the length of --temporal online's history, not of --temporal " + o.temporal;
    if (!given && uses_online(o)) o.params.emplace_back("history", std::to_string(kOnlineHistory));
    return {};
}

// The neighbours of job k online: the previous frame, as `last` holds it where it was denoised
// just before (with its history), else opened from its file (a shard's first frame: its own
// samples are the history).
std::map<int, lf::PassSet> online_neighbour(const JobList& list, size_t k, const std::pair<std::string, lf::PassSet>& last,
                                            OpenFrames& open, long long max_pixels, std::vector<std::string>& warnings) {
    std::vector<std::pair<int, FrameFile>> frames;
    for (const auto& [offset, j] : window_of(list.all, list.first + k, 1)) {
        if (offset != -1) continue;
        if (!last.first.empty() && last.first == j->input) {
            open.window(list.jobs[k].input, {}, max_pixels, warnings);
            return {{-1, last.second}};
        }
        frames.emplace_back(-1, FrameFile{j->input, j->half_b});
    }
    return open.window(list.jobs[k].input, frames, max_pixels, warnings);
}

}  // namespace

int denoise_main(int argc, char** argv) {
    DenoiseOptions o;
    CLI::App app{kDescription, "cycles-filter"};
    app.formatter(std::make_shared<CLI::Formatter>());
    app.get_formatter()->column_width(34);
    app.add_option("INPUT", o.inputs,
                   "Cycles multilayer EXR render(s), or a frame pattern such as render_####.exr; never modified")
        ->required();
    auto* out_opt = app.add_option("-o,--output", o.output,
                                   "output EXR; for several inputs a folder, or a pattern such as out_####.exr");
    app.add_flag("--halves", o.halves,
                 "INPUT is two half renders A B of one frame (N/2 samples each, Cycles' sample_offset 0 and N/2): "
                 "the output is their denoised mean, filtered with each pixel's variance measured from them");
    app.add_option("--full", o.full,
                   "with --halves: the whole N-sample render too (a file, or a '#' pattern as the halves are); "
                   "the halves are refused unless their mean is it");
    app.add_option("--frames", o.frames, "frames of a '#' pattern INPUT: 1-48, 1,3,10-20, 1-48x2 (default: those on disk)");
    app.add_flag("--skip-missing", o.skip_missing, "denoise the frames there are; without it a missing frame stops the run");
    app.add_option("--shard", o.shard, "I/N: denoise only the I-th of N equal, contiguous shares of the frames (a farm's tasks)");
    app.add_flag("--resume", o.resume, "skip frames whose output exists, made from the same input with the same settings");
    app.add_option("--temporal", o.temporal,
                   "off: each frame alone; window: each frame with its neighbours (--window K each side), "
                   "reprojected through the Vector pass (default for a '#' frame pattern); online: each frame "
                   "with the history of those before it (--history N frames, " + std::to_string(kOnlineHistory) +
                       " unless given), one reprojection a frame")
        ->check(CLI::IsMember({"off", "window", "online"}));
    app.add_flag("--compare", o.compare, "score each INPUT's Combined against --reference as it is, without denoising (no -o)");
    app.add_option("--filter", o.filter, "filter type: " + filter_type_list() + " (cycles-filter params: what each does)")
        ->capture_default_str();
    app.add_option("--layer", o.layer, param_doc("view_layer"));
    app.add_option("--reference", o.reference, "high-sample render (multilayer with Combined, or plain RGB EXR): print relMSE, PSNR, SSIM of input and output");
    app.add_flag("--json", o.json, "print one JSON object per input instead of text");
    app.add_option("--threads", o.threads, param_doc("threads"))->capture_default_str();
    app.add_option("--png", o.png, "also write a display-referred PNG preview of the result");
    app.add_option("--png-noisy", o.png_noisy, "also write a PNG preview of the noisy input");
    app.add_option("--view", o.view, "view transform for PNGs, from Blender's OpenColorIO config (Standard, Filmic, ...)")->capture_default_str();
    app.add_flag("--passes", o.passes, param_doc("passes"));
    app.add_option("--max-pixels", o.max_pixels, "refuse inputs with more pixels than this, before reading them")->capture_default_str();
    app.add_flag("-q,--quiet", o.quiet, "no progress bar");
    app.add_option("--compression", o.compression,
                   "the output's EXR compression, all lossless: input (the input's own), zip, zips, piz, rle, "
                   "or none (fastest to write, about 4x larger)")
        ->check(CLI::IsMember({"input", "none", "rle", "zips", "zip", "piz"}))
        ->capture_default_str();
    app.add_option("--zip-level", o.zip_level,
                   "ZIP effort: 0 writes fastest; 1 to 12 take longer for smaller files (4 makes them "
                   "the size of zlib's default, about 2% smaller than 0)")
        ->check(CLI::Range(0, 12))
        ->capture_default_str();
    // Filter parameters, from the library's table: each is passed to the filter by name
    // (--sigma-albedo -> "sigma_albedo"); only those given are set, the rest keep their defaults.
    auto* g = app.add_option_group("Filter parameters", "set by name; each filter takes those listed for it");
    for (const ParamOption& p : param_options()) {
        if (!p.affects_result) continue;  // how the run goes: the options above
        const std::string name = p.name;
        g->add_option_function<std::string>(p.option, [&o, name](const std::string& v) { o.params.emplace_back(name, v); },
                                            p.help)
            ->type_name(p.type == LF_PARAM_INT ? "INT" : p.type == LF_PARAM_FLOAT ? "FLOAT" : "TEXT");
    }
    app.footer(std::string("libfilter ") + lfGetVersionString());
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        std::cout << app.help();
        return 0;
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "cycles-filter: %s\nRun 'cycles-filter --help' for usage.\n", e.what());
        return 2;
    }
    if (const std::string why = set_history(o); !why.empty()) {
        std::fprintf(stderr, "cycles-filter: %s\nRun 'cycles-filter --help' for usage.\n", why.c_str());
        return 2;
    }
    if (o.compare) {
        if (o.reference.empty()) {
            std::fprintf(stderr, "cycles-filter: --compare needs --reference\n");
            return 2;
        }
        return compare_all(o);
    }
    if (!*out_opt) {
        std::fprintf(stderr, "cycles-filter: -o OUTPUT is required\nRun 'cycles-filter --help' for usage.\n");
        return 2;
    }
    try {  // the filter type and its parameters are usage: check them before any file
        lf::Filter f(o.filter);
        for (const auto& [name, value] : o.params) set_param(f, o.filter, name, value);
        f.set("threads", o.threads);
    } catch (const lf::Exception& e) {
        std::fprintf(stderr, "cycles-filter: %s\nRun 'cycles-filter --help' for usage.\n", e.what());
        return 2;
    }
    JobList list;
    try {
        list = expand_jobs(o);
    } catch (const std::invalid_argument& e) {
        std::fprintf(stderr, "cycles-filter: %s\nRun 'cycles-filter --help' for usage.\n", e.what());
        return 2;
    }
    for (const std::string& m : list.skipped) std::fprintf(stderr, "cycles-filter: %s: missing, skipped (--skip-missing)\n", m.c_str());
    if (!list.missing.empty()) {
        for (const std::string& m : list.missing) std::fprintf(stderr, "cycles-filter: %s: missing frame\n", m.c_str());
        std::fprintf(stderr, "cycles-filter: %zu frame(s) missing; nothing denoised (--skip-missing denoises the others)\n",
                     list.missing.size());
        return 1;
    }
    const bool sequence = several_outputs(o);
    if (sequence && !fs::is_directory(o.output) && fs::exists(o.output)) {
        std::fprintf(stderr, "cycles-filter: several inputs need -o to be a folder or a '#' pattern\n");
        return 2;
    }
    std::error_code ec;
    for (const Job& j : list.jobs) {
        const fs::path folder = fs::path(j.output).parent_path();
        if (!folder.empty() && !fs::exists(folder) && sequence) fs::create_directories(folder, ec);
        if (ec) {
            std::fprintf(stderr, "cycles-filter: %s: cannot create folder: %s\n", folder.c_str(), ec.message().c_str());
            return 1;
        }
    }
    int failures = 0;
    FrameShape shape;
    OpenFrames open;
    ScoredFrame scored;
    SequenceScore summary;
    std::set<std::string> said;
    const bool window = uses_window(o), online = uses_online(o);
    std::pair<std::string, lf::PassSet> last;  // online: the input denoised last, and its pass set
    for (size_t k = 0; k < list.jobs.size(); ++k) {
        const Job& job = list.jobs[k];
        const std::string label = list.jobs.size() > 1 ? "[" + std::to_string(k + 1) + "/" + std::to_string(list.jobs.size()) + "] " : "";
        try {
            std::vector<std::string> window_warnings;
            std::vector<std::pair<int, FrameFile>> frames;
            if (window)
                for (const auto& [offset, j] : window_of(list.all, list.first + k, window_radius(o)))
                    frames.emplace_back(offset, FrameFile{j->input, j->half_b});
            const std::map<int, lf::PassSet> neighbours =
                online ? online_neighbour(list, k, last, open, o.max_pixels, window_warnings)
                       : open.window(job.input, frames, o.max_pixels, window_warnings);
            last = {};
            lf::PassSet done;
            json r = denoise_one(o, job, label, sequence ? &shape : nullptr, neighbours, window_warnings, &scored,
                                 online ? &done : nullptr);
            if (online && !r.contains("skipped")) last = {job.input, done};
            summary.add(r);
            if (o.json) std::cout << r.dump(2) << std::endl;
            else if (r.contains("skipped")) std::printf("%s: %s\n", job.output.c_str(), r["skipped"].get<std::string>().c_str());
            else print_text(r, said);
        } catch (const lf::Exception& e) {
            std::fprintf(stderr, "cycles-filter: %s\n", e.what());
            ++failures;
        } catch (const std::exception& e) {
            std::fprintf(stderr, "cycles-filter: %s: %s\n", job.input.c_str(), e.what());
            ++failures;
        }
    }
    if (!o.json && summary.frames > 1) summary.print();
    return failures ? 1 : 0;
}

}  // namespace cli
