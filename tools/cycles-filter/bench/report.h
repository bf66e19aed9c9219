// What a bench run wrote: the measurements of its scenes and filters, the consistency flags,
// and the files bench.json, bench.md and report.html.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench/journal.h"
#include "bench/ladder.h"

namespace cli::bench {

struct BenchRun {
    std::vector<Scene> scenes;
    std::vector<std::string> filters;
    bool quick = false;
    int threads = 0;
    std::filesystem::path out;
    const Journal* journal = nullptr;
    std::vector<nlohmann::json> rows;  // the measurements of these scenes and filters
    std::vector<nlohmann::json> sequence_rows;  // those on their animations (measure_sequence)
    nlohmann::json flags = nlohmann::json::array();

    /// The default setting's label of a filter ("" for the raw renders).
    std::string default_label(const std::string& filter) const;
    unsigned threads_used() const;
};

/// Fills run.rows and run.sequence_rows from the journal: every measurement of the run's
/// scenes and filters.
void collect_rows(BenchRun& run);
/// Consistency: error must fall as spp rises, and the mean stay the input's; flags rises,
/// stalls above the raw render, and a bias over 1%.
void flag_inconsistencies(BenchRun& run);

std::string cpu_model();
void write_bench_json(const BenchRun& run);
/// bench.md: a table per scene with the equal-time column, the summary, two halves against
/// one render, the animations frame by frame against a window of frames, the flags.
void write_bench_md(const BenchRun& run);
/// report.html with the Pareto plots and crops per scene (SVG, and PNG through rsvg-convert);
/// returns false where a PNG could not be written.
bool write_report_html(const BenchRun& run);

}  // namespace cli::bench
