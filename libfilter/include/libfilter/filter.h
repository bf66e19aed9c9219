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
 * Filter types and their parameters: lfGetFilterTypeCount/Name/Doc list the types,
 * lfGetFilterParamCount/Info a type's parameters with their types, defaults, ranges and docs
 * (docs/api.md is generated from them). Parameters are set before commit; each has a default;
 * a type rejects those it does not take.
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

#include "libfilter/version.h"

/* LF_API marks the exported functions: dllexport while building the library on Windows
   (LIBFILTER_BUILDING), dllimport when using it, default visibility with GCC and Clang. */
#if defined(_WIN32)
#if defined(LIBFILTER_BUILDING)
#define LF_API __declspec(dllexport)
#else
#define LF_API __declspec(dllimport)
#endif
#elif defined(__GNUC__) || defined(__clang__)
#define LF_API __attribute__((visibility("default")))
#else
#define LF_API
#endif

#ifdef __cplusplus
extern "C" {
#endif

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

/* LF_VERSION_STRING, e.g. "0.1.0": the version of the library loaded, which may differ from
   the header's. */
LF_API const char* lfGetVersionString(void);

/* Progress: called with the fraction done; return 0 to cancel (the call then fails with
   LF_ERROR_CANCELLED and writes nothing). */
typedef int (*LFProgressMonitorFunction)(void* userPtr, double n);

/* ---- Pass sets: a Cycles multilayer EXR -------------------------------------------------- */

typedef struct LFPassSetImpl* LFPassSet;

/* Reads the headers of a multilayer (or plain RGB) EXR; pixels are read when a filter needs
   them. maxPixels bounds width*height before anything is allocated (0: 2^28). */
LF_API LFPassSet lfReadPassSet(const char* path, int64_t maxPixels);
/* Reads two half renders of one frame as one pass set: half A (Cycles' sample_offset 0, N/2
   samples) and half B (sample_offset N/2, N/2 samples). Its pixels are the whole N-sample
   render, pass by pass, and its filters measure each pixel's variance from the halves'
   difference. Fails, naming the files, unless they are two halves of one render: two files,
   one size and channel list, one frame, scene and sample count; halves holding the same
   samples fail when a filter reads them. */
LF_API LFPassSet lfReadPassSetHalves(const char* pathA, const char* pathB, int64_t maxPixels);
/* Checks that the EXR at `path` is the whole render whose halves `passSet` was read from
   (lfReadPassSetHalves): the same size, and each view layer's Combined the mean of theirs
   to rounding. Fails, naming the files and the difference, where it is not (another render
   of the frame, another seed). maxPixels as for lfReadPassSet. */
LF_API void lfCheckPassSetWholeRender(LFPassSet passSet, const char* path, int64_t maxPixels);
LF_API void lfRetainPassSet(LFPassSet passSet);
LF_API void lfReleasePassSet(LFPassSet passSet);

/* "width", "height", "layerCount", "channelCount", "denoised" (1 once a filter ran on it) */
LF_API int lfGetPassSetInt(LFPassSet passSet, const char* name);
/* Name of view layer i; multi-view files give "Layer (view)". */
LF_API const char* lfGetPassSetLayerName(LFPassSet passSet, int index);
/* A header attribute as text ("" if absent), e.g. "cycles.ViewLayer.samples". */
LF_API const char* lfGetPassSetAttribute(LFPassSet passSet, const char* name);

/* How lfWritePassSet writes. "compression" (string): "input" (the default: the input's own,
   or ZIP where that is lossy), "none", "rle", "zips", "zip" or "piz", all lossless; "none"
   writes fastest and largest. "zipLevel" (int) for ZIP and ZIPS: 0 (the default) writes
   fastest, files a few percent larger than zlib's; 1 to 12 take longer for smaller files.
   "threads" (int): threads the pass set's own reads (for lfComparePassSet and previews)
   and its write use, 0 (the default) for every core. "settings"
   (string): text written into the output's header as "cyclesFilter.settings" (the CLI
   records what made the file there, to resume a sequence). */
LF_API void lfSetPassSetString(LFPassSet passSet, const char* name, const char* value);
LF_API void lfSetPassSetInt(LFPassSet passSet, const char* name, int value);
/* Called during lfWritePassSet with the fraction written; returning 0 cancels the write,
   which then leaves nothing at the output path. */
LF_API void lfSetPassSetProgressMonitorFunction(LFPassSet passSet, LFProgressMonitorFunction fn,
                                                void* userPtr);

/* Writes every channel and header attribute of the input, with <layer>.Combined replaced by
   the denoised image and the original kept as <layer>.Noisy Image, as Cycles does (a layer no
   filter ran on is written as it is: two halves give their whole render). Written to a
   temporary file and renamed; refuses to overwrite the input (either half). */
LF_API void lfWritePassSet(LFPassSet passSet, const char* path);

/* Writes an 8-bit PNG through OpenColorIO with Blender's config. which: "noisy" or "denoised";
   or "radius <Pass>" (regression on two halves with passes 1: the window it chose at each pixel
   for that light pass, as grey, white the widest); view: "Standard", "Filmic", ...; layer: index. */
LF_API void lfWritePassSetPreview(LFPassSet passSet, const char* path, int layer,
                                  const char* which, const char* view);

typedef struct LFMetrics {
    double relmse;       /* mean of (x-r)^2/(r^2+0.01) over pixels and RGB */
    double relmseTrim;   /* the same, the worst 0.1% of pixels dropped */
    double psnr;         /* dB, on sRGB-encoded values clamped to [0,1] */
    double ssim;         /* mean SSIM over RGB, on the same values */
    double bias;         /* the image's mean RGB over the noisy input's, minus 1 (0 for "noisy") */
    double relmseLowFreq; /* relMSE of 8x8 block means: the low-frequency error */
} LFMetrics;

/* Compares layer `layer` against the Combined of `reference` (the layer of the same name,
   else its first layer; a plain RGB EXR works). which: "noisy" (the input: Noisy Image where
   the file has one, else Combined), "denoised" (after a filter ran), or "combined" (the
   file's Combined as it is, e.g. to score an earlier result). */
LF_API void lfComparePassSet(LFPassSet passSet, LFPassSet reference, int layer,
                             const char* which, LFMetrics* metrics);

/* Flicker between two frames of a sequence: the relMSE of the change from `previous` to
   `current` (which: as for lfComparePassSet) against the change from `referencePrevious` to
   `referenceCurrent` (metrics.h: relmse_of_change), of layer `layer`. */
LF_API double lfComparePassSetChange(LFPassSet previous, LFPassSet current, LFPassSet referencePrevious,
                                     LFPassSet referenceCurrent, int layer, const char* which);

/* ---- Filters -------------------------------------------------------------------------------- */

typedef struct LFFilterImpl* LFFilter;

/* The filter types: index 0 .. lfGetFilterTypeCount() - 1; NULL for an index out of range.
   Doc is one line saying what the filter does. */
LF_API int lfGetFilterTypeCount(void);
LF_API const char* lfGetFilterTypeName(int index);
LF_API const char* lfGetFilterTypeDoc(int index);

typedef enum LFParamType { LF_PARAM_INT = 0, LF_PARAM_FLOAT = 1, LF_PARAM_STRING = 2 } LFParamType;

/* One parameter of a filter type. Strings stay valid for the life of the library. */
typedef struct LFParamInfo {
    const char* name;
    LFParamType type;
    double defaultValue;      /* INT and FLOAT; a STRING defaults to "" */
    double minValue, maxValue; /* the accepted range, inclusive; FLOAT values are also finite */
    int hasSpecialValue;      /* 1: specialValue is accepted too, outside the range */
    double specialValue;      /* e.g. sigma_albedo's -1: chosen per light pass */
    int affectsResult;        /* 0 for how a run is carried out (threads, buffers kept) and what
                                 it selects; the report's "params" lists the others */
    const char* doc;          /* one line */
} LFParamInfo;

/* How many parameters filter `type` takes (0 and an error for an unknown type), and the one
   at `index`, in a fixed order. */
LF_API int lfGetFilterParamCount(const char* type);
LF_API void lfGetFilterParamInfo(const char* type, int index, LFParamInfo* info);

LF_API LFFilter lfNewFilter(const char* type);
LF_API void lfRetainFilter(LFFilter filter);
LF_API void lfReleaseFilter(LFFilter filter);

LF_API void lfSetFilterImage(LFFilter filter, const char* name, float* data, int width,
                             int height, int channels);
LF_API void lfUnsetFilterImage(LFFilter filter, const char* name);
LF_API void lfSetFilterPassSet(LFFilter filter, LFPassSet passSet);
/* A window of frames: the pass set of the frame `offset` frames from the filter's own
   (-8..8, not 0), or NULL to unset it. Each light term is averaged over the filter's frame
   and its neighbours within the "window" parameter, reprojected through their Vector passes
   where the guides agree, before the filter; the window goes only as far as the frames
   between are given. Neighbours are read, never written. What a neighbour lends (its light
   terms' illumination, its guides and vectors, not its file) stays with its pass set, so the
   next frame's window reuses it: keep a sequence's pass sets for as long as a window needs
   them. A neighbour that cannot be read, or differs in size, is left out with a warning. */
LF_API void lfSetFilterNeighbour(LFFilter filter, int offset, LFPassSet passSet);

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
   passes_used, layers (path, terms, warnings, light: returned, held_back and balance as
   fractions of the input's light, window: the frames a window of frames used and what the
   reprojection kept and rejected of each) and timings_ms {load, filter} (each layer's also
   filter_stages: prepare, stack, window, filter, recombine, light; with neighbours also
   neighbours: the part of filter that made what they lend, read from their files). */
LF_API const char* lfGetFilterReport(LFFilter filter);

#ifdef __cplusplus
}
#endif

#endif
