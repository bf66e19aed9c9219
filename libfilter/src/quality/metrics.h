// Error metrics of an RGB image against a reference (first 3 channels of each).
#pragma once

#include "core/error.h"
#include "core/image.h"

namespace lf {

/// Relative MSE: mean over pixels and RGB of (x - r)^2 / (r^2 + 0.01) (Rousselle et al. 2011).
/// `trim` drops that fraction of the worst pixels (per-pixel RGB mean) before averaging,
/// so that a handful of fireflies cannot decide the figure alone. Non-finite values count as
/// the worst pixels.
double relmse(const Image& x, const Image& ref, double trim = 0.0);
/// The mean of x's RGB over the mean of base's, minus 1: the light x gained (> 0) or lost
/// against base (a denoiser's output against its input).
double bias(const Image& x, const Image& base);
/// relMSE of the means of block x block tiles: the low-frequency error, which pixel noise
/// hardly reaches (a filter that trades noise for blotches or dark regions shows here).
double relmse_low_frequency(const Image& x, const Image& ref, int block = 8);
/// Flicker: the relMSE of the change from one frame to the next against the reference's
/// change, the mean over pixels and RGB of ((x1 - x0) - (r1 - r0))^2 / (((r0 + r1) / 2)^2 +
/// 0.01). 0 where a sequence changes as its reference does; noise or blotches that move from
/// frame to frame raise it. Non-finite changes count as infinite.
double relmse_of_change(const Image& x0, const Image& x1, const Image& r0, const Image& r1);
/// PSNR in dB of sRGB-encoded values clamped to [0,1].
double psnr(const Image& x, const Image& ref);
/// Mean SSIM (Wang et al. 2004: 11x11 Gaussian window, s = 1.5, K1 = 0.01, K2 = 0.03) over RGB,
/// on sRGB-encoded values clamped to [0,1].
double ssim(const Image& x, const Image& ref);

/// sRGB transfer function (IEC 61966-2-1) of a linear value, clamped to [0,1].
float srgb_encode(float linear);

}  // namespace lf
