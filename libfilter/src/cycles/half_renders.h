// Two half renders of one sample budget, and how they make the whole render.
//
// Cycles renders samples [0, N/2) of a frame with sample_offset 0 and [N/2, N) with
// sample_offset N/2 (Blender 3.4), at no extra sample cost. The two have independent noise, so
// (A - B)^2 / 4 estimates the variance of their mean per pixel, with no guess about what is
// noise and what is detail (Rousselle et al. 2012, "Adaptive Rendering with Non-Local Means
// Filtering"; Bitterli et al. 2016, "Nonlinearly Weighted First-order Regression for Denoising
// Monte Carlo Renderings").
//
// Their mean is the N-sample render, pass by pass, once each pass is combined the way Cycles
// accumulates it:
// - most passes are sample means: the mean of the halves;
// - a light pass with a colour pass (DiffDir, GlossInd, ...) is written divided by its colour,
//   so it combines weighted by each half's colour: (L_A C_A + L_B C_B) / (C_A + C_B);
// - the data passes Cycles takes from the first sample only (Depth, IndexOB, IndexMA,
//   Position, Cryptomatte) and integer channels are half A's, whose first sample is sample 0.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace lf {

struct ExrFile;

/// How one channel of the halves combines into the whole render.
struct HalfCombine {
    enum class Rule { Mean, ColourWeighted, First } rule = Rule::Mean;
    int colour = -1;  // ColourWeighted: the file's index of the colour channel it divides by
};

/// The rule of each channel of `file` (in ExrFile::channels order).
std::vector<HalfCombine> half_rules(const ExrFile& file);

/// The channels combining `wanted` also reads: `wanted` and the colours of its
/// colour-weighted channels (indices into ExrFile::channels, each once).
std::vector<int> channels_to_combine(const std::vector<HalfCombine>& rules, const std::vector<int>& wanted);

/// Combines values [begin, end) of the channels: a[c] holds half A's values of channel c and
/// becomes the whole render's; b[c] holds half B's; diff[c], if given and not null, receives
/// (A - B) / 2. A null a[c] is skipped. Colour-weighted channels read their colour's A values
/// before that colour itself is combined.
void combine_halves(const std::vector<HalfCombine>& rules, const std::vector<float*>& a,
                    const std::vector<const float*>& b, const std::vector<float*>& diff, size_t begin, size_t end);

/// The header attributes of the whole render that differ from half A's: each view layer's
/// sample count ("cycles.<layer>.samples"), the sum of the halves', and where both halves'
/// notes say which samples they hold (header_note.h), the note's, their run together. `file`
/// has its second_half.
std::vector<std::pair<std::string, std::string>> whole_render_attributes(const ExrFile& file);

/// Throws Error (naming the files) unless `a` and `b` can be two halves of one render: two
/// files, not one; the same size and channels; scanline images (as Blender writes them); the
/// same frame, scene and sample count per view layer; and where both headers say which
/// samples they hold (the add-on's note, header_note.h), the same seed and one run of samples
/// split in two, not the same samples twice.
void check_halves(const ExrFile& a, const ExrFile& b);

/// Throws Error (naming `full` and the halves) unless `full` is the whole render whose two
/// halves `halves` holds (open_exr_halves): the same size, and each view layer's Combined the
/// mean of theirs. Rendered with the same seed, the whole render is their mean to rounding;
/// another render of the frame differs from it by about 1.4 times the halves' own difference
/// (A - B) / 2, so a mean absolute difference above a tenth of that is refused.
void check_whole_render(const ExrFile& halves, const ExrFile& full);

}  // namespace lf
