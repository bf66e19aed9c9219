// The frames a window of frames reads around the frame being denoised, kept open for as long
// as a window needs them: each pass set keeps what it lends a window (its light terms, colours,
// guides and vectors) for the next frame's, so that a sequence reads each neighbour once.
#pragma once

#include <libfilter/filter.hpp>

#include <map>
#include <string>
#include <utility>
#include <vector>

namespace cli {

/// One frame a window may read: its render (and second half, for two halves).
struct FrameFile {
    std::string input, half_b;
};

class OpenFrames {
public:
    /// The pass sets of `window` (offset -> frame) around the frame `here`, opened where
    /// not open yet; those in no later window are closed (`here` stays open if it is: the
    /// next frames' windows need what it lends). A frame that cannot be opened is left out,
    /// and a warning naming it is added to `warnings`.
    std::map<int, lf::PassSet> window(const std::string& here, const std::vector<std::pair<int, FrameFile>>& window,
                                      long long max_pixels, std::vector<std::string>& warnings);

private:
    std::map<std::string, lf::PassSet> open_;
};

/// Sets `neighbours` on `f` (lfSetFilterNeighbour).
void set_neighbours(lf::Filter& f, const std::map<int, lf::PassSet>& neighbours);

}  // namespace cli
