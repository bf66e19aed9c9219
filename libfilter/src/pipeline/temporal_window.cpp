#include "pipeline/temporal_window.h"

#include <tbb/enumerable_thread_specific.h>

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
    sliding_box_sums(W, H, bounds.radius, 1 + 2 * L, [&](int y, float* const* rows) {
        const unsigned char* valid = r.valid.data() + size_t(y) * W;
        for (int x = 0; x < W; ++x) rows[0][x] = valid[x] ? 1.0f : 0.0f;
        for (int k = 0; k < L; ++k) {
            float *l = rows[1 + 2 * k], *sq = rows[2 + 2 * k];
            term_luminance_row(r.planes, k, y, l);
            for (int x = 0; x < W; ++x) l[x] *= rows[0][x], sq[x] = l[x] * l[x];
        }
    }, [&](int y, const double* const* sums) {
        const size_t row = size_t(y) * W;
        for (int k = 0; k < L; ++k) {
            const double cap = noise ? kTypicalNoiseCap * bounds.typical_noise[size_t(k)] : 0.0;
            changed_row(sums[0], sums[1 + 2 * k], sums[2 + 2 * k], bounds.mean[size_t(k)].data() + row,
                        bounds.sd[size_t(k)].data() + row, noise ? bounds.off_plane[size_t(k)].data() + row : nullptr,
                        cap, r.valid.data() + row, gamma, W, changed[size_t(k)].data() + row);
        }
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

// The mask of the pixels whose light of plane c's term changed (its triple's), or null: a
// plane after the terms' triples, or no masks.
const unsigned char* changed_of(const TermMasks* changed, int c) {
    return changed && size_t(c / 3) < changed->size() ? (*changed)[size_t(c / 3)].data() : nullptr;
}

// The terms' counts over pixels [b, e) where `ok` (from b) holds.
void count_terms(const TermMasks* changed, TermMasks* term_counts, const std::vector<unsigned char>& ok, size_t b,
                 size_t e) {
    if (!changed || !term_counts) return;
    for (size_t k = 0; k < changed->size(); ++k) {
        const unsigned char* ch = (*changed)[k].data();
        unsigned char* n = (*term_counts)[k].data();
        for (size_t i = b; i < e; ++i) n[i] += ok[i - b] && !ch[i];
    }
}

}  // namespace

void add_to_sum(Image& sum, std::vector<unsigned char>& count, const Reprojected& n, const TermMasks* changed,
                TermMasks* term_counts) {
    // Plane by plane over each chunk: first which pixels count, then their values.
    parallel_chunks(sum.pixels(), size_t(sum.width), [&](size_t b, size_t e) {
        const std::vector<unsigned char> ok = counted(n.valid, n.planes, b, e);
        for (int c = 0; c < sum.channels; ++c) {
            const unsigned char* ch = changed_of(changed, c);
            add_kept(sum.plane(c) + b, n.planes.plane(c) + b, ok.data(), ch ? ch + b : nullptr, e - b);
        }
        for (size_t i = b; i < e; ++i) count[i] += ok[i - b];
        count_terms(changed, term_counts, ok, b, e);
    });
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
    };
    // What a band's rows are kept in: made once per thread, for each band it runs in turn.
    struct Storage {
        std::vector<float> planes, values;
        std::vector<unsigned char> valid, changed, ok;
        std::vector<float*> pointers;
        std::vector<double> col, sums;
    };
    WindowRows(const Shared& s, int y0, int y1, Storage& storage, std::vector<long long>& light_changed)
        : s_(s), y0_(y0), y1_(y1), fetched_end_(std::min(s.H, y1 + s.r)), R_(2 * s.r + 1), M_(1 + 2 * s.L),
          planes_(storage.planes), valid_(storage.valid), values_(storage.values), pointers_(storage.pointers),
          col_(storage.col), sums_(storage.sums), changed_(storage.changed), ok_(storage.ok),
          light_changed_(light_changed) {
        planes_.resize(size_t(R_) * s.C * s.W), valid_.resize(size_t(R_) * s.W);
        values_.resize(size_t(R_) * M_ * s.W), pointers_.resize(size_t(R_) * s.C);
        col_.resize(size_t(M_) * s.W), sums_.resize(size_t(M_) * s.W);
        changed_.resize(size_t(s.L) * s.W), ok_.resize(size_t(s.W));
        for (int slot = 0; slot < R_; ++slot)
            for (int c = 0; c < s.C; ++c)
                pointers_[size_t(slot) * s.C + c] = planes_.data() + (size_t(slot) * s.C + c) * s.W;
    }
    float* const* planes_of(int y) override { return pointers_.data() + size_t(y % R_) * s_.C; }
    void fetched(int y, const unsigned char* valid) override {
        const int W = s_.W, slot = y % R_;
        std::copy(valid, valid + W, valid_.data() + size_t(slot) * W);
        float* v = values_.data() + size_t(slot) * M_ * W;  // the kept samples, then per term l and l^2
        for (int x = 0; x < W; ++x) v[x] = valid[x] ? 1.0f : 0.0f;
        float* const* planes = planes_of(y);
        for (int k = 0; k < s_.L; ++k) {
            float *l = v + size_t(1 + 2 * k) * W, *sq = v + size_t(2 + 2 * k) * W;
            term_luminance_row(planes + 3 * k, std::min(3, s_.C - 3 * k), size_t(W), l);
            for (int x = 0; x < W; ++x) l[x] *= v[x], sq[x] = l[x] * l[x];
        }
        if (y - s_.r >= y0_ && y - s_.r < y1_) finish_row(y - s_.r);
    }
    void finish() override {
        for (int y = std::max(y0_, fetched_end_ - s_.r); y < y1_; ++y) finish_row(y);
    }

private:
    // Row y's light tested term by term (changed_light's test), then its samples summed in
    // where they count (add_to_sum's).
    void finish_row(int y) {
        const int W = s_.W, r = s_.r;
        const float* window[kDirectTaps];
        int rows = 0;
        for (int k = std::max(0, y - r); k <= std::min(s_.H - 1, y + r); ++k)
            window[rows++] = values_.data() + size_t(k % R_) * M_ * W;
        column_sums(col_.data(), window, rows, size_t(M_) * W);
        for (int m = 0; m < M_; ++m) box_row_sums(col_.data() + size_t(m) * W, sums_.data() + size_t(m) * W, W, r);
        const size_t row = size_t(y) * W;
        const unsigned char* valid = valid_.data() + size_t(y % R_) * W;
        for (int k = 0; k < s_.L; ++k) {
            const double cap = kTypicalNoiseCap * s_.light.typical_noise[size_t(k)];
            unsigned char* changed = changed_.data() + size_t(k) * W;
            changed_row(sums_.data(), sums_.data() + size_t(1 + 2 * k) * W, sums_.data() + size_t(2 + 2 * k) * W,
                        s_.light.mean[size_t(k)].data() + row, s_.light.sd[size_t(k)].data() + row,
                        s_.light.off_plane[size_t(k)].data() + row, cap, valid, s_.gamma, W, changed);
            long long n = 0;
            for (int x = 0; x < W; ++x) n += changed[x];
            light_changed_[size_t(k)] += n;
        }
        std::copy(valid, valid + W, ok_.begin());
        float* const* planes = planes_of(y);
        for (int c = 0; c < s_.C; ++c) keep_finite(planes[c], ok_.data(), size_t(W));
        for (int c = 0; c < s_.C; ++c) {
            const unsigned char* ch = c / 3 < s_.L ? changed_.data() + size_t(c / 3) * W : nullptr;
            float* out = s_.sum.planes.plane(c) + row;
            if (s_.first) std::copy(planes[c], planes[c] + W, out), clear_unkept(out, ok_.data(), ch, size_t(W));
            else add_kept(out, planes[c], ok_.data(), ch, size_t(W));
        }
        unsigned char* count = s_.sum.count.data() + row;
        for (int x = 0; x < W; ++x) count[x] = (s_.first ? 0 : count[x]) + ok_[size_t(x)];
        for (int k = 0; k < s_.L; ++k) {
            const unsigned char* ch = changed_.data() + size_t(k) * W;
            unsigned char* n = s_.sum.term_count[size_t(k)].data() + row;
            for (int x = 0; x < W; ++x) n[x] = (s_.first ? 0 : n[x]) + (ok_[size_t(x)] && !ch[x]);
        }
    }

    const Shared& s_;
    const int y0_, y1_, fetched_end_, R_, M_;
    std::vector<float>& planes_;
    std::vector<unsigned char>& valid_;
    std::vector<float>& values_;
    std::vector<float*>& pointers_;
    std::vector<double>& col_;
    std::vector<double>& sums_;
    std::vector<unsigned char>& changed_;
    std::vector<unsigned char>& ok_;
    std::vector<long long>& light_changed_;
};

}  // namespace

NeighbourSummed sum_neighbour(WindowSum& sum, const std::vector<const Image*>& there,
                              const std::vector<const Image*>& chain, Towards towards, const Guides& here,
                              const GuideBounds& here_bounds, const Guides& there_guides,
                              const ReprojectionTests& tests, const std::vector<Resample>& resample,
                              const LightBounds& light, float gamma) {
    const int W = there.front()->width, H = there.front()->height, L = light.terms();
    int C = 0;
    for (const Image* im : there) C += im->channels;
    if (light.radius > kDirectTaps / 2 || light.typical_noise.size() != size_t(L) || 3 * L > C)
        throw Error(Error::Kind::InvalidArgument,
                    "a window's light test takes this frame's light bounds with their noise, of every term summed, over "
                    "at most " + std::to_string(kDirectTaps) + " pixels across");
    const bool first = sum.empty();
    if (first) {
        sum.planes = Image::uninitialized(W, H, C);
        sum.count.resize(size_t(W) * H);  // every row is written below
        sum.term_count.assign(size_t(L), std::vector<unsigned char>(size_t(W) * H));
    }
    const WindowRows::Shared shared{W, H, C, L, light.radius, light, gamma, sum, first};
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
