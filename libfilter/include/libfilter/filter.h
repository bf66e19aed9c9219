/*
 * libfilter: denoising of Blender Cycles renders with the passes Cycles writes.
 *
 * A C API in the manner of Open Image Denoise: opaque reference-counted handles, images and
 * parameters set by name, commit then execute, and errors that the caller polls.
 *
 *   LFPassSet in = lfReadPassSet("render.exr", 0);     // headers only
 *   LFFilter f = lfNewFilter("bilateral");
 *   lfSetFilterPassSet(f, in);                         // or lfSetFilterImage(f, "color", ...)
 *   lfSetFilterInt(f, "radius", 8);
 *   lfCommitFilter(f);
 *   lfExecuteFilter(f);                                // loads the passes it needs, filters
 *   lfWritePassSet(in, "render.denoised.exr");         // every input channel, Combined denoised
 *   const char* msg;
 *   if (lfGetError(&msg) != LF_ERROR_NONE) fprintf(stderr, "%s\n", msg);
 *   lfReleaseFilter(f); lfReleasePassSet(in);
 *
 * Errors are kept per thread: a failed call records one, lfGetError returns and clears it.
 * Functions that return a handle or a string return NULL on error. Handles may be used from
 * several threads, but one handle by one thread at a time.
 *
 * Filter types (every one guided by albedo, normal and depth, on demodulated illumination)
 *   "auto"       per light pass, a-trous sized to the noise measured in it; noise-free passes
 *                are left as they are (the report says what was chosen and why). The default.
 *   "bilateral"  full cross-bilateral filter (lecture 15, slides 22-24; Eisemann & Durand 2004).
 *   "separable"  the same weights as a horizontal then a vertical pass (an approximation).
 *   "atrous"     edge-avoiding a-trous wavelet (Dammertz et al. 2010) with the variance-guided
 *                luminance term of SVGF (Schied et al. 2017, eqs. 3-5).
 *   "manifold"   soft depth layers filtered one by one and composited (Bauszat et al. 2014).
 *
 * Filter parameters (set before commit; each has a default; a type rejects those it lacks)
 *   all:
 *   int    threads        0     worker threads; 0 uses every core. Results do not depend on it.
 *   int    passes         0     1: keep each denoised light pass, written as "Denoised <Pass>"
 *   int    keep_buffers   0     1: keep the run's large buffers for the next run (of any filter
 *                               handle), where 0 gives them back to the system after it; for
 *                               a frame sequence, whose first run faults its memory in. The
 *                               report's "buffers_kept_bytes" says how much is kept.
 *   string layer          ""    the view layer to denoise; "" denoises every layer
 *   int    fireflies      1     0 off, 1 clamp, 2 clamp and spread the removed energy over the
 *                               8 neighbours (the total is kept)
 *   float  firefly_k      8     a firefly exceeds median + k * 1.4826 * MAD of its neighbours
 *   bilateral, separable, manifold:
 *   int    radius         6     half width of the window, pixels (0..64)
 *   float  sigma_spatial  0     spatial standard deviation, pixels; 0 means radius/2
 *   float  sigma_albedo   -1    bandwidth on albedo RGB differences; 0 turns the term off;
 *                               -1 chooses per light pass: off for Diffuse Direct and
 *                               Indirect (illumination without the diffuse colour, which
 *                               is what the albedo holds there: the term would add only
 *                               its noise), 0.1 for glossy and transmission passes (the
 *                               albedo follows the reflected and refracted scene) and for
 *                               Combined divided by the albedo
 *   float  sigma_normal   0.3   bandwidth on |n_i - n_j|
 *   float  sigma_depth    0.05  bandwidth on relative depth differences |log d_i - log d_j|
 *                               (manifold: 0, off; its layers keep depths apart)
 *   float  sigma_color    3     bandwidth on log luminance differences of the (3x3
 *                               prefiltered) noisy illumination, times the relative noise
 *                               measured in each light pass (wide where noisy, narrow where
 *                               clean)
 *   int    layers         2     manifold: depth layers (1..16), besides a layer of misses
 *   atrous, auto:
 *   int    levels         5     atrous: iterations, kernel reach 2^levels (1..10)
 *   float  sigma_luminance 4    SVGF s_l: luminance difference over the noise's std. deviation
 *   float  variance_cap   8     the local variance estimate is at most (cap * the pass's
 *                               measured relative noise * local mean)^2; 0 turns the cap off
 *   float  sigma_albedo   -1    Gaussian on albedo differences; -1 chooses per light pass,
 *                               as above
 *   float  sigma_normal   0.3   Gaussian on |n_i - n_j|
 *   float  sigma_depth    1     SVGF s_z: depth difference over the local depth gradient
 *   float  strength       1     auto: scales the measured noise the filter is sized to
 *
 * Images (set with lfSetFilterImage, interleaved float, rows packed)
 *   "color"   3 or 4 channels, required unless a pass set is given
 *   "albedo"  3 channels, optional guide;  "normal" 3 channels;  "depth" 1 channel
 *   "output"  as many channels as "color"; written by lfExecuteFilter (alpha copied)
 */
#ifndef LIBFILTER_FILTER_H
#define LIBFILTER_FILTER_H

#include <stddef.h>
#include <stdint.h>

#define LF_API __attribute__((visibility("default")))

#ifdef __cplusplus
extern "C" {
#endif

#define LF_VERSION_MAJOR 0
#define LF_VERSION_MINOR 1
#define LF_VERSION_PATCH 0

typedef enum LFError {
    LF_ERROR_NONE = 0,
    LF_ERROR_UNKNOWN = 1,
    LF_ERROR_INVALID_ARGUMENT = 2,   /* unknown name, bad value, wrong size, NULL handle */
    LF_ERROR_INVALID_OPERATION = 3,  /* e.g. execute before commit, write before execute */
    LF_ERROR_IO = 4,                 /* a file is missing, not an EXR, truncated, unwritable */
    LF_ERROR_OUT_OF_MEMORY = 5,
    LF_ERROR_CANCELLED = 6           /* the progress function asked to stop */
} LFError;

/* Returns the last error of this thread and clears it. *message (if message is not NULL) is
   a one-line text naming the file or argument and the problem, valid until the next call. */
LF_API LFError lfGetError(const char** message);

/* "0.1.0" */
LF_API const char* lfGetVersionString(void);

/* Progress: called with the fraction done; return 0 to cancel (the call then fails with
   LF_ERROR_CANCELLED and writes nothing). */
typedef int (*LFProgressMonitorFunction)(void* userPtr, double n);

/* ---- Pass sets: a Cycles multilayer EXR -------------------------------------------------- */

typedef struct LFPassSetImpl* LFPassSet;

/* Reads the headers of a multilayer (or plain RGB) EXR; pixels are read when a filter needs
   them. maxPixels bounds width*height before anything is allocated (0: 2^28). */
LF_API LFPassSet lfReadPassSet(const char* path, int64_t maxPixels);
LF_API void lfRetainPassSet(LFPassSet passSet);
LF_API void lfReleasePassSet(LFPassSet passSet);

/* "width", "height", "layerCount", "denoised" (1 once a filter ran on it) */
LF_API int lfGetPassSetInt(LFPassSet passSet, const char* name);
/* Name of view layer i; multi-view files give "Layer (view)". */
LF_API const char* lfGetPassSetLayerName(LFPassSet passSet, int index);
/* A header attribute as text ("" if absent), e.g. "cycles.ViewLayer.samples". */
LF_API const char* lfGetPassSetAttribute(LFPassSet passSet, const char* name);

/* Writes every channel and header attribute of the input, with <layer>.Combined replaced by
   the denoised image and the original kept as <layer>.Noisy Image, as Cycles does. Written to
   a temporary file and renamed; refuses to overwrite the input. */
LF_API void lfWritePassSet(LFPassSet passSet, const char* path);

/* Writes an 8-bit PNG through OpenColorIO with Blender's config. which: "noisy" or "denoised";
   view: "Standard", "Filmic", ...; layer: index. */
LF_API void lfWritePassSetPreview(LFPassSet passSet, const char* path, int layer,
                                  const char* which, const char* view);

typedef struct LFMetrics {
    double relmse;       /* mean of (x-r)^2/(r^2+0.01) over pixels and RGB */
    double relmseTrim;   /* the same, the worst 0.1% of pixels dropped */
    double psnr;         /* dB, on sRGB-encoded values clamped to [0,1] */
    double ssim;         /* mean SSIM over RGB, on the same values */
} LFMetrics;

/* Compares layer `layer` against the Combined of `reference` (the layer of the same name,
   else its first layer; a plain RGB EXR works). which: "noisy" (the input: Noisy Image where
   the file has one, else Combined), "denoised" (after a filter ran), or "combined" (the
   file's Combined as it is, e.g. to score an earlier result). */
LF_API void lfComparePassSet(LFPassSet passSet, LFPassSet reference, int layer,
                             const char* which, LFMetrics* metrics);

/* ---- Filters -------------------------------------------------------------------------------- */

typedef struct LFFilterImpl* LFFilter;

LF_API LFFilter lfNewFilter(const char* type);
LF_API void lfRetainFilter(LFFilter filter);
LF_API void lfReleaseFilter(LFFilter filter);

LF_API void lfSetFilterImage(LFFilter filter, const char* name, float* data, int width,
                             int height, int channels);
LF_API void lfUnsetFilterImage(LFFilter filter, const char* name);
LF_API void lfSetFilterPassSet(LFFilter filter, LFPassSet passSet);

LF_API void lfSetFilterInt(LFFilter filter, const char* name, int value);
LF_API void lfSetFilterFloat(LFFilter filter, const char* name, float value);
LF_API void lfSetFilterString(LFFilter filter, const char* name, const char* value);
LF_API int lfGetFilterInt(LFFilter filter, const char* name);
LF_API float lfGetFilterFloat(LFFilter filter, const char* name);
LF_API const char* lfGetFilterString(LFFilter filter, const char* name);

LF_API void lfSetFilterProgressMonitorFunction(LFFilter filter, LFProgressMonitorFunction fn,
                                               void* userPtr);

/* Checks the images and parameters. Any later change needs a new commit. */
LF_API void lfCommitFilter(LFFilter filter);
/* Runs the committed filter: on the images, or on every selected layer of the pass set. */
LF_API void lfExecuteFilter(LFFilter filter);

/* After execute: one JSON object describing the run: filter, params, width, height,
   passes_used, layers (path, terms, warnings) and timings_ms {load, filter} (each layer's also filter_stages: prepare, stack, filter, recombine). */
LF_API const char* lfGetFilterReport(LFFilter filter);

#ifdef __cplusplus
}
#endif

#endif
