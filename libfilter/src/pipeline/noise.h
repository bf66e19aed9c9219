// Per-term noise estimation: how noisy is this light term, relative to its signal?
#pragma once

#include "pipeline/features.h"
#include "core/image.h"

#include <vector>

namespace lf {

/// Robust relative noise level of an illumination image: the standard deviation of the
/// luminance residual against the mean of the 8 neighbours (1.4826 * median |r|, scaled by
/// sqrt(8/9) for an i.i.d. pixel noise), over the mean luminance. Only pixels whose 3x3
/// neighbourhood is flat in the guides (`features`, pre-scaled planes, and `log_depth`) count,
/// so geometric and texture edges are not taken for noise. Where they give no figure (fewer
/// than kMinNoiseSamples, or none of its light), the sampled pixels that hold its light count
/// instead: for a volume's light (`volume`: its guides are the surfaces behind it) all of
/// them, for a surface's those lit at least kLitShare of their mean. 0 for an empty or
/// constant image. `c0`: the first channel of the term's RGB triple.
double relative_noise(const Image& illum, const std::vector<unsigned char>& flat = {}, int c0 = 0,
                      bool volume = false);

/// Fewer samples than this give no noise figure (0).
constexpr size_t kMinNoiseSamples = 16;

/// Where no pixel of a surface's light is flat in the guides, its noise is measured at the
/// pixels lit at least this share of the mean over those it lights.
constexpr double kLitShare = 0.5;

/// The same figure measured from two half renders: `lum_diff` is the luminance of the
/// halves' difference (A - B) / 2 of the term's illumination, a sample of the whole render's
/// noise at each pixel, so its robust standard deviation needs no neighbourhood, and no pixel
/// is left out for an edge. Taken over the pixels relative_noise samples (every one, not only
/// the flat ones), over the mean luminance of `illum` there.
double relative_noise_from_halves(const Buffer& lum_diff, const Image& illum, int c0 = 0);

/// The pixels relative_noise samples: every noise_sample_step-th in x and y from (1, 1), at
/// odd positions. The smallest of 2, 4, 8, ... that keeps them to 150k (1080p: 4, 130k; 2160p:
/// 8, 130k): a median needs a number of samples, not a share of the image (its relative error
/// is ~1.25 / sqrt(n), 0.3% here), so the estimate costs the same at any size.
int noise_sample_step(int width, int height);

/// The sampled pixels (noise_sample_step) whose 3x3 neighbourhood is flat in the guides: the
/// pixels relative_noise looks at. Computed once per render.
std::vector<unsigned char> flat_pixels(const FeatureStack& features, const Buffer& log_depth,
                                       int width, int height);

}  // namespace lf
