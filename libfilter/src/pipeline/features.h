// Feature planes: the guides turned into planes scaled so that a squared difference is
// directly a Gaussian exponent, and the kernels that sum those differences per tap.
#pragma once

#include <memory>
#include <type_traits>
#include <vector>

#include "core/image.h"
#include "pipeline/guides.h"
#include "pipeline/statistics.h"
#include "simd/vec.h"

namespace lf {

/// Bandwidths of the feature terms of a cross-bilateral weight (Tomasi and Manduchi 1998,
/// "Bilateral Filtering for Gray and Color Images"; Eisemann and Durand 2004, "Flash
/// Photography Enhancement via Intrinsic Relighting"):
///   w(i,j) = exp(-|p_i-p_j|^2/2s_d^2) * prod_k exp(-|f_ki - f_kj|^2 / 2 s_k^2).
/// A bandwidth <= 0 switches that feature off.
struct FeatureSigmas {
    float albedo = 0.0f;  // on albedo RGB differences
    float normal = 0.0f;  // on |n_i - n_j| (0..2)
    float depth = 0.0f;   // on the relative depth difference, |log d_i - log d_j|
    float color = 0.0f;   // on the log luminance of the prefiltered illumination, times the term's relative noise
};

/// Feature planes f_k pre-divided by sqrt(2) s_k, so that exp(-sum_k (f_ki - f_kj)^2) is the
/// product of the feature terms. Depth and luminance are taken as logs, which makes the terms
/// relative: the weights do not change when the scene is scaled or the exposure changes.
/// Planes are shared, so that the guide planes of a render are computed once and reused by
/// every light term, each adding its own colour plane.
struct FeatureStack {
    int width = 0, height = 0;
    std::vector<std::shared_ptr<const Buffer>> planes;
    size_t albedo_planes = 0;  // the first planes are albedo (make_guide_features)
    /// Per term of the stack filtered with these planes: 1 leaves the albedo planes out of
    /// its weights (a diffuse light pass, kAlbedoByPass); empty: every term uses them all.
    std::vector<unsigned char> without_albedo;
    /// Whether some term leaves the albedo planes out: its filter then sums the exponent in
    /// two parts, the albedo planes and the rest (split_albedo), and each term takes its own.
    bool splits_albedo() const {
        if (albedo_planes == 0) return false;
        for (unsigned char w : without_albedo)
            if (w) return true;
        return false;
    }
    bool term_without_albedo(size_t k) const { return k < without_albedo.size() && without_albedo[k]; }
};
/// e[x] += sum_k (f_k[ri + x] - f_k[rj + x + dx])^2 for x in [x0, x1) over the planes k in
/// [first, P); then, if e_full is given, e_full[x] = e[x] + the same sum over [0, first): the
/// feature part of a weight's exponent between the centre row at plane offset ri and the tap
/// row at rj, shifted by dx (x0, x1 keep x + dx inside the row; the row pointers stay inside
/// the plane). Both in one pass over the planes.
template <int N>
LF_INLINE void sum_feature_planes(float* e, float* e_full, const FeatureStack& fs, size_t first, size_t ri, size_t rj,
                                  int dx, int x0, int x1) {
    const size_t P = fs.planes.size();
    constexpr size_t kMaxPlanes = 8;
    if (P == 0) return;
    if (P > kMaxPlanes) {  // plane by plane, in the same order
        auto add = [&](float* out, size_t p0, size_t p1) {
            for (size_t k = p0; k < p1; ++k) {
                const float* fi = fs.planes[k]->data() + ri;
                const float* fj = fs.planes[k]->data() + rj;
                for (int x = x0; x < x1; ++x) {
                    const float d = fi[x] - fj[x + dx];
                    out[x] += d * d;
                }
            }
        };
        add(e, first, P);
        if (!e_full) return;
        for (int x = x0; x < x1; ++x) e_full[x] = e[x];
        add(e_full, 0, first);
        return;
    }
    // N pixels at a time (vec.h), summing the planes in registers (one load and store of e per
    // block, not per plane), plane by plane in order as the loop for the tail does.
    const float* fi[kMaxPlanes];
    const float* fj[kMaxPlanes];
    for (size_t p = 0; p < P; ++p) fi[p] = fs.planes[p]->data() + ri, fj[p] = fs.planes[p]->data() + rj;
    int x = x0;
    for (; x + N <= x1; x += N) {
        Vf<N> acc = vload<N>(e + x);
        for (size_t p = first; p < P; ++p) {
            const Vf<N> d = vload<N>(fi[p] + x) - vload<N>(fj[p] + (x + dx));
            acc += d * d;
        }
        vstore(e + x, acc);
        if (!e_full) continue;
        for (size_t p = 0; p < first; ++p) {
            const Vf<N> d = vload<N>(fi[p] + x) - vload<N>(fj[p] + (x + dx));
            acc += d * d;
        }
        vstore(e_full + x, acc);
    }
    for (; x < x1; ++x) {
        float acc = e[x];
        for (size_t p = first; p < P; ++p) {
            const float d = fi[p][x] - fj[p][x + dx];
            acc += d * d;
        }
        e[x] = acc;
        if (!e_full) continue;
        for (size_t p = 0; p < first; ++p) {
            const float d = fi[p][x] - fj[p][x + dx];
            acc += d * d;
        }
        e_full[x] = acc;
    }
}
/// Every plane into e (sum_feature_planes).
template <int N>
LF_INLINE void add_feature_distances(float* e, const FeatureStack& fs, size_t ri, size_t rj, int dx, int x0, int x1) {
    sum_feature_planes<N>(e, nullptr, fs, 0, ri, rj, dx, x0, x1);
}

/// The feature exponent of one tap for the terms that leave the albedo planes out (e, the
/// planes after them) and for the others (e_full = e + the albedo planes), over [x0, x1); e
/// holds the tap's other terms already. Without a split, e gets every plane and e_full is e.
template <int N>
LF_INLINE void split_albedo(float* e, float* e_full, const FeatureStack& fs, bool split, size_t ri, size_t rj, int dx,
                            int x0, int x1) {
    if (split) sum_feature_planes<N>(e, e_full, fs, fs.albedo_planes, ri, rj, dx, x0, x1);
    else add_feature_distances<N>(e, fs, ri, rj, dx, x0, x1);
}

/// split_albedo's sums for n taps at once, over one block of m <= N pixels at x: the centre's
/// planes (at plane offset ci + x) are read once for all the taps, where a pass per tap reads
/// them again for each. Tap k's row is at cj[k] + x (its shift folded in); its sum starts at
/// start(k) and goes to done(k, e, e_full): e over the planes from kFirst on, e_full then over
/// the first kFirst as well (e where kFirst is 0). P planes; the same operations in the same
/// order as sum_feature_planes.
template <int N, int P, int kFirst, class Start, class Done>
LF_INLINE void split_albedo_taps(const FeatureStack& fs, size_t ci, const size_t* cj, int n, int x, int m,
                                 const Start& start, const Done& done) {
    using V = Vf<N>;
    const float* f[P];
    V fi[P];
    for (int p = 0; p < P; ++p) f[p] = fs.planes[size_t(p)]->data(), fi[p] = vload_upto<N>(f[p] + ci + size_t(x), m);
    for (int k = 0; k < n; ++k) {
        const size_t o = cj[k] + size_t(x);
        V acc = start(k);
        for (int p = kFirst; p < P; ++p) {
            const V d = fi[p] - vload_upto<N>(f[p] + o, m);
            acc += d * d;
        }
        const V e = acc;
        for (int p = 0; p < kFirst; ++p) {
            const V d = fi[p] - vload_upto<N>(f[p] + o, m);
            acc += d * d;
        }
        done(k, e, acc);
    }
}
/// Runs fn(std::integral_constant<int, P>(), std::integral_constant<int, kFirst>()) for the
/// feature planes split_albedo_taps is made for, and returns true: albedo and normal (6, the
/// first 3 of them albedo where split splits them), or one of the two (3). Other stacks
/// return false, for split_albedo.
template <class Fn>
LF_INLINE bool with_feature_planes(const FeatureStack& fs, bool split, const Fn& fn) {
    const size_t P = fs.planes.size(), first = split ? fs.albedo_planes : 0;
    using I0 = std::integral_constant<int, 0>;
    if (P == 6 && first == 3) fn(std::integral_constant<int, 6>(), std::integral_constant<int, 3>());
    else if (P == 6 && first == 0) fn(std::integral_constant<int, 6>(), I0());
    else if (P == 3 && first == 0) fn(std::integral_constant<int, 3>(), I0());
    else return false;
    return true;
}

/// Albedo (prefiltered), normal and depth planes; the depth plane is made from `log_depth`
/// (log_depth_plane of g.depth) when it is given.
FeatureStack make_guide_features(const Guides& g, const FeatureSigmas& s, int width, int height,
                                 const Buffer* log_depth = nullptr);
/// The bilateral family's colour term over a stack of terms: per term, a plane c of its
/// luminance (the log of its 3x3 box mean, offset by 1% of its mean: relative, and exposure
/// invariant) and, where the term's variance was measured per pixel, a scale s of its
/// differences at the centre pixel. A tap's colour exponent is ((c_i - c_j) s_i)^2, s_i = 1
/// where no scale is given (the bandwidth is folded into c): the centre's own noise sets the
/// bandwidth, as SVGF's luminance term does with the centre's variance (Schied et al. 2017).
struct ColourFeatures {
    std::vector<Buffer> planes;  // per term; none: no colour term
    std::vector<Buffer> scale;   // per term, or empty (for that term, or all)
    bool empty() const { return planes.empty(); }
    const float* scale_of(size_t k) const { return k < scale.size() && !scale[k].empty() ? scale[k].data() : nullptr; }
};

/// The colour bandwidth scales with the relative noise of the luminance it tests, and at
/// least this much noise is assumed (a clean term keeps a colour term of finite width).
constexpr double kMinColorNoise = 0.01;

/// The colour feature of each term of a stack, pre-scaled like the guide planes: the
/// bandwidth sigma_color times the term's relative noise `noise[k]` (noise.h; at least
/// kMinColorNoise; 1 if not given). Where `variances[k]` is given (the luminance variance per
/// pixel as half_variance.h measures it, over kColourVarianceRadius), the bandwidth at pixel i
/// is sigma_color times noise[k] times q_i, through the scale: q_i is the pixel's own
/// relative noise (its standard deviation over its box mean) over the median pixel's, within
/// a factor of 2 either way. A dark pixel's relative noise is larger than the image's, a
/// bright one's smaller. sigma_color <= 0: no colour term (empty).
ColourFeatures color_features(const Image& stack, float sigma_color, const std::vector<float>& noise = {},
                              const std::vector<const float*>& variances = {});

/// The light terms of a render are filtered as one stack of RGB triples: the feature part of
/// every weight is computed once and shared by all terms, and each term adds its own
/// luminance term. Term k is channels [3k, 3k+3) (the last may have fewer).
inline int stack_terms(const Image& stack) { return (stack.channels + 2) / 3; }

}  // namespace lf
