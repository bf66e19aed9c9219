#include "cycles/recombine.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/parallel.h"
#include "simd/dispatch.h"

namespace lf {

void term_illumination(const Term& t, const PassImages& px, const Planes3& out) {
    term_illumination(t, px.at(t.light), px, out);
}

void term_illumination(const Term& t, const Image& light, const PassImages& px, const Planes3& out) {
    const size_t n = light.pixels();
    parallel_chunks(n, size_t(light.width), [&](size_t b, size_t e) {
        for (int c = 0; c < 3; ++c) {
            const float* l = light.plane(c);
            float* o = out[size_t(c)];
            if (t.demodulate) {
                const float* a = px.at(t.color).plane(c);
                for (size_t i = b; i < e; ++i) o[i] = a[i] > kAlbedoEpsilon ? l[i] / a[i] : l[i];
            } else {
                std::copy(l + b, l + e, o + b);
            }
        }
    });
}

Image term_illumination(const Term& t, const PassImages& px) {
    const Image& light = px.at(t.light);
    Image out = Image::uninitialized(light.width, light.height, 3);
    term_illumination(t, px, {out.plane(0), out.plane(1), out.plane(2)});
    return out;
}

Image recombine(const std::vector<Term>& terms, const std::vector<ConstPlanes3>& illumination,
                const PassImages& px, int width, int height) {
    Image out = Image::uninitialized(width, height, 3);
    parallel_chunks(out.pixels(), size_t(width), [&](size_t b, size_t e) {
        for (int c = 0; c < 3; ++c) std::fill(out.plane(c) + b, out.plane(c) + e, 0.0f);
        for (size_t k = 0; k < terms.size(); ++k) {
            const Term& t = terms[k];
            for (int c = 0; c < 3; ++c) {
                const float* l = illumination[k][size_t(c)];
                float* o = out.plane(c);
                if (t.color == Pass::None) {
                    for (size_t i = b; i < e; ++i) o[i] += l[i];
                } else {
                    const float* a = px.at(t.color).plane(c);
                    if (t.demodulate)  // undo exactly what term_illumination divided
                        for (size_t i = b; i < e; ++i) o[i] += a[i] > kAlbedoEpsilon ? l[i] * a[i] : l[i];
                    else
                        for (size_t i = b; i < e; ++i) o[i] += l[i] * a[i];
                }
            }
        }
    });
    return out;
}

Image recombine(const std::vector<Term>& terms, const std::vector<Image>& illumination,
                const PassImages& px) {
    std::vector<ConstPlanes3> planes;
    for (const Image& im : illumination) planes.push_back({im.plane(0), im.plane(1), im.plane(2)});
    const Image& first = illumination.at(0);
    return recombine(terms, planes, px, first.width, first.height);
}

namespace {
// One row [b, b + W) of recombination_error: its |difference| and |reference| sums. Per row
// in 16 float lanes (a lane adds at most W / 16 values), then in double.
LF_ROW_KERNEL
void recombination_row_error(const std::vector<Term>& terms, const std::vector<std::array<const float*, 3>>& light,
                             const std::vector<std::array<const float*, 3>>& color, const Image& reference, size_t b,
                             size_t W, float* sum, double& diff, double& norm) {
    for (int c = 0; c < 3; ++c) {
        std::fill(sum, sum + W, 0.0f);
        for (size_t t = 0; t < terms.size(); ++t) {
            const float* l = light[t][size_t(c)] + b;
            const float* a = color[t][size_t(c)] ? color[t][size_t(c)] + b : nullptr;
            if (a && terms[t].demodulate)
                for (size_t i = 0; i < W; ++i) sum[i] += a[i] > kAlbedoEpsilon ? (l[i] / a[i]) * a[i] : l[i];
            else if (a)
                for (size_t i = 0; i < W; ++i) sum[i] += l[i] * a[i];
            else
                for (size_t i = 0; i < W; ++i) sum[i] += l[i];
        }
        const float* r = reference.plane(c) + b;
        float dl[16] = {}, nl[16] = {};
        size_t i = 0;
        auto add = [&](size_t i, int j) {
            const bool ok = std::abs(r[i]) <= std::numeric_limits<float>::max() &&
                            std::abs(sum[i]) <= std::numeric_limits<float>::max();
            dl[j] += ok ? std::abs(sum[i] - r[i]) : 0.0f;
            nl[j] += ok ? std::abs(r[i]) : 0.0f;
        };
        for (; i + 16 <= W; i += 16)
            for (int j = 0; j < 16; ++j) add(i + size_t(j), j);
        for (; i < W; ++i) add(i, 0);
        for (int j = 0; j < 16; ++j) diff += dl[j], norm += nl[j];
    }
}
}  // namespace

double recombination_error(const std::vector<Term>& terms, const PassImages& px,
                           const Image& reference) {
    // The noisy terms recombined, row by row: colour * light (a demodulated term gives its
    // light back), against the reference; sums per row, added in order. Every 8th row: a
    // missing pass shows in any of them (one 8 rows high is always seen), at an eighth of the
    // memory traffic.
    constexpr size_t kRowStep = 8;
    const size_t W = size_t(reference.width), nb = (size_t(reference.height) + kRowStep - 1) / kRowStep;
    std::vector<double> diff(nb, 0.0), norm(nb, 0.0);
    std::vector<std::array<const float*, 3>> light(terms.size()), color(terms.size());
    for (size_t t = 0; t < terms.size(); ++t)
        for (int c = 0; c < 3; ++c) {
            light[t][size_t(c)] = px.at(terms[t].light).plane(c);
            color[t][size_t(c)] = terms[t].color == Pass::None ? nullptr : px.at(terms[t].color).plane(c);
        }
    tbb::parallel_for(size_t(0), nb, [&](size_t k) {
        std::vector<float> sum(W);
        recombination_row_error(terms, light, color, reference, kRowStep * k * W, W, sum.data(), diff[k], norm[k]);
    });
    double d = 0.0, m = 0.0;
    for (size_t k = 0; k < nb; ++k) d += diff[k], m += norm[k];
    return m > 0.0 ? d / m : d;
}

bool carries_signal(const Image& im) {
    const int nc = im.channels < 3 ? im.channels : 3;
    for (int c = 0; c < nc; ++c)
        for (size_t i = 0; i < im.pixels(); ++i)
            if (im.plane(c)[i] != 0.0f) return true;
    return false;
}

}  // namespace lf
