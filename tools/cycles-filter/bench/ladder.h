// The bench's inputs: a folder of scenes, each a ladder of renders at rising sample counts
// and a reference, and the settings swept per filter.
#pragma once

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cli::bench {

struct Scene {
    std::string name;
    std::map<int, std::filesystem::path> renders;  // spp -> file
    /// spp -> the two halves of that budget (<scene>_<N>spp_A.exr and _B.exr), where a render
    /// of N spp is there too
    std::map<int, std::pair<std::filesystem::path, std::filesystem::path>> halves;
    std::filesystem::path reference;
    /// spp -> an animation's frames at that spp (<scene>_<N>spp_####.exr), by frame number
    std::map<int, std::map<int, std::filesystem::path>> sequences;
    /// the animation's reference frames (reference_####.exr), by frame number
    std::map<int, std::filesystem::path> reference_frames;
};

/// The label of a sequence measurement: the setting, frame by frame or with a window.
/// How an animation's frames are denoised: each alone, with a window of frames, or online
/// (with the history of the frames before).
enum class Temporal { Off, Window, Online };
constexpr Temporal kTemporalModes[] = {Temporal::Off, Temporal::Window, Temporal::Online};
std::string sequence_label(const std::string& setting, Temporal t);

/// The label of a setting run on two halves: "<setting>, halves".
std::string halves_label(const std::string& setting);

/// DIR/<scene>/<scene>_<N>spp.exr with DIR/<scene>/reference.exr, sorted by scene name; the
/// halves of the same budgets, <scene>_<N>spp_A.exr and _B.exr; and animations,
/// <scene>_<N>spp_####.exr with reference_####.exr (a scene may have only those).
std::vector<Scene> find_scenes(const std::filesystem::path& dir);

/// One setting of a filter: its label and the parameters it sets (name -> value).
struct Setting {
    std::string filter, label;
    nlohmann::json params;
};
/// A small sweep per filter (kernel size or levels, and strength); the first is the default.
/// quick: the first only.
std::vector<Setting> sweep(const std::string& filter, bool quick);

/// Cycles' render time "MM:SS.cc" or "HH:MM:SS.cc" in seconds; -1 if it is not one.
double parse_time(const std::string& t);

}  // namespace cli::bench
