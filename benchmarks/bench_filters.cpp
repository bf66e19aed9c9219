// Filter speed on a real Cycles render with all light passes: filter time only (the passes
// are decoded once, outside the timed loop), per filter and thread count.
//   bench_filters --benchmark_filter=... with LF_BENCH_EXR=render.exr (default: 1080p sample)
//   --benchmark_repetitions=8 adds the fastest of the 8 runs (_min) to the mean and median.
// LF_BENCH_HALVES=a.exr,b.exr also times BM_FilterHalves: the same filters on two half renders
// of one frame (the variance measured from them), beside BM_Filter on the whole render.
// LF_BENCH_LANES=8 (or 4) runs the kernels of an AVX2 (or baseline x86-64) machine here.
// Render the workload with benchmarks/render_input.sh glass_1080p.exr.
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "pipeline/view_layer_denoiser.h"
#include "simd/vec.h"

namespace {

const char* kTypes[] = {"separable", "atrous", "manifold", "bilateral", "auto"};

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
    ->ArgsProduct({{1, 4}, {2}})
    ->ArgNames({"filter", "threads"})
    ->ComputeStatistics("min", [](const std::vector<double>& v) { return *std::min_element(v.begin(), v.end()); })
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

BENCHMARK(BM_Filter)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {1, 2}})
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
