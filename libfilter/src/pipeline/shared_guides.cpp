#include "pipeline/shared_guides.h"

#include "filters/albedo_policy.h"
#include "pipeline/noise.h"

namespace lf {

bool leaves_albedo_out(float set, const SharedGuides& g, Pass p) {
    return set == kAlbedoByPass && g.light_passes && is_diffuse_light(p);
}

SharedGuides make_shared_guides(const Guides& g, const FilterSettings& s, int W, int H) {
    SharedGuides sg;
    const FilterKind kind = s.kind();
    // Albedo/normal planes and log depth: atrous and auto filter with them, and every filter's
    // noise estimate (the flat-pixel mask) reads them, so they are made once, for all.
    const FeatureSigmas a{albedo_sigma(s.atrous.sigma_albedo, false), s.atrous.sigma_normal, 0.0f, 0.0f};
    sg.surface = make_guide_features(g, a, W, H);
    sg.log_depth = log_depth_plane(g.depth);
    if (bit(kind) & kBilateralFamily) {
        FeatureSigmas b = s.bilateral.sigmas;
        b.albedo = albedo_sigma(b.albedo, false);
        if (kind == FilterKind::Manifold) b.depth = s.manifold_sigma_depth;
        if (b.albedo == a.albedo && b.normal == a.normal) {  // the same planes (the defaults)
            sg.full = make_guide_features(g, FeatureSigmas{0.0f, 0.0f, b.depth, 0.0f}, W, H, &sg.log_depth);
            sg.full.planes.insert(sg.full.planes.begin(), sg.surface.planes.begin(), sg.surface.planes.end());
            sg.full.albedo_planes = sg.surface.albedo_planes;
        } else {
            sg.full = make_guide_features(g, b, W, H, &sg.log_depth);
        }
    }
    sg.flat = flat_pixels(sg.surface, sg.log_depth, W, H);
    if (!s.surface_guided()) sg.surface = FeatureStack();  // only the mask needed them
    return sg;
}

}  // namespace lf
