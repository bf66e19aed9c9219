// What a run denoises: its inputs expanded into jobs (frame patterns with --frames, lists,
// folders), each with its output, this shard's share of them (--shard), and what marks an
// output as made from the same input with the same settings (--resume).
#pragma once

#include <string>
#include <vector>

#include "denoise_command.h"

namespace cli {

struct Job {
    std::string input, output;
    std::string half_b;  // --halves: the second half of the render (input is the first)
    std::string full;    // --full: the whole render the halves must make (checked before denoising)
    int frame = -1;      // the frame number of a '#' pattern INPUT; -1 for a file given as it is
    std::string pattern;  // that INPUT
};

struct JobList {
    std::vector<Job> jobs;              // this shard's, in order
    std::vector<Job> all;               // every shard's, in order: the frames a window reads
    size_t first = 0;                   // where jobs[0] is in all
    std::vector<std::string> missing;   // frames of a range that do not exist (an error unless --skip-missing)
    std::vector<std::string> skipped;   // missing frames skipped (--skip-missing)
    size_t total = 0;                   // jobs over every shard
};

/// Expands o.inputs. Throws std::invalid_argument for a usage error (a bad --frames or
/// --shard, --frames without a '#' pattern, a pattern output for inputs without one).
JobList expand_jobs(const DenoiseOptions& o);

/// The jobs of `all` a window of k frames each side of all[at] reads, by offset: for a
/// pattern's frames, the frames at frame +- 1..k that exist; for files given as they are,
/// their neighbours in the order given. A window stops at the first frame missing.
std::vector<std::pair<int, const Job*>> window_of(const std::vector<Job>& all, size_t at, int k);

/// True if the run writes several files (so -o names a folder or a '#' pattern).
bool several_outputs(const DenoiseOptions& o);

/// The text recorded in an output's header (cyclesFilter.settings): the library's version,
/// the filter and the parameters given, the output's compression, and the input's size and
/// modification time. An output whose record equals this one is up to date.
std::string settings_record(const DenoiseOptions& o, const std::string& input, const std::string& half_b = "");

}  // namespace cli
