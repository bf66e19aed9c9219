#include "bench/ladder.h"

#include <algorithm>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;
using nlohmann::json;

namespace cli::bench {

std::vector<Setting> sweep(const std::string& f, bool quick) {
    std::vector<Setting> s;
    if (f == "auto") s = {{f, "strength 1", {{"strength", 1.0}}}, {f, "strength 0.5", {{"strength", 0.5}}},
                          {f, "strength 2", {{"strength", 2.0}}}};
    else if (f == "atrous") s = {{f, "levels 4", {{"levels", 4}}}, {f, "levels 5", {{"levels", 5}}}};
    else if (f == "separable") s = {{f, "radius 6", {{"radius", 6}}}, {f, "radius 3", {{"radius", 3}}}};
    else if (f == "bilateral") s = {{f, "radius 6", {{"radius", 6}}}, {f, "radius 3", {{"radius", 3}}}};
    else if (f == "manifold") s = {{f, "slices 2", {{"slices", 2}}}, {f, "slices 4", {{"slices", 4}}}};
    else s = {{f, "defaults", json::object()}};
    if (quick) s.resize(1);
    return s;
}

std::string halves_label(const std::string& setting) { return setting + ", halves"; }

std::string sequence_label(const std::string& setting, Temporal t) {
    return setting + (t == Temporal::Window ? ", window of frames" : t == Temporal::Online ? ", online" : ", frame by frame");
}

double parse_time(const std::string& t) {
    double total = 0;
    std::stringstream ss(t);
    std::string part;
    while (std::getline(ss, part, ':')) {
        try {
            total = total * 60 + std::stod(part);
        } catch (...) {
            return -1;
        }
    }
    return t.empty() ? -1 : total;
}

std::vector<Scene> find_scenes(const fs::path& dir) {
    std::vector<Scene> out;
    for (const auto& e : fs::directory_iterator(dir)) {
        if (!e.is_directory()) continue;
        Scene s;
        s.name = e.path().filename().string();
        s.reference = e.path() / "reference.exr";
        const std::string name = std::regex_replace(s.name, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)");
        const std::regex re(name + R"(_(\d+)spp\.exr)"), half_a(name + R"(_(\d+)spp_A\.exr)");
        const std::regex frame(name + R"(_(\d+)spp_(\d+)\.exr)"), reference_frame(R"(reference_(\d+)\.exr)");
        for (const auto& f : fs::directory_iterator(e.path())) {
            std::smatch m;
            const std::string fn = f.path().filename().string();
            if (std::regex_match(fn, m, re)) s.renders[std::stoi(m[1])] = f.path();
            fs::path b = f.path();
            b.replace_filename(fn.substr(0, fn.size() > 6 ? fn.size() - 6 : 0) + "_B.exr");
            if (std::regex_match(fn, m, half_a) && fs::exists(b)) s.halves[std::stoi(m[1])] = {f.path(), b};
            if (std::regex_match(fn, m, frame)) s.sequences[std::stoi(m[1])][std::stoi(m[2])] = f.path();
            if (std::regex_match(fn, m, reference_frame)) s.reference_frames[std::stoi(m[1])] = f.path();
        }
        for (auto it = s.halves.begin(); it != s.halves.end();)  // compared with the render of their budget
            it = s.renders.count(it->first) ? std::next(it) : s.halves.erase(it);
        if (s.reference_frames.empty()) s.sequences.clear();
        if (!fs::exists(s.reference)) s.renders.clear(), s.halves.clear();
        if (!s.renders.empty() || !s.sequences.empty()) out.push_back(std::move(s));
    }
    std::sort(out.begin(), out.end(), [](auto& a, auto& b) { return a.name < b.name; });
    return out;
}

}  // namespace cli::bench
