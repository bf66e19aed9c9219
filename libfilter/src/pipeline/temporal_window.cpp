#include "pipeline/temporal_window.h"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

#include "core/error.h"
#include "core/parallel.h"
#include "pipeline/statistics.h"
#include "simd/dispatch.h"

namespace lf {

namespace {

// The median over every third pixel (whose mean is above 1e-6) of term k's spread off the
// plane over its mean; 0 if there is none.
float median_relative_noise(const LightBounds& b, int k) {
    std::vector<float> r;
    const float *m = b.mean[size_t(k)].data(), *sd = b.sd[size_t(k)].data(), *off = b.off_plane[size_t(k)].data();
    for (size_t i = 0; i < b.mean[size_t(k)].size(); i += 3)
        if (m[i] > 1e-6f) r.push_back(sd[i] * std::sqrt(off[i]) / m[i]);
    if (r.empty()) return 0.0f;
    std::nth_element(r.begin(), r.begin() + long(r.size() / 2), r.end());
    return r[r.size() / 2];
}

// Row y of a term's light bounds from its luminance's sums over each pixel's window (`s`, of
// its squares `sq`, and with `sx`, `sy` of its products with x - W/2 and y - H/2), the window's
// rows counting `ny`, their mean row less H/2 `cy` and their variance `vy`: its mean, its
// standard deviation, and (sx given) the share of its variance a plane leaves, into `off`.
LF_ROW_KERNEL void bounds_row(const double* s, const double* sq, const double* sx, const double* sy, int W, int r,
                              int ny, double cy, double vy, float* mean, float* sd, float* off) {
    for (int x = 0; x < W; ++x) {
        const double n = double(ny) * window_positions(x, r, W).count(), m = s[x] / n;
        const double v = std::max(0.0, sq[x] / n - m * m);
        mean[x] = float(m);
        sd[x] = float(std::sqrt(v));
    }
    if (!sx) return;
    for (int x = 0; x < W; ++x) {
        const WindowPositions xs = window_positions(x, r, W);
        const double n = double(ny) * xs.count(), m = s[x] / n;
        const double v = std::max(0.0, sq[x] / n - m * m);
        // A plane over a rectangle: its x and y slopes are the covariances over the
        // positions' variances, and what it explains is cov^2 / var of each.
        const double cov_x = sx[x] / n - m * (xs.mean() - W / 2), cov_y = sy[x] / n - m * cy;
        const double vx = xs.variance();
        const double plane = (vx > 0 ? cov_x * cov_x / vx : 0.0) + (vy > 0 ? cov_y * cov_y / vy : 0.0);
        off[x] = v > 0 ? float(std::max(0.0, v - plane) / v) : 1.0f;
    }
}

// One row of changed_light for one term: its neighbour's kept samples around each pixel
// (`count`), their luminance's sum `s` and sum of squares `sq`, against this frame's bounds;
// with `off` (its noise only), each side's spread less the plane's and at most `cap` times
// its light.
LF_ROW_KERNEL void changed_row(const double* count, const double* s, const double* sq, const float* mean,
                               const float* sd, const float* off, double cap, const unsigned char* valid, float gamma,
                               int W, unsigned char* changed) {
    for (int x = 0; x < W; ++x) {
        const double n = count[x];  // the neighbour's samples around it
        const double there = s[x] / n;
        const double there_var = std::max(0.0, sq[x] / n - there * there);
        // Two means of about n samples each, each with its own spread: the brighter side
        // is the noisier one, and a tolerance from one side alone would reject more of
        // the neighbours brighter than this frame than of those darker.
        double var = double(sd[x]) * sd[x] + there_var;
        if (off) var = std::min(var * off[x], cap * cap * (double(mean[x]) * mean[x] + there * there));
        const bool moved = std::abs(there - mean[x]) > gamma * std::sqrt(var / n);
        changed[x] = valid[x] && n >= 2.0 && moved ? 1 : 0;
    }
}

// One row of the values changed_light sums over each pixel's neighbourhood, from the row's
// planes (`channels` of them, the terms' triples first) and flags: rows[0] the kept samples,
// then per term k of L the luminance of its kept samples (rows[1 + 2k]) and its square.
void light_values_row(const float* const* planes, int channels, int L, const unsigned char* valid, int W,
                      float* const* rows) {
    for (int x = 0; x < W; ++x) rows[0][x] = valid[x] ? 1.0f : 0.0f;
    for (int k = 0; k < L; ++k) {
        float *l = rows[1 + 2 * k], *sq = rows[2 + 2 * k];
        term_luminance_row(planes + 3 * k, std::min(3, std::max(0, channels - 3 * k)), size_t(W), l);
        for (int x = 0; x < W; ++x) l[x] *= rows[0][x], sq[x] = l[x] * l[x];
    }
}

// Image row `row` (W pixels) of changed_light's test from the row's sums of light_values_row:
// per term k, changed[k][x] set where its light changed.
void changed_terms_row(const double* const* sums, const LightBounds& b, size_t row, float gamma, bool noise,
                       const unsigned char* valid, int W, unsigned char* const* changed) {
    for (int k = 0; k < b.terms(); ++k) {
        const double cap = noise ? kTypicalNoiseCap * b.typical_noise[size_t(k)] : 0.0;
        changed_row(sums[0], sums[1 + 2 * k], sums[2 + 2 * k], b.mean[size_t(k)].data() + row,
                    b.sd[size_t(k)].data() + row, noise ? b.off_plane[size_t(k)].data() + row : nullptr, cap, valid,
                    gamma, W, changed[k]);
    }
}

}  // namespace

LightBounds light_bounds(const Image& stack, int radius, bool noise) {
    LightBounds b;
    b.radius = radius;
    const int W = stack.width, H = stack.height, L = stack.channels / 3, M = noise ? 4 : 2;
    for (int k = 0; k < L; ++k) {
        b.mean.emplace_back(stack.pixels()), b.sd.emplace_back(stack.pixels());
        if (noise) b.off_plane.emplace_back(stack.pixels());
    }
    // Per term its luminance, its square and (noise) its products with x and y, from the
    // image's centre to keep the sums small, summed over the neighbourhood.
    sliding_box_sums(W, H, radius, M * L, [&](int y, float* const* rows) {
        for (int k = 0; k < L; ++k) {
            float *l = rows[M * k], *sq = rows[M * k + 1];
            term_luminance_row(stack, k, y, l);
            for (int x = 0; x < W; ++x) sq[x] = l[x] * l[x];
            if (!noise) continue;
            float *lx = rows[M * k + 2], *ly = rows[M * k + 3];
            for (int x = 0; x < W; ++x) lx[x] = l[x] * float(x - W / 2), ly[x] = l[x] * float(y - H / 2);
        }
    }, [&](int y, const double* const* sums) {
        const WindowPositions ys = window_positions(y, radius, H);
        const size_t row = size_t(y) * W;
        for (int k = 0; k < L; ++k)
            bounds_row(sums[M * k], sums[M * k + 1], noise ? sums[M * k + 2] : nullptr, noise ? sums[M * k + 3] : nullptr,
                       W, radius, ys.count(), ys.mean() - H / 2, ys.variance(), b.mean[size_t(k)].data() + row,
                       b.sd[size_t(k)].data() + row, noise ? b.off_plane[size_t(k)].data() + row : nullptr);
    });
    for (int k = 0; noise && k < L; ++k) b.typical_noise.push_back(median_relative_noise(b, k));
    return b;
}

TermMasks changed_light(const Reprojected& r, const LightBounds& bounds, float gamma, bool noise) {
    const int W = r.planes.width, H = r.planes.height, L = bounds.terms();
    TermMasks changed(size_t(L), std::vector<unsigned char>(r.valid.size(), 0));
    // The neighbour's kept samples around each pixel: their count, then per term the sum of
    // their luminance and of its square.
    const int C = std::min(r.planes.channels, 3 * L);  // the terms' planes
    sliding_box_sums(W, H, bounds.radius, 1 + 2 * L, [&](int y, float* const* rows) {
        std::vector<const float*> planes;
        for (int c = 0; c < C; ++c) planes.push_back(r.planes.plane(c) + size_t(y) * W);
        light_values_row(planes.data(), C, L, r.valid.data() + size_t(y) * W, W, rows);
    }, [&](int y, const double* const* sums) {
        const size_t row = size_t(y) * W;
        std::vector<unsigned char*> out;
        for (auto& term : changed) out.push_back(term.data() + row);
        changed_terms_row(sums, bounds, row, gamma, noise, r.valid.data() + row, W, out.data());
    });
    return changed;
}

long long changed_where_kept(const std::vector<unsigned char>& changed, const std::vector<unsigned char>& valid) {
    long long n = 0;
    for (size_t i = 0; i < changed.size(); ++i) n += changed[i] & valid[i];
    return n;
}

long long reject_changed_light(Reprojected& r, const LightBounds& bounds, float gamma) {
    const TermMasks changed = changed_light(r, bounds, gamma, false);
    long long rejected = 0;
    for (size_t i = 0; i < r.valid.size(); ++i) {
        bool any = false;
        for (const auto& term : changed) any = any || term[i];
        if (any) r.valid[i] = 0, ++rejected;
    }
    return rejected;
}

WindowMean begin_window(Image here) {
    WindowMean w;
    w.samples.assign(here.pixels(), 1);
    w.planes = std::move(here);
    return w;
}

void add_to_window(WindowMean& w, const Reprojected& n) { add_to_sum(w.planes, w.samples, n); }

namespace {

// ok[i] cleared where v[i] is not finite, i < n.
LF_ROW_KERNEL void keep_finite(const float* v, unsigned char* ok, size_t n) {
    for (size_t i = 0; i < n; ++i) ok[i] &= std::isfinite(v[i]) ? 1 : 0;
}

// s[i] += v[i] where ok[i] and (where given) not changed[i], i < n.
LF_ROW_KERNEL void add_kept(float* s, const float* v, const unsigned char* ok, const unsigned char* changed, size_t n) {
    if (changed)
        for (size_t i = 0; i < n; ++i) s[i] = ok[i] && !changed[i] ? s[i] + v[i] : s[i];
    else
        for (size_t i = 0; i < n; ++i) s[i] = ok[i] ? s[i] + v[i] : s[i];
}

// v[i] = 0 where not ok[i] or (where given) changed[i], i < n.
LF_ROW_KERNEL void clear_unkept(float* v, const unsigned char* ok, const unsigned char* changed, size_t n) {
    if (changed)
        for (size_t i = 0; i < n; ++i) v[i] = ok[i] && !changed[i] ? v[i] : 0.0f;
    else
        for (size_t i = 0; i < n; ++i) v[i] = ok[i] ? v[i] : 0.0f;
}

}  // namespace

std::vector<unsigned char> counted(const std::vector<unsigned char>& valid, const Image& planes, size_t b, size_t e) {
    std::vector<unsigned char> ok(valid.begin() + long(b), valid.begin() + long(e));
    for (int c = 0; c < planes.channels; ++c) keep_finite(planes.plane(c) + b, ok.data(), e - b);
    return ok;
}

namespace {

// Pixels [0, n) of a neighbour's C planes summed into the sum's (written instead, `first`)
// where they count: kept (`valid`), every plane finite, for a plane of term k's triple
// (k < L) its light not changed (changed[k], where given), and for the planes from colour0 on
// (the colours) `colour_ok` where given; `ok` and `ok_colour` are scratch of n. Counts what the
// colours take into `count` and, with `changed`, per term into term_count[k].
void sum_row(float* const* sum, const float* const* planes, int C, const unsigned char* valid,
             const unsigned char* const* changed, int L, bool first, size_t n, unsigned char* count,
             unsigned char* const* term_count, std::vector<unsigned char>& ok, const unsigned char* colour_ok = nullptr,
             int colour0 = 0, std::vector<unsigned char>* ok_colour = nullptr) {
    ok.assign(valid, valid + n);
    for (int c = 0; c < C; ++c) keep_finite(planes[c], ok.data(), n);
    if (colour_ok) {
        ok_colour->resize(n);
        for (size_t i = 0; i < n; ++i) (*ok_colour)[i] = ok[i] & colour_ok[i];
    }
    const unsigned char* counted = colour_ok ? ok_colour->data() : ok.data();
    for (int c = 0; c < C; ++c) {
        const unsigned char* ch = changed && c / 3 < L ? changed[c / 3] : nullptr;
        const unsigned char* keep = colour_ok && c >= colour0 ? counted : ok.data();
        if (first) std::copy(planes[c], planes[c] + n, sum[c]), clear_unkept(sum[c], keep, ch, n);
        else add_kept(sum[c], planes[c], keep, ch, n);
    }
    for (size_t i = 0; i < n; ++i) count[i] = (first ? 0 : count[i]) + counted[i];
    for (int k = 0; changed && term_count && k < L; ++k)
        for (size_t i = 0; i < n; ++i) term_count[k][i] = (first ? 0 : term_count[k][i]) + (ok[i] && !changed[k][i]);
}

}  // namespace

void add_to_sum(Image& sum, std::vector<unsigned char>& count, const Reprojected& n, const TermMasks* changed,
                TermMasks* term_counts) {
    const int C = sum.channels, L = changed ? int(changed->size()) : 0;
    // Chunk by chunk: first which pixels count, then their values.
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        std::vector<float*> to;
        std::vector<const float*> from;
        for (int c = 0; c < C; ++c) to.push_back(sum.plane(c) + b), from.push_back(n.planes.plane(c) + b);
        std::vector<const unsigned char*> ch;
        std::vector<unsigned char*> terms;
        for (int k = 0; k < L; ++k) ch.push_back((*changed)[size_t(k)].data() + b);
        for (int k = 0; k < L && term_counts; ++k) terms.push_back((*term_counts)[size_t(k)].data() + b);
        std::vector<unsigned char> ok;
        sum_row(to.data(), from.data(), C, n.valid.data() + b, changed ? ch.data() : nullptr, L, false, e - b,
                count.data() + b, term_counts ? terms.data() : nullptr, ok);
    });
}

namespace {

// The coverage of the brighter surface that colour c gives on an edge between colours lo
// and hi (EdgeColours).
inline double edge_coverage(double c, double lo, double hi) { return std::clamp((c - lo) / (hi - lo), 0.0, 1.0); }

// Whether coverages a and b, each of n samples, agree to within their binomial noise.
inline bool same_coverage(double a, double b, double n) {
    const double var = (a * (1.0 - a) + b * (1.0 - b)) / n;
    return std::abs(a - b) <= kCoverageGamma * std::sqrt(var) + 0.5 / n;
}

// Per pixel of row `row`, whether a neighbour's colour passes (`there`, the fetched rows of
// its colour planes) may be summed in: everywhere but on an edge, and there where the coverage
// they imply is this frame's, to within the samples' noise (EdgeColours).
void edge_colours_row(const EdgeColours& ec, const float* const* there, size_t row, int W,
                      std::vector<unsigned char>& ok) {
    ok.assign(size_t(W), 1);
    if (ec.samples <= 0) return;
    const unsigned char* sil = ec.silhouette->empty() || ec.normal.channels < 3 ? nullptr : ec.silhouette->data() + row;
    const int C = int(ec.here.size());
    const double n = ec.samples;
    for (int x = 0; x < W; ++x) {
        const size_t i = row + size_t(x);
        const double lo = ec.lo[i], hi = ec.hi[i];
        const bool silhouette = sil && sil[x];
        if (!silhouette && !(lo < kColourEdge * hi)) continue;  // one surface's colour
        const double a = ec.colour[i];
        double b = 0.0;
        for (int c = 0; c < C; ++c) b += std::max(0.0f, there[c][x]);
        if (silhouette) {
            if (a > 0.0) {
                const double nx = ec.normal.plane(0)[i], ny = ec.normal.plane(1)[i], nz = ec.normal.plane(2)[i];
                const double cov = std::min(1.0, std::sqrt(nx * nx + ny * ny + nz * nz));
                ok[size_t(x)] = same_coverage(cov, std::min(1.0, cov * b / a), n);
            } else if (hi > 0.0) {  // every sample missed: the surface's colour is the neighbourhood's greatest
                ok[size_t(x)] = same_coverage(0.0, std::min(1.0, b / hi), n);
            }
        } else {
            ok[size_t(x)] = same_coverage(edge_coverage(a, lo, hi), edge_coverage(b, lo, hi), n);
        }
    }
}

}  // namespace

EdgeColours edge_colours(std::vector<const float*> here, const std::vector<unsigned char>* silhouette,
                         const Image& normal, int samples, int W, int H) {
    EdgeColours ec{std::move(here), silhouette, normal, samples, {}, {}, {}};
    if (samples <= 0) return ec;  // every neighbour's colour counts: nothing is read
    const size_t N = size_t(W) * size_t(H);
    ec.colour.assign(N, 0.0f), ec.lo.resize(N), ec.hi.resize(N);
    Buffer row_lo(N), row_hi(N);  // over each pixel's 3 of its row
    tbb::parallel_for(0, H, [&](int y) {
        const size_t r = size_t(y) * W;
        float* c = ec.colour.data() + r;
        for (const float* p : ec.here)
            for (int x = 0; x < W; ++x) c[x] += std::max(0.0f, p[r + size_t(x)]);
        for (int x = 0; x < W; ++x) {
            const float l = c[std::max(0, x - 1)], m = c[x], rr = c[std::min(W - 1, x + 1)];
            row_lo[r + size_t(x)] = std::min({l, m, rr}), row_hi[r + size_t(x)] = std::max({l, m, rr});
        }
    });
    tbb::parallel_for(0, H, [&](int y) {
        const size_t u = size_t(std::max(0, y - 1)) * W, m = size_t(y) * W, d = size_t(std::min(H - 1, y + 1)) * W;
        for (int x = 0; x < W; ++x) {
            ec.lo[m + size_t(x)] = std::min({row_lo[u + size_t(x)], row_lo[m + size_t(x)], row_lo[d + size_t(x)]});
            ec.hi[m + size_t(x)] = std::max({row_hi[u + size_t(x)], row_hi[m + size_t(x)], row_hi[d + size_t(x)]});
        }
    });
    return ec;
}

namespace {

// The rows of one band of a window's neighbour (reproject_rows' sink): a ring of the 2r + 1
// rows a row's light test reads (r the light bounds' radius), each with its fetched planes,
// its flags and the values changed_light sums (the kept samples, their luminance and its
// square per term); a row is tested and summed in once the row r below it is fetched, the
// band's last rows when it ends. The column sums take the window's rows tap by tap in order
// and the row sums as sliding_box_sums does at this width (kDirectTaps), so the test sees the
// same sums as changed_light.
class WindowRows final : public RowSink {
public:
    struct Shared {
        int W, H, C, L, r;
        const LightBounds& light;
        float gamma;
        WindowSum& sum;
        bool first;  // the window's first neighbour: the sum is written, not added to
        const EdgeColours* edges;  // or null: colours summed wherever the guides keep them
        bool hits;  // the last plane is the neighbour's hits (sum_neighbour), not summed
        int summed() const { return C - (hits ? 1 : 0); }  // the planes summed
    };
    // What a band's rows are kept in, and pointers to its rows: made once per thread, for
    // each band it runs in turn.
    struct Storage {
        std::vector<float> planes, values;  // per slot of the ring: C planes; 1 + 2L values
        std::vector<unsigned char> valid, changed, ok, colour_ok, ok_colour;
        std::vector<double> col, sums;
        std::vector<float*> plane_rows, value_rows, sum_out;
        std::vector<const double*> sum_rows;
        std::vector<unsigned char*> changed_rows, term_out;
    };
    WindowRows(const Shared& s, int y0, int y1, Storage& st, std::vector<long long>& light_changed)
        : s_(s), st_(st), y0_(y0), y1_(y1), fetched_end_(std::min(s.H, y1 + s.r)), R_(2 * s.r + 1),
          M_(1 + 2 * s.L), light_changed_(light_changed) {
        const size_t W = size_t(s.W);
        st.planes.resize(size_t(R_) * s.C * W), st.values.resize(size_t(R_) * M_ * W);
        st.valid.resize(size_t(R_) * W), st.changed.resize(size_t(s.L) * W), st.ok.resize(W);
        st.col.resize(size_t(M_) * W), st.sums.resize(size_t(M_) * W);
        st.plane_rows.resize(size_t(R_) * s.C), st.value_rows.resize(size_t(R_) * M_);
        st.sum_rows.resize(size_t(M_)), st.changed_rows.resize(size_t(s.L));
        st.sum_out.resize(size_t(s.C)), st.term_out.resize(size_t(s.L));
        for (size_t i = 0; i < st.plane_rows.size(); ++i) st.plane_rows[i] = st.planes.data() + i * W;
        for (size_t i = 0; i < st.value_rows.size(); ++i) st.value_rows[i] = st.values.data() + i * W;
        for (int m = 0; m < M_; ++m) st.sum_rows[size_t(m)] = st.sums.data() + size_t(m) * W;
        for (int k = 0; k < s.L; ++k) st.changed_rows[size_t(k)] = st.changed.data() + size_t(k) * W;
    }
    float* const* planes_of(int y) override { return st_.plane_rows.data() + size_t(y % R_) * s_.C; }
    void fetched(int y, const unsigned char* valid) override {
        const int W = s_.W, slot = y % R_;
        if (s_.hits) over_the_hits(planes_of(y), W);
        std::copy(valid, valid + W, st_.valid.data() + size_t(slot) * W);
        light_values_row(planes_of(y), s_.C, s_.L, valid, W, st_.value_rows.data() + size_t(slot) * M_);
        if (y - s_.r >= y0_ && y - s_.r < y1_) finish_row(y - s_.r);
    }
    void finish() override {
        for (int y = std::max(y0_, fetched_end_ - s_.r); y < y1_; ++y) finish_row(y);
    }

private:
    // The stack's fetched illumination over the hits' fetched weight where the taps mix hits
    // and misses (sum_neighbour's `hits`).
    void over_the_hits(float* const* planes, int W) const {
        const float* h = planes[s_.C - 1];
        for (int x = 0; x < W; ++x)
            if (h[x] > 0.0f && h[x] < kAllHits)
                for (int c = 0; c < 3 * s_.L; ++c) planes[c][x] /= h[x];
    }
    // A weight of the hits this near 1 is every tap a hit (the weights' rounding).
    static constexpr float kAllHits = 1.0f - 1e-5f;

    // Row y's light tested term by term (changed_light's test), then its samples summed in
    // where they count (add_to_sum's).
    void finish_row(int y) {
        const int W = s_.W, r = s_.r;
        const float* window[kDirectTaps];
        int rows = 0;
        for (int k = std::max(0, y - r); k <= std::min(s_.H - 1, y + r); ++k)
            window[rows++] = st_.values.data() + size_t(k % R_) * M_ * W;
        column_sums(st_.col.data(), window, rows, size_t(M_) * W);
        for (int m = 0; m < M_; ++m) box_row_sums(st_.col.data() + size_t(m) * W, st_.sums.data() + size_t(m) * W, W, r);
        const size_t row = size_t(y) * W;
        const unsigned char* valid = st_.valid.data() + size_t(y % R_) * W;
        changed_terms_row(st_.sum_rows.data(), s_.light, row, s_.gamma, true, valid, W, st_.changed_rows.data());
        for (int k = 0; k < s_.L; ++k) {
            long long n = 0;
            for (int x = 0; x < W; ++x) n += st_.changed_rows[size_t(k)][x];
            light_changed_[size_t(k)] += n;
        }
        const int C = s_.summed();
        for (int c = 0; c < C; ++c) st_.sum_out[size_t(c)] = s_.sum.planes.plane(c) + row;
        for (int k = 0; k < s_.L; ++k) st_.term_out[size_t(k)] = s_.sum.term_count[size_t(k)].data() + row;
        const EdgeColours* ec = s_.edges;
        const int colour0 = ec ? C - int(ec->here.size()) : C;
        if (ec) edge_colours_row(*ec, planes_of(y) + colour0, row, W, st_.colour_ok);
        sum_row(st_.sum_out.data(), planes_of(y), C, valid, st_.changed_rows.data(), s_.L, s_.first, size_t(W),
                s_.sum.count.data() + row, st_.term_out.data(), st_.ok, ec ? st_.colour_ok.data() : nullptr, colour0,
                &st_.ok_colour);
    }

    const Shared& s_;
    Storage& st_;
    const int y0_, y1_, fetched_end_, R_, M_;
    std::vector<long long>& light_changed_;
};

}  // namespace

NeighbourSummed sum_neighbour(WindowSum& sum, const std::vector<const Image*>& there,
                              const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                              const GuideBounds& here_bounds, const Guides& there_guides,
                              const ReprojectionTests& tests, const std::vector<Resample>& resample,
                              const LightBounds& light, float gamma, const EdgeColours* edges, bool hits) {
    const int W = there.front()->width, H = there.front()->height, L = light.terms();
    int C = 0;
    for (const Image* im : there) C += im->channels;
    if (light.radius > kDirectTaps / 2 || light.typical_noise.size() != size_t(L) || 3 * L > C)
        throw Error(Error::Kind::InvalidArgument,
                    "a window's light test takes this frame's light bounds with their noise, of every term summed, over "
                    "at most " + std::to_string(kDirectTaps) + " pixels across");
    const bool first = sum.empty();
    if (first) {
        sum.planes = Image::uninitialized(W, H, C - (hits ? 1 : 0));
        sum.count.resize(size_t(W) * H);  // every row is written below
        sum.term_count.assign(size_t(L), std::vector<unsigned char>(size_t(W) * H));
    }
    const WindowRows::Shared shared{W, H, C, L, light.radius, light, gamma, sum, first, edges, hits};
    const int bands = (H + kSlidingBand - 1) / kSlidingBand;
    std::vector<std::vector<long long>> changed(static_cast<size_t>(bands), std::vector<long long>(size_t(L), 0));
    tbb::enumerable_thread_specific<WindowRows::Storage> storage;
    NeighbourSummed out;
    out.counts = reproject_rows(there, chain, towards, here, here_bounds, there_guides, tests, resample, kSlidingBand,
                                light.radius, [&](int y0, int y1) -> std::unique_ptr<RowSink> {
                                    return std::make_unique<WindowRows>(shared, y0, y1, storage.local(),
                                                                        changed[size_t(y0 / kSlidingBand)]);
                                });
    out.light_changed.assign(size_t(L), 0);
    for (const auto& band : changed)
        for (int k = 0; k < L; ++k) out.light_changed[size_t(k)] += band[size_t(k)];
    return out;
}

long long reject_other_coverage(Reprojected& r, const EdgeColours& ec, int colour0) {
    const int W = r.planes.width, H = r.planes.height, C = int(ec.here.size());
    std::vector<long long> rejected(static_cast<size_t>(H), 0);
    tbb::parallel_for(0, H, [&](int y) {
        const size_t row = size_t(y) * W;
        std::vector<const float*> there(static_cast<size_t>(C));
        for (int c = 0; c < C; ++c) there[size_t(c)] = r.planes.plane(colour0 + c) + row;
        std::vector<unsigned char> ok;
        edge_colours_row(ec, there.data(), row, W, ok);
        for (int x = 0; x < W; ++x)
            if (r.valid[row + size_t(x)] && !ok[size_t(x)]) r.valid[row + size_t(x)] = 0, ++rejected[size_t(y)];
    });
    long long n = 0;
    for (long long v : rejected) n += v;
    return n;
}

void finish_window(WindowMean& w) {
    Image& sum = w.planes;
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i)
            if (w.samples[i] > 1)
                for (int c = 0; c < sum.channels; ++c) sum.plane(c)[i] /= float(w.samples[i]);
    });
}

WindowMean window_mean(const Image& here, const std::vector<const Reprojected*>& neighbours) {
    WindowMean w = begin_window(here);
    for (const Reprojected* n : neighbours) add_to_window(w, *n);
    finish_window(w);
    return w;
}

}  // namespace lf
