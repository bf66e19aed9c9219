#include "cycles/camera_note.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <utility>

namespace lf {

std::optional<Camera> camera_of(const ExrFile& file) {
    const std::string prefix = kCameraNotePrefix;
    const std::string note = file.attribute("Note");
    if (note.rfind(prefix, 0) != 0) return std::nullopt;
    const nlohmann::json j = nlohmann::json::parse(note.substr(prefix.size()), nullptr, false);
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
    if (c.panoramic && pano != j.end() && pano->value("type", "") == "EQUIRECTANGULAR") {
        double range[4];  // longitude min and max, latitude min and max
        int k = 0;
        for (const char* angle : {"longitude", "latitude"}) {
            const auto a = pano->find(angle);
            if (a == pano->end() || !a->is_array() || a->size() != 2 || !(*a)[0].is_number() || !(*a)[1].is_number())
                return std::nullopt;
            for (int end = 0; end < 2; ++end) range[k++] = (*a)[size_t(end)].get<double>();
        }
        for (double v : range)
            if (!std::isfinite(v)) return std::nullopt;
        c.equirectangular = Camera::Equirectangular{range[0], range[1], range[2], range[3]};
    }
    return c;
}

}  // namespace lf
