#include "frame_sequence.h"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <set>
#include <stdexcept>

namespace fs = std::filesystem;

namespace cli {
namespace {

// [begin, end) of the last run of '#' in the file name of `path`; begin == end if none.
std::pair<size_t, size_t> last_run(const std::string& path) {
    const size_t name = path.find_last_of('/') == std::string::npos ? 0 : path.find_last_of('/') + 1;
    const size_t end = path.find_last_of('#');
    if (end == std::string::npos || end < name) return {0, 0};
    size_t begin = end;
    while (begin > name && path[begin - 1] == '#') --begin;
    return {begin, end + 1};
}

bool all_digits(const std::string& s) {
    return !s.empty() && s.size() <= 9 && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); });
}

int to_int(const std::string& s, const std::string& error) {
    if (!all_digits(s)) throw std::invalid_argument(error);
    return std::stoi(s);
}

}  // namespace

bool has_frame_pattern(const std::string& path) {
    const auto [b, e] = last_run(path);
    return e > b;
}

std::string frame_path(const std::string& pattern, int frame) {
    const auto [b, e] = last_run(pattern);
    std::string digits = std::to_string(frame);
    if (digits.size() < e - b) digits.insert(0, e - b - digits.size(), '0');
    return pattern.substr(0, b) + digits + pattern.substr(e);
}

std::vector<int> frames_on_disk(const std::string& pattern) {
    const auto [b, e] = last_run(pattern);
    const fs::path dir = fs::path(pattern.substr(0, b)).parent_path();
    const std::string folder = dir.empty() ? "." : dir.string();
    const std::string before = fs::path(pattern.substr(0, b) + "X").filename().string();
    const std::string prefix = before.substr(0, before.size() - 1), suffix = pattern.substr(e);
    std::vector<int> frames;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(folder, ec)) {
        const std::string n = entry.path().filename().string();
        if (n.size() < prefix.size() + suffix.size() + (e - b) || n.compare(0, prefix.size(), prefix) != 0 ||
            n.compare(n.size() - suffix.size(), suffix.size(), suffix) != 0)
            continue;
        const std::string mid = n.substr(prefix.size(), n.size() - prefix.size() - suffix.size());
        if (!all_digits(mid)) continue;
        const int f = std::stoi(mid);
        if (frame_path(pattern, f) == (dir.empty() ? n : (dir / n).string())) frames.push_back(f);  // padded as named
    }
    std::sort(frames.begin(), frames.end());
    return frames;
}

std::vector<int> parse_frames(const std::string& spec) {
    const std::string bad = "'" + spec + "' is not a frame list such as 1-48, 1,3,10-20 or 1-48x2";
    std::vector<int> frames;
    std::set<int> seen;
    size_t at = 0;
    while (at <= spec.size()) {
        const size_t comma = std::min(spec.find(',', at), spec.size());
        std::string part = spec.substr(at, comma - at);
        int step = 1;
        if (const size_t x = part.find('x'); x != std::string::npos) {
            step = to_int(part.substr(x + 1), bad);
            part = part.substr(0, x);
        }
        const size_t dash = part.find('-');
        const int first = to_int(part.substr(0, dash), bad);
        const int last = dash == std::string::npos ? first : to_int(part.substr(dash + 1), bad);
        if (last < first || step < 1)
            throw std::invalid_argument("'" + spec + "': a range must go up (" + part + ")");
        for (long long f = first; f <= last; f += step)
            if (seen.insert(int(f)).second) frames.push_back(int(f));
        at = comma + 1;
    }
    return frames;
}

std::pair<size_t, size_t> shard_range(const std::string& spec, size_t count) {
    const size_t slash = spec.find('/');
    const std::string bad = "'" + spec + "' is not a shard I/N with 1 <= I <= N";
    if (slash == std::string::npos) throw std::invalid_argument(bad);
    const int i = to_int(spec.substr(0, slash), bad), n = to_int(spec.substr(slash + 1), bad);
    if (n < 1 || i < 1 || i > n) throw std::invalid_argument(bad);
    return {count * size_t(i - 1) / size_t(n), count * size_t(i) / size_t(n)};
}

}  // namespace cli
