#include "cycles/header_note.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <utility>

namespace lf {
namespace {

// The note's JSON object after either prefix; null where there is none or it does not parse.
nlohmann::json note_of(const ExrFile& file) {
    const std::string note = file.attribute("Note");
    for (const std::string prefix : {kHeaderNotePrefix, kCameraNotePrefix})
        if (note.rfind(prefix, 0) == 0) {
            nlohmann::json j = nlohmann::json::parse(note.substr(prefix.size()), nullptr, false);
            return j.is_object() ? j : nlohmann::json();
        }
    return {};
}

// A number of the note's object `o` at `key` into `out`; false where it is absent or not a
// finite number.
bool read_number(const nlohmann::json& o, const char* key, double& out) {
    const auto it = o.find(key);
    if (it == o.end() || !it->is_number()) return false;
    out = it->get<double>();
    return std::isfinite(out);
}

// Two numbers, the note's object `o`'s array at `key`, into out; false where it is absent, not
// two numbers, or not finite.
bool read_pair(const nlohmann::json& o, const char* key, double out[2]) {
    const auto a = o.find(key);
    if (a == o.end() || !a->is_array() || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number()) return false;
    out[0] = (*a)[0].get<double>(), out[1] = (*a)[1].get<double>();
    return std::isfinite(out[0]) && std::isfinite(out[1]);
}

// A fisheye camera's field of view and (equisolid) its lens and sensor, from the note's
// "panorama"; false where they are there but malformed. A note without them leaves the camera
// a panorama whose motion is not followed.
bool read_fisheye(const nlohmann::json& pano, bool equisolid, Camera& c) {
    if (!pano.contains("fov")) return true;
    Camera::Fisheye f;
    f.equisolid = equisolid;
    if (!read_number(pano, "fov", f.fov)) return false;
    if (equisolid) {
        double sensor[2];
        if (!read_number(pano, "lens", f.lens) || !read_pair(pano, "sensor", sensor)) return false;
        f.sensor_width = sensor[0], f.sensor_height = sensor[1];
    }
    c.fisheye = f;
    return true;
}

// An equirectangular camera's range, or a fisheye's lens, from the note's "panorama" (a PANO
// camera's); false where it is malformed.
bool read_panorama(const nlohmann::json& pano, Camera& c) {
    const std::string type = pano.value("type", "");
    if (type == "FISHEYE_EQUIDISTANT" || type == "FISHEYE_EQUISOLID")
        return read_fisheye(pano, type == "FISHEYE_EQUISOLID", c);
    if (type != "EQUIRECTANGULAR") return true;
    double range[4];  // longitude min and max, latitude min and max
    if (!read_pair(pano, "longitude", range) || !read_pair(pano, "latitude", range + 2)) return false;
    c.equirectangular = Camera::Equirectangular{range[0], range[1], range[2], range[3]};
    return true;
}

}  // namespace

std::optional<Camera> camera_of(const ExrFile& file) {
    const nlohmann::json j = note_of(file);
    if (!j.is_object()) return std::nullopt;
    Camera c;
    for (const auto& [key, m] : {std::pair{"world", &c.world}, std::pair{"projection", &c.projection}}) {
        const auto it = j.find(key);
        if (it == j.end() || !it->is_array() || it->size() != 16) return std::nullopt;
        for (size_t k = 0; k < 16; ++k) {
            if (!(*it)[k].is_number()) return std::nullopt;
            (*m)[k] = (*it)[k].get<double>();
            if (!std::isfinite((*m)[k])) return std::nullopt;
        }
    }
    const auto blur = j.find("motion_blur");
    if (blur != j.end() && !blur->is_boolean()) return std::nullopt;
    c.motion_blur = blur != j.end() && blur->get<bool>();
    const auto type = j.find("type");
    if (type != j.end() && !type->is_string()) return std::nullopt;
    c.panoramic = type != j.end() && type->get<std::string>() == "PANO";
    const auto pano = j.find("panorama");
    if (pano != j.end() && !pano->is_object()) return std::nullopt;
    if (c.panoramic && pano != j.end() && !read_panorama(*pano, c)) return std::nullopt;
    return c;
}

std::optional<SampleRange> samples_of(const ExrFile& file) {
    const nlohmann::json j = note_of(file);
    if (!j.is_object()) return std::nullopt;
    const auto s = j.find("samples");
    if (s == j.end() || !s->is_object()) return std::nullopt;
    SampleRange r;
    for (const auto& [key, v] : {std::pair{"seed", &r.seed}, std::pair{"offset", &r.offset}, std::pair{"count", &r.count}}) {
        const auto it = s->find(key);
        if (it == s->end() || !it->is_number_integer()) return std::nullopt;
        *v = it->get<long long>();
    }
    const auto animated = s->find("animated_seed");
    if (animated == s->end() || !animated->is_boolean()) return std::nullopt;
    r.animated_seed = animated->get<bool>();
    if (r.offset < 0 || r.count < 1) return std::nullopt;
    return r;
}

std::string note_with_samples(const ExrFile& file, const SampleRange& r) {
    nlohmann::json j = note_of(file);
    if (!j.is_object()) return "";
    j["samples"] = {{"seed", r.seed}, {"animated_seed", r.animated_seed}, {"offset", r.offset}, {"count", r.count}};
    return kHeaderNotePrefix + j.dump();
}

}  // namespace lf
