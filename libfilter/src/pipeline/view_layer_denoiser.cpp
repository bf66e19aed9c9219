#include "pipeline/view_layer_denoiser.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>

#include "core/parallel.h"
#include "filters/albedo_policy.h"
#include "filters/auto.h"
#include "filters/run_filter.h"
#include "pipeline/half_variance.h"
#include "pipeline/noise.h"
#include "pipeline/repair.h"
#include "pipeline/shared_guides.h"
#include "pipeline/statistics.h"
#include "pipeline/temporal_window.h"
#include "pipeline/term_mask.h"

namespace lf {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

// Times the stages of one view layer into its result's stage_ms.
struct StageTimer {
    ViewLayerResult& res;
    Clock::time_point start = Clock::now(), mark = start;
    void stage(const char* name) {
        const auto now = Clock::now();
        res.stage_ms.emplace_back(name, ms_between(mark, now));
        mark = now;
    }
    void finish() { res.filter_ms = ms_between(start, Clock::now()); }
};

// What the repair stage found of each pass: its peak per channel, and the source's mean.
struct PassStats {
    std::map<Pass, std::vector<float>> peak;
    std::vector<double> source_mean;  // mean |value| of the source's RGB
};

// The terms of the plan by what is done with them (indices into plan.terms).
struct TermChoice {
    std::vector<size_t> to_filter, as_is;
};

// The stack of terms to filter: term j's illumination is RGB triple j.
struct Stack {
    Image planes;
    std::vector<StackTerm> terms;
    std::vector<Buffer> variances;  // per term, measured from two halves (empty: not measured)
    std::vector<Buffer> differences;  // per term, the halves' difference where regression uses it
    std::map<Pass, std::vector<unsigned char>> masks;  // one per colour pass (Direct and Indirect share it)
};

// Whether the decoder's scan found every channel of p finite.
bool scanned_finite(const LoadedViewLayer& in, Pass p) {
    auto it = in.scans.find(p);
    return it != in.scans.end() &&
           std::all_of(it->second.begin(), it->second.end(), [](const ValueScan& v) { return v.nonfinite == 0; });
}

// Guides: the Denoising passes, else the plain Normal and Depth passes, sanitised. The guide
// passes leave px, but the albedo is a colour to demodulate by too: with `copy_albedo` a copy
// of it goes back to px at once, else share_guides moves it back.
Guides take_guide_passes(LoadedViewLayer& in, bool copy_albedo) {
    PassImages& px = in.px;
    Guides g;
    if (px.count(Pass::DenoisingAlbedo)) g.albedo = std::move(px[Pass::DenoisingAlbedo]), px.erase(Pass::DenoisingAlbedo);
    const Pass normal = px.count(Pass::DenoisingNormal) ? Pass::DenoisingNormal : Pass::Normal;
    if (px.count(normal)) g.normal = std::move(px[normal]);
    if (px.count(Pass::DenoisingDepth)) g.depth = std::move(px[Pass::DenoisingDepth]);
    else if (px.count(Pass::Depth)) g.depth = std::move(px[Pass::Depth]), g.depth_along_ray = false;
    for (Pass p : {Pass::DenoisingNormal, Pass::Normal, Pass::DenoisingDepth, Pass::Depth}) px.erase(p);
    sanitize_guides(g, scanned_finite(in, Pass::DenoisingAlbedo), scanned_finite(in, normal));
    if (copy_albedo && !g.albedo.empty()) px[Pass::DenoisingAlbedo] = g.albedo;  // as sanitised
    return g;
}

// The guide planes of the filter s names, from the guides (consumed); the albedo goes back to
// px where take_guide_passes took it.
SharedGuides share_guides(LoadedViewLayer& in, Guides& g, const FilterSettings& s) {
    SharedGuides shared = make_shared_guides(g, s, in.width, in.height);
    if (!g.albedo.empty() && !in.px.count(Pass::DenoisingAlbedo)) in.px[Pass::DenoisingAlbedo] = std::move(g.albedo);
    g = Guides();
    return shared;
}

// The Vector pass leaves px before the repair: a non-finite vector is rejected by the
// reprojection, never read as a motion of 0.
Image take_vector(LoadedViewLayer& in) {
    auto it = in.px.find(Pass::Vector);
    if (it == in.px.end()) return {};
    Image v = std::move(it->second);
    in.px.erase(it);
    in.scans.erase(Pass::Vector);
    return v;
}

// Repairs what the decoder's scan found (a pass it did not scan is scanned now), and keeps
// each pass's peak and the source's mean, to find the terms too faint to filter.
PassStats repair_passes(LoadedViewLayer& in, ViewLayerResult& res) {
    PassStats st;
    for (auto& [p, im] : in.px) {
        if (p == Pass::DenoisingAlbedo) continue;  // sanitised with the guides
        auto sc = in.scans.find(p);
        const std::vector<ValueScan> scan = sc != in.scans.end() ? sc->second : scan_planes(im);
        long long bad = 0;
        for (const ValueScan& v : scan) bad += v.nonfinite, st.peak[p].push_back(v.peak);
        res.nonfinite_repaired += repair_scanned(im, bad);
    }
    const Image& source = in.px.at(res.plan.source);
    for (int c = 0; c < 3 && c < source.channels; ++c) st.source_mean.push_back(mean_abs(source.plane(c), source.pixels()));
    return st;
}

// Light passes that do not add up to Combined (a pass such as Volume missing) cannot be
// recombined: the albedo plan then, with a warning.
void check_recombination(const LoadedViewLayer& in, ViewLayerResult& res) {
    if (res.plan.decomposition != Decomposition::LightPasses) return;
    res.recombination_error = recombination_error(res.plan.terms, in.px, in.px.at(res.plan.source));
    if (res.recombination_error <= kRecombinationTolerance) return;
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.2g", res.recombination_error);
    res.plan = fallback_plan(res.passes, std::string("light passes do not add up to Combined (relative error ") + buf +
                                             "; a pass such as Volume may be missing): using albedo demodulation");
}

// Whether pass p carries signal: its scan found a value other than 0 in its RGB.
bool has_signal(const LoadedViewLayer& in, const PassStats& st, Pass p) {
    auto it = st.peak.find(p);
    if (it == st.peak.end()) return carries_signal(in.px.at(p));
    for (size_t c = 0; c < std::min<size_t>(3, it->second.size()); ++c)
        if (it->second[c] > 0.0f) return true;
    return false;
}

// Whether term t adds less than kNegligibleTerm of the source's mean at every pixel, judged
// from the peaks of its light and colour passes (their product bounds its largest value).
bool negligible(const Term& t, const PassStats& st) {
    if (st.source_mean.size() < 3 || !st.peak.count(t.light)) return false;
    const std::vector<double>& m = st.source_mean;
    const double mean = (std::abs(m[0]) + std::abs(m[1]) + std::abs(m[2])) / 3.0;
    auto peak_of = [&](Pass p) {
        double v = 0.0;
        for (float x : st.peak.at(p)) v = std::max(v, double(x));
        return v;
    };
    if (t.color != Pass::None && !st.peak.count(t.color)) return false;
    const double light = peak_of(t.light), color = t.color != Pass::None ? peak_of(t.color) : 1.0;
    return mean > 0.0 && light * color < kNegligibleTerm * mean;
}

// The terms that carry signal: those to filter, and those kept as they are (noise-free, or
// too faint for their noise to be seen). Empty ones are skipped, with a note why.
TermChoice choose_terms(const LoadedViewLayer& in, const PassStats& st, ViewLayerResult& res) {
    TermChoice choice;
    res.terms.resize(res.plan.terms.size());
    for (size_t k = 0; k < res.plan.terms.size(); ++k) {
        const Term& t = res.plan.terms[k];
        TermResult& tr = res.terms[k];
        tr.term = t;
        tr.name = res.passes.written_name(t.light);
        const bool color_empty = t.color != Pass::None && !t.demodulate && !has_signal(in, st, t.color);
        if (color_empty || !has_signal(in, st, t.light)) {
            tr.note = color_empty ? "skipped: its colour pass is empty" : "skipped: empty pass";
            continue;
        }
        if (t.filter && !t.demodulate && negligible(t, st)) {
            tr.note = "left as is: it adds less than 1e-4 of the image's mean anywhere";
            choice.as_is.push_back(k);
            continue;
        }
        (t.filter ? choice.to_filter : choice.as_is).push_back(k);
    }
    return choice;
}

// Lets go of the passes no chosen term reads (empty ones, and the colours of skipped terms):
// their planes are the largest part of the memory the later stages would otherwise hold.
void release_unused_passes(LoadedViewLayer& in, const TermChoice& choice, const ViewLayerResult& res) {
    std::vector<Pass> keep = {res.plan.source};  // the guides hold their own albedo
    for (const std::vector<size_t>* list : {&choice.to_filter, &choice.as_is})
        for (size_t k : *list) keep.insert(keep.end(), {res.plan.terms[k].light, res.plan.terms[k].color});
    for (auto it = in.px.begin(); it != in.px.end();)
        it = std::find(keep.begin(), keep.end(), it->first) == keep.end() ? in.px.erase(it) : std::next(it);
    for (auto it = in.half_diff.begin(); it != in.half_diff.end();)
        it = std::find(keep.begin(), keep.end(), it->first) == keep.end() ? in.half_diff.erase(it) : std::next(it);
}

// The albedo bandwidth the report names, and whether the diffuse passes went without it.
void note_albedo_term(const FilterSettings& s, const SharedGuides& guides, const TermChoice& choice,
                      ViewLayerResult& res) {
    const float set = s.sigma_albedo_set();
    res.sigma_albedo = albedo_sigma(set, false);
    res.diffuse_without_albedo = std::any_of(choice.to_filter.begin(), choice.to_filter.end(), [&](size_t k) {
        return leaves_albedo_out(set, guides, res.plan.terms[k].light);
    });
}

// Where two halves measured a term's noise: its noise figure, measured from them, its
// luminance variance per pixel (the atrous family's luminance term, regression's weights, the
// bilateral family's colour bandwidth), and the halves' difference itself where regression
// cross-validates its windows with it. What the filter's variance came from goes into
// res.variance. A volume's light keeps the render's own estimates in the atrous family (and
// in regression, which filters it as auto does): its halves' difference is mostly 0 (at a
// few samples its in-scatter is sparse: bright samples over black in each half), so its
// robust spread reads the noise low and the a-trous levels stop short, and a variance from a
// few such pixels is 0 or far above the mean, where the 3x3 estimate is held to its cap and
// floor (docs/halves.md).
void measure_with_halves(const LoadedViewLayer& in, const FilterSettings& s, const std::vector<size_t>& todo,
                         ViewLayerResult& res, Stack& st) {
    st.variances.assign(todo.size(), Buffer());
    st.differences.assign(todo.size(), Buffer());
    const bool halves = !in.half_diff.empty();
    res.variance = halves ? "halves" : s.surface_guided() ? "estimated" : "";
    if (!halves) return;
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t j) {
        TermResult& tr = res.terms[todo[j]];
        auto d = in.half_diff.find(tr.term.light);
        if (d == in.half_diff.end()) return;
        if (s.surface_guided() && is_volume_light(tr.term.light)) {
            tr.own_estimates = true;
            return;
        }
        Buffer lum_diff = half_difference_luminance(tr.term, d->second, in.px);
        tr.noise = relative_noise_from_halves(lum_diff, st.planes, int(3 * j));
        st.variances[j] = half_variance(lum_diff, st.planes.width, st.planes.height,
                                        s.surface_guided() ? kHalfVarianceRadius : kColourVarianceRadius);
        if (s.kind() == FilterKind::Regression) st.differences[j] = std::move(lum_diff);
    });
}

// A term's firefly settings. auto, atrous and regression (whose volume light auto filters)
// leave a volume's light unclipped where the clamp would take more than kSparseVolumeClip of
// it: at a few samples a volume's in-scatter is sparse, bright samples over black (a lit
// pixel's 8 neighbours mostly hold none: their median and MAD are 0), and the firefly test
// takes its light for fireflies (on the fog sample at 4 spp, a quarter of it), which the
// light stage then gives back as blotches. The a-trous levels spread those samples, as a
// volume's smooth light wants; the bilateral family's colour term (3x3 box means) keeps each
// of them apart instead, and is better with them clipped. Where the clamp takes less, what it
// takes are fireflies.
constexpr double kSparseVolumeClip = 0.1;
FireflyParams term_fireflies(const FilterSettings& s, Pass light) {
    FireflyParams p = s.fireflies;
    if (s.surface_guided() && is_volume_light(light)) p.max_clipped = kSparseVolumeClip;
    return p;
}

// Each term to filter into the stack: its illumination, fireflies suppressed, its noise
// measured; the terms in parallel (each writes its own planes). Then where each term reaches
// (atrous and auto filter it there only). The light passes filtered are not read again.
Stack build_stack(LoadedViewLayer& in, const FilterSettings& s, const SharedGuides& guides, const TermChoice& choice,
                  ViewLayerResult& res) {
    Stack st;
    const std::vector<size_t>& todo = choice.to_filter;
    st.planes = Image::uninitialized(in.width, in.height, int(3 * todo.size()));
    tbb::parallel_for(size_t(0), todo.size(), [&](size_t j) {
        TermResult& tr = res.terms[todo[j]];
        const int c0 = int(3 * j);
        term_illumination(tr.term, in.px, {st.planes.plane(c0), st.planes.plane(c0 + 1), st.planes.plane(c0 + 2)});
        tr.fireflies = suppress_fireflies(st.planes, term_fireflies(s, tr.term.light), c0);
        tr.noise = relative_noise(st.planes, guides.flat, c0, is_volume_light(tr.term.light));
    });
    measure_with_halves(in, s, todo, res, st);
    for (size_t j = 0; j < todo.size(); ++j) {
        const TermResult& tr = res.terms[todo[j]];
        const unsigned char* m = nullptr;
        if (s.surface_guided()) {
            if (!st.masks.count(tr.term.color)) st.masks[tr.term.color] = term_mask(tr.term, in.px);
            if (!st.masks[tr.term.color].empty()) m = st.masks[tr.term.color].data();
        }
        auto data = [](const Buffer& b) { return b.empty() ? nullptr : b.data(); };
        st.terms.push_back({tr.term.light, tr.noise, m, data(st.variances[j]), data(st.differences[j])});
    }
    for (size_t k : todo)
        if (res.plan.terms[k].light != res.plan.source) in.px.erase(res.plan.terms[k].light);
    in.half_diff.clear();
    return st;
}

// The Vector passes a point of this frame passes through on its way to the frame at `offset`:
// this frame's, then each frame's between; empty if one of them is missing or has none.
std::vector<const Image*> vector_chain(const Image& here, const FrameWindow& w, int offset) {
    std::vector<const Image*> chain = {&here};
    const int step = offset < 0 ? -1 : 1;
    for (int d = step; d != offset; d += step) {
        auto it = w.frames.find(d);
        if (it == w.frames.end() || it->second->vector.empty()) return {};
        chain.push_back(&it->second->vector);
    }
    return chain;
}

// The light passes of the terms to filter, in stack order.
std::vector<Pass> stack_terms(const TermChoice& choice, const ViewLayerResult& res) {
    std::vector<Pass> terms;
    for (size_t k : choice.to_filter) terms.push_back(res.plan.terms[k].light);
    return terms;
}

// The colour passes of the terms to filter, each once, in the order of the terms.
std::vector<Pass> stack_colours(const TermChoice& choice, const ViewLayerResult& res) {
    std::vector<Pass> colours;
    for (size_t k : choice.to_filter) {
        const Pass c = res.plan.terms[k].color;
        if (c != Pass::None && std::find(colours.begin(), colours.end(), c) == colours.end()) colours.push_back(c);
    }
    return colours;
}

// Whether frame f lends the guides this frame has (what it lacks cannot be summed in).
bool same_guides(const TemporalFrame& f, const Guides& g) {
    return f.guides.albedo.empty() == g.albedo.empty() && f.guides.normal.empty() == g.normal.empty() &&
           f.guides.depth.empty() == g.depth.empty();
}

// This frame's illumination of each term to filter, before its fireflies are clipped: what a
// neighbour's light is tested against.
Image this_light(const LoadedViewLayer& in, const TermChoice& choice, const ViewLayerResult& res) {
    Image out = Image::uninitialized(in.width, in.height, int(3 * choice.to_filter.size()));
    for (size_t j = 0; j < choice.to_filter.size(); ++j) {
        const int c0 = int(3 * j);
        term_illumination(res.plan.terms[choice.to_filter[j]], in.px, {out.plane(c0), out.plane(c0 + 1), out.plane(c0 + 2)});
    }
    return out;
}

// The neighbours' samples a window sums into this frame: their stacks and colours (online
// also their guides), reprojected through the Vector passes where the guides agree (one fetch
// for all), summed, and how many frames each pixel holds besides its own. The colours are
// averaged with the illumination: on an edge each frame's colour pass mixes the surfaces in
// its own proportions, and one frame's colour times the window's illumination would keep that
// frame's mix. A window filters with this frame's own guides: averaged over the window they
// changed nothing measurable (docs/temporal.md), and cost a fetch and a sum of 7 planes per
// neighbour.
struct WindowHistory {
    Image sum;  // the stack's planes, the colour planes, then (online) the albedo, normal and depth planes this frame has
    std::vector<unsigned char> count;  // a window: the neighbours summed in at each pixel
    TermMasks term_count;  // a window: per stack term, the neighbours whose light of it is summed in
    Buffer weight;  // per pixel, the weight of the sum; this frame's own samples weigh 1
    std::vector<Buffer> term_weight;  // a window: per stack term, the weight of its triple's sum
    std::vector<double> term_frames;  // a window: per stack term, the mean over the image of 1 + its weight
    Buffer frames;  // per pixel, the frames its mean is worth: 1 over its variance in units of one frame's
    Buffer length;  // online: the frames each pixel's mean now holds (the next frame's history)
    bool used() const { return !weight.empty(); }
};

// The window's weights from its counts: every sample weighs 1.
void finish_counts(WindowHistory& h) {
    h.weight.resize(h.count.size());
    h.frames.resize(h.count.size());
    for (size_t i = 0; i < h.count.size(); ++i) h.weight[i] = float(h.count[i]), h.frames[i] = 1.0f + float(h.count[i]);
    for (const auto& term : h.term_count) {
        Buffer& w = h.term_weight.emplace_back(term.size());
        double total = 0;
        for (size_t i = 0; i < term.size(); ++i) w[i] = float(term[i]), total += 1.0 + double(term[i]);
        h.term_frames.push_back(total / double(term.size()));
    }
}

// The frames the stack's pixels average, for the report: over the terms, else (online) over
// each pixel's frames.
double mean_frames(const WindowHistory& h) {
    double total = 0;
    if (!h.term_frames.empty()) {
        for (double f : h.term_frames) total += f;
        return total / double(h.term_frames.size());
    }
    for (float f : h.frames) total += f;
    return total / double(h.frames.size());
}

// What a lent frame's reprojection fetches, in order: its stack, its colours, and for a window
// its hits, online its guides and its history's two planes. The first light_images(f) are
// its light.
std::vector<const Image*> lent_planes(const TemporalFrame& f, bool online) {
    std::vector<const Image*> planes = {&f.stack};
    if (!f.colour_planes.empty()) planes.push_back(&f.colour_planes);
    if (!online) {
        if (!f.hits.empty()) planes.push_back(&f.hits);
        return planes;
    }
    for (const Image* g : {&f.guides.albedo, &f.guides.normal, &f.guides.depth})
        if (!g->empty()) planes.push_back(g);
    if (!f.history.empty()) planes.push_back(&f.history);
    return planes;
}
size_t light_images(const TemporalFrame& f) { return f.colour_planes.empty() ? 1 : 2; }

// The colour passes `colours` of px as one image: RGB triple j is colours[j]; empty if none.
Image colour_planes_of(const std::vector<Pass>& colours, const PassImages& px) {
    if (colours.empty()) return {};
    const Image& first = px.at(colours[0]);
    Image out = Image::uninitialized(first.width, first.height, int(3 * colours.size()));
    for (size_t j = 0; j < colours.size(); ++j)
        for (int c = 0; c < 3; ++c) {
            const Image& im = px.at(colours[j]);
            std::copy(im.plane(c), im.plane(c) + im.pixels(), out.plane(int(3 * j) + c));
        }
    return out;
}

// What reprojects the neighbours: this frame's Vector pass, else (a render with motion blur
// on) the cameras of this frame and its neighbours with this frame's depth; "" if neither.
std::string motion_of(const FrameWindow& w, const Image& vector, const Guides& here) {
    if (!vector.empty()) return "vector";
    return w.camera && w.camera->projects() && !here.depth.empty() ? "camera" : "";
}

const char* kNoVector = "no Vector pass: the frame is denoised alone (render with Passes > Data > Vector on and "
                        "motion blur off, or with the add-on, which writes each frame's camera for motion blur)";
const char* kPanoramic = "no Vector pass, and the camera is a panoramic one that is not equirectangular or an "
                         "equidistant or equisolid fisheye (a mirror ball, or a fisheye whose header note does not "
                         "give its lens), whose motion is not followed: the frame is denoised alone (render with "
                         "motion blur off for a Vector pass)";

// The warning for a frame that no motion reprojects.
const char* no_motion(const FrameWindow& w) {
    return w.camera && w.camera->panoramic && !w.camera->projects() ? kPanoramic : kNoVector;
}

const char* kByCamera = "no Vector pass: the neighbours reprojected by the cameras in the frames' headers and this "
                        "frame's depth (right for what stands still; a moving object's samples are left out where "
                        "the guides tell)";

// By the cameras: the motion of this frame's still surfaces straight to the frame at `offset`,
// in the half of a Vector pass that points there.
Image camera_step(const FrameWindow& w, const TemporalFrame& f, int offset, const Guides& here) {
    const Camera* there = &*f.camera;
    return camera_vectors(*w.camera, offset < 0 ? there : nullptr, offset > 0 ? there : nullptr, here.depth,
                          here.depth_along_ray ? DepthKind::RayFromNearPlane : DepthKind::AlongAxis);
}

// How a window fetches what a neighbour lends (lent_planes): the illumination bilinearly (its
// noise is what the window averages), the colour passes with Catmull-Rom (they hold the
// surfaces' texture and edges and little noise, which a bilinear fetch blurs), the hits as
// the illumination.
std::vector<Resample> window_resample(const TemporalFrame& f) {
    std::vector<Resample> how = {Resample::Bilinear};
    if (!f.colour_planes.empty()) how.push_back(Resample::CatmullRom);
    if (!f.hits.empty()) how.push_back(Resample::Bilinear);
    return how;
}

// What tells a neighbour's coverage of this frame's edge pixels (EdgeColours): this frame's
// colour passes, in the order they are lent; none without colours.
std::optional<EdgeColours> edge_colours_of(const std::vector<Pass>& colours, const PassImages& px,
                                           const GuideBounds& bounds, const Guides& here, int samples) {
    if (colours.empty()) return std::nullopt;
    std::vector<const float*> planes;
    for (Pass p : colours)
        for (int c = 0; c < 3; ++c) planes.push_back(px.at(p).plane(c));
    const Image& first = px.at(colours.front());
    return edge_colours(std::move(planes), &bounds.silhouette, here.normal, samples, first.width, first.height);
}

// Each neighbour in turn, nearest first, the previous before the next, each summed in as it
// is fetched (sum_neighbour).
WindowHistory gather_history(const FrameWindow& w, const Image& vector_in, const Guides& here, const LightBounds& light,
                             const std::vector<Pass>& terms, const std::vector<Pass>& colours, const PassImages& px,
                             int samples, ViewLayerResult& res) {
    WindowReport& rep = res.window;
    for (const auto& kv : w.frames) rep.bytes += kv.second->bytes();
    WindowHistory h;
    rep.motion = motion_of(w, vector_in, here);
    if (rep.motion.empty()) {
        rep.warnings.push_back(no_motion(w));
        return h;
    }
    if (rep.motion == "camera") rep.warnings.push_back(kByCamera);
    if (terms.empty()) return h;
    const GuideBounds bounds = guide_bounds(here, w.tests.neighbourhood);
    // This frame's own pass only: the passes of the frames a chain goes through to a farther
    // neighbour are read as they are written (docs/temporal.md).
    const Image vector = silhouette_vectors(vector_in, here.depth, bounds.silhouette);
    const std::optional<EdgeColours> edges = edge_colours_of(colours, px, bounds, here, samples);
    std::vector<int> offsets;
    for (int d = 1; d <= w.radius; ++d) offsets.insert(offsets.end(), {-d, d});
    std::string left_out;
    WindowSum sum;
    for (int d : offsets) {
        auto it = w.frames.find(d);
        if (it == w.frames.end()) continue;
        const TemporalFrame& f = *it->second;
        Image step;  // by the cameras: straight to frame d
        if (rep.motion == "camera" && f.camera) step = camera_step(w, f, d, here);
        const std::vector<const Image*> chain = rep.motion == "camera" ? std::vector<const Image*>{&step}
                                                                       : vector_chain(vector, w, d);
        if (chain.empty()) continue;  // a frame between is missing: none beyond it either
        if (step.empty() && rep.motion == "camera") {
            left_out += (left_out.empty() ? "" : ", ") + std::to_string(d);
            continue;
        }
        if (f.terms != terms || f.colours != colours || !same_guides(f, here)) {
            left_out += (left_out.empty() ? "" : ", ") + std::to_string(d);
            continue;
        }
        NeighbourSummed n = sum_neighbour(sum, lent_planes(f, false), chain, d < 0 ? Towards::Previous : Towards::Next,
                                          here, bounds, f.guides, w.tests, window_resample(f), light, w.light_gamma,
                                          edges ? &*edges : nullptr, !f.hits.empty());
        rep.neighbours.push_back(WindowReport::Neighbour{d, n.counts, std::move(n.light_changed)});
    }
    h.sum = std::move(sum.planes), h.count = std::move(sum.count), h.term_count = std::move(sum.term_count);
    if (!left_out.empty())
        rep.warnings.push_back("frames at offset " + left_out + " left out of the window: they filter other light terms, "
                               "have other colour or guide passes, or (by the cameras) no camera in their header");
    if (!h.count.empty()) finish_counts(h);
    rep.used = h.used();
    if (h.used()) rep.mean_samples = mean_frames(h);
    return h;
}

// The previous frame's history, reprojected where the guides and the light agree, as the
// weight of an exponential moving average (Schied et al. 2017): a pixel whose history holds
// n_prev frames now holds n = min(n_prev + 1, w.history), its own samples weighing a = 1/n and
// the history 1 - a. Until the history is full that is the plain mean of its frames.
void blend_history(Reprojected r, bool has_history, int max_length, WindowHistory& h) {
    const int C = r.planes.channels - (has_history ? 2 : 0);
    const size_t N = r.valid.size();
    h.weight.assign(N, 0.0f), h.frames.assign(N, 1.0f), h.length.assign(N, 1.0f);
    // Chunk by chunk: which pixels count (kept, every plane finite), their weights, then the
    // planes scaled by them in place, one plane at a time.
    parallel_chunks(N, size_t(r.planes.width), [&](size_t b, size_t e) {
        const std::vector<unsigned char> ok = counted(r.valid, r.planes, b, e);
        for (size_t i = b; i < e; ++i) {
            if (!ok[i - b]) continue;
            const float n_prev = has_history ? std::max(1.0f, r.planes.plane(C)[i]) : 1.0f;
            const float f_prev = has_history ? std::clamp(r.planes.plane(C + 1)[i], 0.0f, 1.0f) : 1.0f;
            const float n = std::min(n_prev + 1.0f, float(max_length)), a = 1.0f / n;
            h.weight[i] = n - 1.0f;
            h.frames[i] = 1.0f / ((1 - a) * (1 - a) * f_prev + a * a);
            h.length[i] = n;
        }
        for (int c = 0; c < C; ++c) {
            float* v = r.planes.plane(c);
            for (size_t i = b; i < e; ++i) v[i] = ok[i - b] ? h.weight[i] * v[i] : 0.0f;
        }
    });
    h.sum = std::move(r.planes);
    h.sum.channels = C;  // the history's two planes after them are not read again
}

// Online: the previous frame's history (frames[-1]) blended in, one reprojection per frame.
WindowHistory gather_online(const FrameWindow& w, const Image& vector, const Guides& here, const LightBounds& light,
                            const std::vector<Pass>& terms, const std::vector<Pass>& colours, const PassImages& px,
                            int samples, ViewLayerResult& res) {
    WindowReport& rep = res.window;
    rep.history = w.history;
    WindowHistory h;
    auto it = w.frames.find(-1);
    if (it == w.frames.end() || terms.empty()) return h;
    const TemporalFrame& f = *it->second;
    rep.bytes = f.bytes();
    rep.motion = motion_of(w, vector, here);
    if (rep.motion == "camera" && !f.camera) rep.motion.clear();
    if (rep.motion.empty()) {
        rep.warnings.push_back(no_motion(w));
        return h;
    }
    if (rep.motion == "camera") rep.warnings.push_back(kByCamera);
    if (f.terms != terms || f.colours != colours || !same_guides(f, here)) {
        rep.warnings.push_back("the previous frame's history left out: it filters other light terms, or has other "
                               "colour or guide passes");
        return h;
    }
    // The light (illumination and colours) fetched sharp: it is fetched again every frame.
    const std::vector<Resample> how(light_images(f), Resample::CatmullRom);
    const Image step = rep.motion == "camera" ? camera_step(w, f, -1, here) : Image();
    const GuideBounds bounds = guide_bounds(here, w.tests.neighbourhood);
    const Image followed = step.empty() ? silhouette_vectors(vector, here.depth, bounds.silhouette) : Image();
    Reprojected r = reproject(lent_planes(f, true), {step.empty() ? &followed : &step}, Towards::Previous, here, bounds,
                              f.guides, w.tests, how);
    long long changed = reject_changed_light(r, light, w.online_light_gamma);
    if (const auto edges = edge_colours_of(colours, px, bounds, here, samples))
        changed += reject_other_coverage(r, *edges, f.stack.channels);
    r.counts.kept -= changed, r.counts.disagree += changed;
    rep.neighbours.push_back({-1, r.counts, {}});
    blend_history(std::move(r), !f.history.empty(), w.history, h);
    rep.used = true;
    rep.mean_samples = mean_frames(h);
    return h;
}

// Each pixel's mean over its own value and the history's, for planes c0.. of the sum into
// `planes` (channels of it).
void mean_with_history(const WindowHistory& h, int c0, Image& planes) {
    parallel_chunks(planes.pixels(), size_t(planes.width), [&](size_t b, size_t e) {  // plane by plane along memory
        for (int c = 0; c < planes.channels; ++c) {
            float* v = planes.plane(c);
            const float* sum = h.sum.plane(c0 + c);
            for (size_t i = b; i < e; ++i)
                if (h.weight[i] > 0.0f) v[i] = (v[i] + sum[i]) / (1.0f + h.weight[i]);
        }
    });
}

// The stack's mean over the window, each term's triple with its own weights (online: each
// pixel's).
void mean_stack_with_history(const WindowHistory& h, Image& planes) {
    parallel_chunks(planes.pixels(), size_t(planes.width), [&](size_t b, size_t e) {
        for (int c = 0; c < planes.channels; ++c) {
            const Buffer& weight = size_t(c / 3) < h.term_weight.size() ? h.term_weight[size_t(c / 3)] : h.weight;
            float* v = planes.plane(c);
            const float* sum = h.sum.plane(c);
            for (size_t i = b; i < e; ++i)
                if (weight[i] > 0.0f) v[i] = (v[i] + sum[i]) / (1.0f + weight[i]);
        }
    });
}

// The colour passes averaged over the window, in px.
void average_colours(const WindowHistory& h, size_t stack_planes, const std::vector<Pass>& colours, PassImages& px) {
    for (size_t j = 0; j < colours.size(); ++j) mean_with_history(h, int(stack_planes + 3 * j), px.at(colours[j]));
}

// Online: the guides averaged with the history's, which the next frame tests its samples
// against (history_guides), and less noisy edges to stop the filter at.
void average_guides(const WindowHistory& h, size_t first_plane, Guides& g) {
    int c0 = int(first_plane);
    for (Image* im : {&g.albedo, &g.normal, &g.depth})
        if (!im->empty()) mean_with_history(h, c0, *im), c0 += im->channels;
}

// The stack averaged over the window, and the filter sized to the noise that is left: each
// term's noise figure over the square root of the frames a pixel's mean is worth (the
// reprojection's bilinear fetches smooth the noise between pixels, so measuring it again from
// the averaged planes would find less than is there), a measured variance over them.
void average_stack(const WindowHistory& h, const WindowReport& rep, Stack& st) {
    mean_stack_with_history(h, st.planes);
    for (size_t j = 0; j < st.terms.size(); ++j) {
        const bool own = j < h.term_weight.size();  // a window: the term's own frames
        st.terms[j].noise /= std::sqrt(own ? h.term_frames[j] : rep.mean_samples);
        if (st.variances[j].empty()) continue;
        float* v = st.variances[j].data();
        for (size_t i = 0; i < h.frames.size(); ++i) v[i] /= own ? 1.0f + h.term_weight[j][i] : h.frames[i];
    }
}

// Online: what this frame hands the next one, its averaged planes and each pixel's history
// (consumes `guides`, this frame's averaged guides).
std::shared_ptr<const TemporalFrame> next_history(Guides guides, const Stack& st, const std::vector<Pass>& colours,
                                                  const PassImages& px, const WindowHistory& h, const TermChoice& choice,
                                                  const FrameWindow& w, const ViewLayerResult& res) {
    auto f = std::make_shared<TemporalFrame>();
    f->camera = w.camera;
    f->terms = stack_terms(choice, res);
    f->stack = st.planes;
    f->colours = colours;
    f->colour_planes = colour_planes_of(colours, px);
    f->guides = std::move(guides);
    if (h.used()) {
        f->history = Image::uninitialized(st.planes.width, st.planes.height, 2);
        std::copy(h.length.begin(), h.length.end(), f->history.plane(0));
        for (size_t i = 0; i < h.frames.size(); ++i) f->history.plane(1)[i] = 1.0f / h.frames[i];
    }
    return f;
}

// The window's input as an image: colour x the averaged illumination of each term filtered,
// plus each term kept as it is. The light stage keeps this image's light, not the frame's
// alone: the window's samples hold more of it, and change less from frame to frame.
Image window_input(const LoadedViewLayer& in, const TermChoice& choice, const Stack& st, const ViewLayerResult& res) {
    std::vector<Term> terms;
    std::vector<ConstPlanes3> illumination;
    for (size_t j = 0; j < choice.to_filter.size(); ++j) {
        terms.push_back(res.plan.terms[choice.to_filter[j]]);
        const int c0 = int(3 * j);
        illumination.push_back({st.planes.plane(c0), st.planes.plane(c0 + 1), st.planes.plane(c0 + 2)});
    }
    std::vector<Image> kept;
    kept.reserve(choice.as_is.size());
    for (size_t k : choice.as_is) {
        kept.push_back(term_illumination(res.plan.terms[k], in.px));
        terms.push_back(res.plan.terms[k]);
        illumination.push_back({kept.back().plane(0), kept.back().plane(1), kept.back().plane(2)});
    }
    Image out = recombine(terms, illumination, in.px, in.width, in.height);
    repair_nonfinite(out);
    return out;
}

// The light this frame's fireflies lost to the clip: its source, less its stack recombined
// (before the window; light_return gives a frame's clipped light back the same way). Added to
// the window's input, whose neighbours' stacks are clipped too, it keeps the expected light:
// each frame's output keeps what was clipped in it.
Image fireflies_clipped(const LoadedViewLayer& in, const TermChoice& choice, const Stack& st, const ViewLayerResult& res) {
    Image own = window_input(in, choice, st, res);
    const Image& source = in.px.at(res.plan.source);
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < own.pixels(); ++i) own.plane(c)[i] = source.plane(c)[i] - own.plane(c)[i];
    repair_nonfinite(own);
    return own;
}

// The filter on the whole stack (consumed); non-finite results repaired.
StackResult filter_terms(const FilterSettings& s, Stack& st, const SharedGuides& guides, const ProgressSink& progress) {
    if (st.terms.empty()) return {};
    StackResult filtered = run_filter(s, st.terms, std::move(st.planes), guides, progress);
    st.planes = Image();
    repair_nonfinite(filtered.out);
    return filtered;
}

// Colour x illumination summed over the terms: the filtered estimate of each filtered term,
// the illumination as it is of each term kept. Each term's result is recorded, and its
// estimate kept where asked for.
void recombine_terms(const LoadedViewLayer& in, const TermChoice& choice, const StackResult& filtered,
                     bool keep_estimates, ViewLayerResult& res) {
    const int W = in.width, H = in.height;
    std::vector<Image> kept(res.plan.terms.size());
    for (size_t k : choice.as_is) {
        kept[k] = term_illumination(res.plan.terms[k], in.px);
        if (res.terms[k].note.empty()) res.terms[k].note = "noise-free: left as is";
    }
    std::vector<Term> used_terms;
    std::vector<ConstPlanes3> estimates;
    for (size_t k = 0; k < res.plan.terms.size(); ++k) {
        TermResult& tr = res.terms[k];
        const auto j = std::find(choice.to_filter.begin(), choice.to_filter.end(), k);
        if (j != choice.to_filter.end()) {
            const size_t jj = size_t(j - choice.to_filter.begin());
            const int c0 = int(3 * jj);
            tr.filtered = filtered.filtered[jj];
            tr.levels = filtered.levels[jj];
            tr.note = filtered.notes[jj];
            if (tr.own_estimates) tr.note += "; its noise measured from the render, not the halves (a volume's sparse samples)";
            estimates.push_back({filtered.out.plane(c0), filtered.out.plane(c0 + 1), filtered.out.plane(c0 + 2)});
            if (keep_estimates) {
                tr.estimate = Image::uninitialized(W, H, 3);
                for (int c = 0; c < 3; ++c)
                    std::copy(filtered.out.plane(c0 + c), filtered.out.plane(c0 + c) + tr.estimate.pixels(), tr.estimate.plane(c));
                if (jj < filtered.radius.size() && !filtered.radius[jj].empty()) {
                    tr.radius.width = W, tr.radius.height = H, tr.radius.channels = 1;
                    tr.radius.data = filtered.radius[jj];
                }
            }
        } else if (!kept[k].empty()) {
            estimates.push_back({kept[k].plane(0), kept[k].plane(1), kept[k].plane(2)});
            if (keep_estimates) tr.estimate = kept[k];
        } else {
            continue;
        }
        used_terms.push_back(tr.term);
    }
    const Image& source = in.px.at(res.plan.source);
    if (estimates.empty()) {  // nothing carries signal: a black (or empty) render
        res.denoised = Image::uninitialized(W, H, 3);
        std::copy(source.data.begin(), source.data.begin() + long(res.denoised.data.size()), res.denoised.data.begin());
    } else {
        res.denoised = recombine(used_terms, estimates, in.px, W, H);
    }
    repair_nonfinite(res.denoised);
}

}  // namespace

ViewLayerResult process_view_layer(LoadedViewLayer in, const FilterSettings& s, bool keep_estimates,
                                   const ProgressSink& progress, const FrameWindow* window) {
    ViewLayerResult res;
    StageTimer timer{res};
    res.passes = std::move(in.passes);
    res.plan = std::move(in.plan);
    res.passes_used = std::move(in.passes_used);
    res.load_ms = in.load_ms;

    // With neighbours the guides are shared after the gather: online averages them there first.
    Image vector = take_vector(in);
    if (window && window->camera && window->camera->motion_blur) vector = Image();  // zeros, not motions
    Guides raw = take_guide_passes(in, window != nullptr);
    SharedGuides guides = window ? SharedGuides() : share_guides(in, raw, s);
    const PassStats stats = repair_passes(in, res);
    check_recombination(in, res);
    const TermChoice choice = choose_terms(in, stats, res);
    release_unused_passes(in, choice, res);
    WindowHistory history;
    const bool online = window && window->history > 0;
    Guides history_guides;  // online: the guides the next frame tests its samples against
    const std::vector<Pass> colours = window ? stack_colours(choice, res) : std::vector<Pass>();
    if (window) {
        const bool lent = !motion_of(*window, vector, raw).empty() && !window->frames.empty();  // else nothing to test
        const LightBounds light =
            lent ? light_bounds(this_light(in, choice, res), window->light_radius, !online) : LightBounds();
        const std::vector<Pass> terms = stack_terms(choice, res);
        history = online ? gather_online(*window, vector, raw, light, terms, colours, in.px, in.samples, res)
                         : gather_history(*window, vector, raw, light, terms, colours, in.px, in.samples, res);
        if (online && history.used()) average_guides(history, 3 * (choice.to_filter.size() + colours.size()), raw);
        if (online) history_guides = raw;
        guides = share_guides(in, raw, s);
    }
    guides.light_passes = res.plan.decomposition == Decomposition::LightPasses;
    note_albedo_term(s, guides, choice, res);
    progress.report(0.05);
    timer.stage("prepare");

    Stack stack = build_stack(in, s, guides, choice, res);
    timer.stage("stack");

    Image light_of;  // the image whose light the output keeps: the window's input, else the frame's
    if (history.used()) {  // the colours after the stack: its illumination is this frame's own
        const Image clipped = fireflies_clipped(in, choice, stack, res);
        average_stack(history, res.window, stack);
        average_colours(history, 3 * choice.to_filter.size(), colours, in.px);
        for (size_t j = 0; j < choice.to_filter.size(); ++j) res.terms[choice.to_filter[j]].noise = stack.terms[j].noise;
        light_of = window_input(in, choice, stack, res);
        for (int c = 0; c < 3; ++c)
            for (size_t i = 0; i < light_of.pixels(); ++i) light_of.plane(c)[i] += clipped.plane(c)[i];
    }
    if (online) res.history = next_history(std::move(history_guides), stack, colours, in.px, history, choice, *window, res);
    if (window) timer.stage("window");

    StackResult filtered = filter_terms(s, stack, guides, progress.sub(0.1, 0.95));
    timer.stage("filter");

    recombine_terms(in, choice, filtered, keep_estimates, res);
    filtered.out = Image();  // its planes serve the light stage
    res.noisy = std::move(in.px.at(res.plan.source));
    timer.stage("recombine");

    // A window's input is a mean of reprojected frames: no fine scales (light_return.h).
    const bool alone = light_of.empty();
    res.light = return_light(res.denoised, alone ? res.noisy : light_of, s.light_radius, alone);
    timer.stage("light");
    progress.report(1.0);
    timer.finish();
    return res;
}

namespace {
// 1 where `depth` is a hit, else 0 (TemporalFrame::hits); empty without a depth.
Image hits_of(const Image& depth) {
    if (depth.empty()) return {};
    Image h = Image::uninitialized(depth.width, depth.height, 1);
    const float* d = depth.plane(0);
    float* out = h.plane(0);
    parallel_chunks(depth.pixels(), size_t(depth.width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) out[i] = d[i] > 0.0f ? 1.0f : 0.0f;
    });
    return h;
}
}  // namespace

TemporalFrame temporal_frame(LoadedViewLayer in, const FilterSettings& s) {
    ViewLayerResult res;
    res.passes = std::move(in.passes);
    res.plan = std::move(in.plan);
    TemporalFrame f;
    f.vector = take_vector(in);
    Guides g = take_guide_passes(in, true);
    f.guides = g;
    f.hits = hits_of(g.depth);
    SharedGuides guides = share_guides(in, g, s);
    const PassStats stats = repair_passes(in, res);
    check_recombination(in, res);
    const TermChoice choice = choose_terms(in, stats, res);
    release_unused_passes(in, choice, res);
    guides.light_passes = res.plan.decomposition == Decomposition::LightPasses;
    Stack stack = build_stack(in, s, guides, choice, res);
    f.terms = stack_terms(choice, res);
    f.stack = std::move(stack.planes);
    f.colours = stack_colours(choice, res);
    f.colour_planes = colour_planes_of(f.colours, in.px);
    return f;
}

ViewLayerResult denoise_view_layer(const ExrFile& file, const ViewLayerPasses& layer, const FilterSettings& s,
                                   bool keep_estimates, const ProgressSink& progress, const FrameWindow* window) {
    return process_view_layer(load_view_layer(file, layer, window != nullptr), s, keep_estimates, progress, window);
}

}  // namespace lf
