#include "cycles/exr_zip.h"

#include <emmintrin.h>
#include <isa-l/igzip_lib.h>
#include <libdeflate.h>

#include <cstring>
#include <memory>

namespace lf {
namespace {

struct Scratch {
    std::vector<uint8_t> bytes;
    std::unique_ptr<libdeflate_decompressor, decltype(&libdeflate_free_decompressor)> inflater{
        libdeflate_alloc_decompressor(), libdeflate_free_decompressor};
    std::unique_ptr<libdeflate_compressor, decltype(&libdeflate_free_compressor)> deflater{nullptr,
                                                                                       libdeflate_free_compressor};
    int level = 0;
    std::vector<uint8_t> isal_level;  // ISA-L's working memory at kFastLevel
};

// One per thread: libdeflate's (de)compressors are not thread-safe and cost a few hundred
// kilobytes to set up.
Scratch& scratch() {
    thread_local Scratch s;
    return s;
}

// The byte transforms in SSE2, which every x86-64 has; 16 bytes at a time, the tail in scalar.

// Undoing the predictor is a running sum: u[i] = u[i-1] + t[i] - 128, with u[-1] = 128 (so
// that u[0] = t[0]). Within a vector, four shifted adds; across vectors, the last byte of the
// one before carried, broadcast by shuffles (no store and reload on the chain).
inline __m128i running_sum(__m128i t, __m128i carry) {
    __m128i v = _mm_add_epi8(t, _mm_set1_epi8(char(-128)));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 1));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 2));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 4));
    v = _mm_add_epi8(v, _mm_slli_si128(v, 8));
    return _mm_add_epi8(v, carry);
}

inline __m128i last_byte_everywhere(__m128i v) {
    const __m128i h = _mm_unpackhi_epi8(v, v);
    return _mm_shuffle_epi32(_mm_unpackhi_epi16(h, h), 0xFF);
}

// The running sum's value after t[0 .. n): 128 + sum of (t[i] - 128), mod 256.
uint8_t running_sum_after(const uint8_t* t, size_t n) {
    uint64_t sum = 0;
    size_t i = 0;
    const __m128i zero = _mm_setzero_si128();
    for (; i + 16 <= n; i += 16) {
        const __m128i s = _mm_sad_epu8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(t + i)), zero);
        sum += uint64_t(_mm_cvtsi128_si64(s)) + uint64_t(_mm_cvtsi128_si64(_mm_unpackhi_epi64(s, s)));
    }
    for (; i < n; ++i) sum += t[i];
    return uint8_t(128 + sum - 128 * uint64_t(n));
}

// out = the even bytes u[0 .. half) and the odd bytes u[half .. n) interleaved, u the running
// sum of t: both halves' sums in one pass, the second half's carry found beforehand.
void undo_predictor_interleaved(const uint8_t* t, size_t n, uint8_t* out) {
    const size_t half = (n + 1) / 2, pairs = n / 2;
    const uint8_t* lo = t;
    const uint8_t* hi = t + half;
    uint8_t cl = 128, ch = running_sum_after(t, half);
    __m128i carry_lo = _mm_set1_epi8(char(cl)), carry_hi = _mm_set1_epi8(char(ch));
    size_t i = 0;
    for (; i + 16 <= pairs; i += 16) {
        const __m128i a = running_sum(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + i)), carry_lo);
        const __m128i b = running_sum(_mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + i)), carry_hi);
        carry_lo = last_byte_everywhere(a);
        carry_hi = last_byte_everywhere(b);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 2 * i), _mm_unpacklo_epi8(a, b));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 2 * i + 16), _mm_unpackhi_epi8(a, b));
    }
    cl = uint8_t(_mm_cvtsi128_si32(carry_lo)), ch = uint8_t(_mm_cvtsi128_si32(carry_hi));
    for (; i < pairs; ++i) {
        cl = uint8_t(cl + lo[i] - 128), ch = uint8_t(ch + hi[i] - 128);
        out[2 * i] = cl, out[2 * i + 1] = ch;
    }
    if (n % 2) out[n - 1] = uint8_t(cl + lo[half - 1] - 128);
}

// out[i] = in[i] - in[i-1] + 128 (out[0] = in[0]).
void apply_predictor(const uint8_t* in, uint8_t* out, size_t n) {
    if (n == 0) return;
    out[0] = in[0];
    const __m128i bias = _mm_set1_epi8(char(-128));
    size_t i = 1;
    for (; i + 16 <= n; i += 16) {
        const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i));
        const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i - 1));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), _mm_sub_epi8(_mm_sub_epi8(a, b), bias));
    }
    for (; i < n; ++i) out[i] = uint8_t(in[i] - in[i - 1] + 128);
}

// lo[i] = in[2i], hi[i] = in[2i+1].
void deinterleave(const uint8_t* in, uint8_t* lo, uint8_t* hi, size_t pairs) {
    const __m128i low_bytes = _mm_set1_epi16(0x00ff);
    size_t i = 0;
    for (; i + 16 <= pairs; i += 16) {
        const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 2 * i));
        const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(in + 2 * i + 16));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(lo + i),
                         _mm_packus_epi16(_mm_and_si128(a, low_bytes), _mm_and_si128(b, low_bytes)));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(hi + i),
                         _mm_packus_epi16(_mm_srli_epi16(a, 8), _mm_srli_epi16(b, 8)));
    }
    for (; i < pairs; ++i) {
        lo[i] = in[2 * i];
        hi[i] = in[2 * i + 1];
    }
}

// ISA-L's zlib stream of `n` bytes at `in` into `out` (up to `cap` bytes); its length, or 0
// where it does not fit.
size_t isal_zlib_compress(Scratch& s, uint8_t* in, size_t n, uint8_t* out, size_t cap) {
    constexpr size_t kLevelBytes[] = {ISAL_DEF_LVL0_DEFAULT, ISAL_DEF_LVL1_DEFAULT, ISAL_DEF_LVL2_DEFAULT,
                                      ISAL_DEF_LVL3_DEFAULT};
    s.isal_level.resize(kLevelBytes[kFastLevel]);
    isal_zstream z;
    isal_deflate_stateless_init(&z);
    z.level = kFastLevel;
    z.level_buf = s.isal_level.data();
    z.level_buf_size = uint32_t(s.isal_level.size());
    z.gzip_flag = IGZIP_ZLIB;
    z.end_of_stream = 1;
    z.flush = NO_FLUSH;
    z.next_in = in;
    z.avail_in = uint32_t(n);
    z.next_out = out;
    z.avail_out = uint32_t(cap);
    return isal_deflate_stateless(&z) == COMP_OK ? size_t(z.total_out) : 0;
}

}  // namespace

bool zip_decompress(const uint8_t* in, size_t n, uint8_t* out, size_t out_n) {
    if (n >= out_n) {  // stored as it is
        if (n != out_n) return false;
        std::memcpy(out, in, n);
        return true;
    }
    Scratch& s = scratch();
    s.bytes.resize(out_n);
    uint8_t* t = s.bytes.data();
    size_t got = 0;
    if (!s.inflater ||
        libdeflate_zlib_decompress(s.inflater.get(), in, n, t, out_n, &got) != LIBDEFLATE_SUCCESS || got != out_n)
        return false;
    // The even bytes are the first half, the odd bytes the second.
    undo_predictor_interleaved(t, out_n, out);
    return true;
}

std::vector<uint8_t> zip_compress(const uint8_t* raw, size_t n, int level) {
    Scratch& s = scratch();
    if (level > 0 && (!s.deflater || s.level != level)) {
        s.deflater.reset(libdeflate_alloc_compressor(level));
        s.level = level;
    }
    if (level > 0 && !s.deflater) return std::vector<uint8_t>(raw, raw + n);
    s.bytes.resize(2 * n);
    uint8_t* split = s.bytes.data() + n;
    const size_t half = (n + 1) / 2;
    deinterleave(raw, split, split + half, n / 2);
    if (n % 2) split[half - 1] = raw[n - 1];
    uint8_t* t = s.bytes.data();
    apply_predictor(split, t, n);
    // The stream goes into the space `split` held, which is no longer needed; a stream no
    // smaller than the bytes is not kept, so n bytes of room will do.
    const size_t m = level > 0 ? libdeflate_zlib_compress(s.deflater.get(), t, n, t + n, n)
                               : isal_zlib_compress(s, t, n, t + n, n);
    if (m == 0 || m >= n) return std::vector<uint8_t>(raw, raw + n);
    return std::vector<uint8_t>(t + n, t + n + m);
}

}  // namespace lf
