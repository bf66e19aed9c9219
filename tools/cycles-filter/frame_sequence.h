// Frame sequences as Blender names them, and their share on a render farm.
//
// A run of '#' in a path stands for the frame number, zero-padded to the run's length:
// render_####.exr is render_0001.exr for frame 1 (a number wider than the run is written in
// full, as Blender does). The last run in the file name is the one replaced.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace cli {

/// True if the file name of `path` holds a run of '#'.
bool has_frame_pattern(const std::string& path);
/// `pattern` with its last run of '#' replaced by `frame`.
std::string frame_path(const std::string& pattern, int frame);
/// The frames of `pattern` that exist on disk, in order (a run of digits as long as the run
/// of '#', or longer, where the '#' are).
std::vector<int> frames_on_disk(const std::string& pattern);
/// "1-48", "1,3,10-20", "1-48x2" (every second frame): the frames, in order, without
/// repeats. Throws std::invalid_argument saying what is wrong.
std::vector<int> parse_frames(const std::string& spec);
/// "I/N" (1 <= I <= N): the part [begin, end) of `count` jobs that shard I of N takes,
/// contiguous, every job in exactly one shard. Throws std::invalid_argument.
std::pair<size_t, size_t> shard_range(const std::string& spec, size_t count);

}  // namespace cli
