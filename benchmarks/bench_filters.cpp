// Filter speed on a real Cycles render with all light passes: filter time only (the passes
// are decoded once, outside the timed loop), per filter and thread count.
//   bench_filters --benchmark_filter=... with LF_BENCH_EXR=render.exr (default: 1080p sample)
//   --benchmark_repetitions=8 adds the fastest of the 8 runs (_min) to the mean and median.
// LF_BENCH_HALVES=a.exr,b.exr also times BM_FilterHalves: the same filters on two half renders
// of one frame (the variance measured from them), beside BM_Filter on the whole render.
// LF_BENCH_LANES=8 (or 4) runs the kernels of an AVX2 (or baseline x86-64) machine here.
// Render the workload with benchmarks/render_input.sh glass_1080p.exr.
// LF_BENCH_FRAMES=render_####.exr (frames 1-5 of an animation with the Vector pass, such as
// samples/render.py --scene moving --frames 1-5) times BM_Temporal: `auto` on frame 3 alone,
// online (frame 2's history, made from frames 1 and 2), and with the window of frames 1-5;
// and BM_LendFrame: what a frame lends a window, made once per frame of a sequence.
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pipeline/view_layer_denoiser.h"
#include "simd/vec.h"

namespace {

const char* kTypes[] = {"separable", "atrous", "manifold", "bilateral", "auto", "regression"};

// The first view layer of `f`, loaded.
lf::LoadedViewLayer first_layer(const lf::ExrFile& f) { return lf::load_view_layer(f, f.layers().at(0)); }

const lf::LoadedViewLayer& workload() {
    static const lf::LoadedViewLayer loaded = [] {
        const char* path = std::getenv("LF_BENCH_EXR");
        return first_layer(lf::open_exr(path ? path : "glass_1080p.exr"));
    }();
    return loaded;
}

// LF_BENCH_HALVES's two halves as one render; an empty layer where it is not set.
const lf::LoadedViewLayer& halves_workload() {
    static const lf::LoadedViewLayer loaded = [] {
        const char* env = std::getenv("LF_BENCH_HALVES");
        const std::string pair = env ? env : "";
        const size_t comma = pair.find(',');
        if (comma == std::string::npos) return lf::LoadedViewLayer{};
        return first_layer(lf::open_exr_halves(pair.substr(0, comma), pair.substr(comma + 1)));
    }();
    return loaded;
}

void time_filter(benchmark::State& state, const lf::LoadedViewLayer& in) {
    lf::FilterSettings s;
    s.type = kTypes[state.range(0)];
    if (s.type == "bilateral") s.bilateral.radius = 8;
    tbb::task_arena arena(int(state.range(1)));
    std::map<std::string, double> stage_ms;
    for (auto _ : state) {
        state.PauseTiming();
        lf::LoadedViewLayer copy = in;  // process_view_layer consumes its input; the copy is not timed
        state.ResumeTiming();
        lf::ViewLayerResult r;
        arena.execute([&] { r = lf::process_view_layer(std::move(copy), s, false); });
        benchmark::DoNotOptimize(r.denoised.data.data());
        for (const auto& [stage, ms] : r.stage_ms) stage_ms[stage] += ms;
    }
    // Where the time goes (mean per run): prepare, stack, filter, recombine.
    for (const auto& [stage, ms] : stage_ms) state.counters[stage + "_ms"] = ms / double(state.iterations());
    state.SetLabel(s.type + " " + std::to_string(in.width) + "x" + std::to_string(in.height));
    state.counters["Mpix/s"] = benchmark::Counter(double(in.width) * in.height * state.iterations() / 1e6,
                                                  benchmark::Counter::kIsRate);
}

void BM_Filter(benchmark::State& state) { time_filter(state, workload()); }

void BM_FilterHalves(benchmark::State& state) {
    const lf::LoadedViewLayer& in = halves_workload();
    if (in.px.empty()) {
        state.SkipWithError("set LF_BENCH_HALVES=a.exr,b.exr");
        return;
    }
    time_filter(state, in);
}
BENCHMARK(BM_FilterHalves)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {2}})
    ->ArgNames({"filter", "threads"})
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Frame k of LF_BENCH_FRAMES, loaded with its Vector pass.
lf::LoadedViewLayer frame(int k) {
    const char* env = std::getenv("LF_BENCH_FRAMES");
    std::string path = env ? env : "";
    const size_t hash = path.find("####");
    if (hash == std::string::npos) return {};
    char digits[8];
    std::snprintf(digits, sizeof digits, "%04d", k);
    path.replace(hash, 4, digits);
    const lf::ExrFile f = lf::open_exr(path);
    return lf::load_view_layer(f, f.layers().at(0), true);
}

// Frame 3 and what each temporal mode gives it: the window's frames 1, 2, 4, 5 as they lend
// themselves, and frame 2's online history (frame 1's made first, as a sequence does).
struct TemporalWorkload {
    lf::LoadedViewLayer here;
    lf::FrameWindow window, online;
};
const TemporalWorkload& temporal_workload() {
    static const TemporalWorkload w = [] {
        TemporalWorkload t;
        t.here = frame(3);
        if (t.here.px.empty()) return t;
        const lf::FilterSettings s;
        for (int k : {1, 2, 4, 5}) t.window.frames[k - 3] = std::make_shared<const lf::TemporalFrame>(lf::temporal_frame(frame(k), s));
        t.online.history = 2;
        t.online.frames[-1] = lf::process_view_layer(frame(1), s, false, {}, &t.online).history;
        t.online.frames[-1] = lf::process_view_layer(frame(2), s, false, {}, &t.online).history;
        return t;
    }();
    return w;
}

void BM_Temporal(benchmark::State& state) {
    const TemporalWorkload& w = temporal_workload();
    if (w.here.px.empty()) {
        state.SkipWithError("set LF_BENCH_FRAMES=render_####.exr");
        return;
    }
    const char* modes[] = {"alone", "online", "window"};
    const lf::FrameWindow* window[] = {nullptr, &w.online, &w.window};
    const int mode = int(state.range(0));
    const lf::FilterSettings s;
    tbb::task_arena arena(2);
    std::map<std::string, double> stage_ms;
    for (auto _ : state) {
        state.PauseTiming();
        lf::LoadedViewLayer copy = w.here;
        if (mode == 0) copy.px.erase(lf::Pass::Vector);  // as a frame alone is loaded
        state.ResumeTiming();
        lf::ViewLayerResult r;
        arena.execute([&] { r = lf::process_view_layer(std::move(copy), s, false, {}, window[mode]); });
        benchmark::DoNotOptimize(r.denoised.data.data());
        for (const auto& [stage, ms] : r.stage_ms) stage_ms[stage] += ms;
        state.counters["frames_per_pixel"] = r.window.mean_samples;
    }
    for (const auto& [stage, ms] : stage_ms) state.counters[stage + "_ms"] = ms / double(state.iterations());
    state.SetLabel(std::string("auto, ") + modes[mode] + ", " + std::to_string(w.here.width) + "x" +
                   std::to_string(w.here.height));
}
BENCHMARK(BM_Temporal)
    ->DenseRange(0, 2)
    ->ArgName("mode")
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

// One neighbour of a window at 1080p, as the window reprojects it: frame 1 at frame 2's pixels
// (frame 2's guides and Vector pass). part 0: the positions and the guides' tests alone;
// part 1: those and the fetch of the stack (bilinear) and the colours (Catmull-Rom).
void BM_Reproject(benchmark::State& state) {
    const TemporalWorkload& w = temporal_workload();
    if (w.here.px.empty()) {
        state.SkipWithError("set LF_BENCH_FRAMES=render_####.exr");
        return;
    }
    const lf::TemporalFrame &here = *w.window.frames.at(-1), &there = *w.window.frames.at(-2);
    const lf::ReprojectionTests tests;
    const lf::GuideBounds bounds = lf::guide_bounds(here.guides, tests.neighbourhood);
    const std::vector<const lf::Image*> chain = {&here.vector};
    tbb::task_arena arena(2);
    long long kept = 0;
    for (auto _ : state) {
        arena.execute([&] {
            if (state.range(0) == 0) {
                kept = lf::reproject_positions(here.stack.width, here.stack.height, chain, lf::Towards::Previous,
                                               here.guides, bounds, there.guides, tests).counts.kept;
            } else {
                const lf::Reprojected r =
                    lf::reproject({&there.stack, &there.colour_planes}, chain, lf::Towards::Previous, here.guides, bounds,
                                  there.guides, tests, {lf::Resample::Bilinear, lf::Resample::CatmullRom});
                kept = r.counts.kept;
                benchmark::DoNotOptimize(r.planes.data.data());
            }
        });
    }
    state.counters["kept"] = double(kept);
}
BENCHMARK(BM_Reproject)
    ->DenseRange(0, 1)
    ->ArgName("part")
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_LendFrame(benchmark::State& state) {
    const TemporalWorkload& w = temporal_workload();
    if (w.here.px.empty()) {
        state.SkipWithError("set LF_BENCH_FRAMES=render_####.exr");
        return;
    }
    const lf::FilterSettings s;
    tbb::task_arena arena(2);
    for (auto _ : state) {
        state.PauseTiming();
        lf::LoadedViewLayer copy = w.here;
        state.ResumeTiming();
        lf::TemporalFrame f;
        arena.execute([&] { f = lf::temporal_frame(std::move(copy), s); });
        benchmark::DoNotOptimize(f.stack.data.data());
    }
}
BENCHMARK(BM_LendFrame)
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

BENCHMARK(BM_Filter)
    ->ArgsProduct({{0, 1, 2, 3, 4, 5}, {1, 2}})
    ->ArgNames({"filter", "threads"})
    // With --benchmark_repetitions, the fastest run besides the mean: on a shared machine the
    // other tenants only ever add time, so the minimum is the figure that repeats.
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

// Denormals: the light passes and Combined scaled by 1e-30, so that the filters' products of
// weights and values fall into the denormal range, against the same render unscaled. (Inputs
// already denormal are flushed on load.) The colour passes stay, so the recombination holds.
void BM_Denormals(benchmark::State& state) {
    lf::LoadedViewLayer in = workload();
    in.scans.clear();  // the passes change below: process_view_layer scans them again
    const float scale = state.range(0) ? 1e-30f : 1.0f;
    for (auto& [pass, im] : in.px) {
        const std::string name = lf::pass_name(pass);
        const bool color = name.size() > 3 && name.compare(name.size() - 3, 3, "Col") == 0;
        if (!color && name.rfind("Denoising", 0) != 0)
            for (float& v : im.data) v *= scale;
    }
    lf::FilterSettings s;
    s.type = "atrous";
    tbb::task_arena arena(2);
    for (auto _ : state) {
        state.PauseTiming();
        lf::LoadedViewLayer copy = in;
        state.ResumeTiming();
        lf::ViewLayerResult r;
        arena.execute([&] { r = lf::process_view_layer(std::move(copy), s, false); });
        benchmark::DoNotOptimize(r.denoised.data.data());
        state.counters["terms_filtered"] = double(std::count_if(r.terms.begin(), r.terms.end(),
                                                                [](const lf::TermResult& t) { return t.filtered; }));
    }
    state.SetLabel(state.range(0) ? "values near 1e-30" : "values as rendered");
}
BENCHMARK(BM_Denormals)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(1.0);

}  // namespace

int main(int argc, char** argv) {
    if (const char* lanes = std::getenv("LF_BENCH_LANES")) lf::limit_machine_lanes(std::atoi(lanes));
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
    benchmark::AddCustomContext("vector_lanes", std::to_string(lf::machine_lanes()));
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
