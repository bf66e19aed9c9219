#include "api/report.h"

namespace lf::api {
namespace {

nlohmann::json term_report(const TermResult& t) {
    nlohmann::json jt = {{"pass", t.name}, {"filtered", t.filtered}};
    if (!t.note.empty()) jt["note"] = t.note;
    if (t.noise >= 0) jt["noise"] = t.noise;
    if (t.levels > 0) jt["levels"] = t.levels;
    if (t.filtered || t.fireflies.pixels)
        jt["fireflies"] = {{"pixels", t.fireflies.pixels}, {"energy_removed", t.fireflies.energy_removed}};
    return jt;
}

}  // namespace

nlohmann::json view_layer_report(const std::string& name, const ViewLayerResult& r) {
    nlohmann::json terms = nlohmann::json::array();
    for (const auto& t : r.terms) terms.push_back(term_report(t));
    nlohmann::json stages = nlohmann::json::object();
    for (const auto& [stage, ms] : r.stage_ms) stages[stage] = ms;
    nlohmann::json jl = {{"name", name},
                         {"path", decomposition_name(r.plan.decomposition)},
                         {"passes_used", r.passes_used},
                         {"terms", terms},
                         {"warnings", r.plan.warnings},
                         {"nonfinite_repaired", r.nonfinite_repaired},
                         {"sigma_albedo", r.sigma_albedo},
                         {"sigma_albedo_diffuse", r.diffuse_without_albedo ? 0.0f : r.sigma_albedo},
                         {"timings_ms", {{"load", r.load_ms}, {"filter", r.filter_ms}, {"filter_stages", stages}}}};
    if (r.recombination_error >= 0) jl["recombination_error"] = r.recombination_error;
    if (!r.variance.empty()) jl["variance"] = r.variance;
    if (r.window.used || r.window.history > 0 || !r.window.warnings.empty()) {
        nlohmann::json frames = nlohmann::json::array();
        for (const auto& n : r.window.neighbours) {
            frames.push_back({{"offset", n.offset},
                              {"kept", n.counts.kept},
                              {"rejected", {{"vector", n.counts.nonfinite}, {"outside", n.counts.outside},
                                            {"other_surface", n.counts.disagree}}}});
            // A window: of the pixels kept, per light term filtered, those whose light of it changed.
            if (!n.light_changed.empty()) frames.back()["light_changed"] = n.light_changed;
        }
        jl["window"] = {{"used", r.window.used}, {"frames", frames}, {"mean_samples", r.window.mean_samples},
                        {"neighbours_bytes", r.window.bytes}, {"warnings", r.window.warnings}};
        if (r.window.history > 0) jl["window"]["history"] = r.window.history;  // online
        if (!r.window.motion.empty()) jl["window"]["motion"] = r.window.motion;
    }
    if (r.light.input_total != 0.0)
        jl["light"] = {{"returned", r.light.returned / r.light.input_total},
                       {"held_back", r.light.held_back / r.light.input_total},
                       {"balance", r.light.balance}};
    return jl;
}

}  // namespace lf::api
