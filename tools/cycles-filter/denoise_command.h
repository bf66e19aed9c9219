// `cycles-filter INPUT... -o OUTPUT`: denoise renders, and `--compare`: score files as they are.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace cli {

struct DenoiseOptions {
    std::vector<std::string> inputs;
    std::string output, filter = "auto", layer, reference, png, png_noisy, view = "Standard";
    bool json = false, passes = false, quiet = false, compare = false;
    int threads = 0;
    std::string compression = "input";  // of the output: lossless, see --help
    int zip_level = 0;
    long long max_pixels = 1ll << 28;
    std::string frames, shard;  // --frames 1-48 for '#' patterns; --shard I/N
    bool skip_missing = false, resume = false;
    bool halves = false;  // INPUT is two half renders A B (Cycles' sample_offset 0 and N/2)
    std::string full;     // --full: the whole render of the halves, to check them against
    std::string temporal;  // --temporal off|window|online; empty: window for a '#' pattern, off otherwise
    std::vector<std::pair<std::string, std::string>> params;  // filter parameters given, as text
};

/// Whether the run denoises a window of frames: --temporal, by default for a '#' pattern.
bool uses_window(const DenoiseOptions& o);
/// Whether the run denoises each frame online, with the previous frame's history: --temporal online.
bool uses_online(const DenoiseOptions& o);
/// How the run treats a sequence's frames: "window", "online" or "off".
std::string temporal_mode(const DenoiseOptions& o);

/// --temporal online's history without --history: the longest, in frames.
constexpr int kOnlineHistory = 2;

/// Parses the command line and runs; returns the exit status (0, 1 input/output, 2 usage).
int denoise_main(int argc, char** argv);

}  // namespace cli
