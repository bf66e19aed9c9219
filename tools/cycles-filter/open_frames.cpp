#include "open_frames.h"

namespace cli {

std::map<int, lf::PassSet> OpenFrames::window(const std::string& here, const std::vector<std::pair<int, FrameFile>>& window,
                                              long long max_pixels, std::vector<std::string>& warnings) {
    std::map<std::string, lf::PassSet> keep;
    std::map<int, lf::PassSet> out;
    if (open_.count(here) && !window.empty()) keep[here] = open_.at(here);
    for (const auto& [offset, frame] : window) {
        auto it = open_.find(frame.input);
        try {
            lf::PassSet p = it != open_.end() ? it->second
                            : frame.half_b.empty() ? lf::PassSet(frame.input, max_pixels)
                                                   : lf::PassSet::halves(frame.input, frame.half_b, max_pixels);
            keep[frame.input] = p;
            out[offset] = p;
        } catch (const lf::Exception& e) {
            warnings.push_back("frame at offset " + std::to_string(offset) + " left out of the window: " + e.what());
        }
    }
    open_ = std::move(keep);
    return out;
}

void set_neighbours(lf::Filter& f, const std::map<int, lf::PassSet>& neighbours) {
    for (const auto& [offset, p] : neighbours) f.setNeighbour(offset, p);
}

}  // namespace cli
