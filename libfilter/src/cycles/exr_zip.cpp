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

// t[i] = t[i-1] + t[i] - 128, a running sum: within a vector by four shifted adds, then
// carried from the last byte of the vector before.
void undo_predictor(uint8_t* t, size_t n) {
    if (n < 2) return;
    const __m128i bias = _mm_set1_epi8(char(-128));
    __m128i carry = _mm_set1_epi8(char(t[0]));
    size_t i = 1;
    for (; i + 16 <= n; i += 16) {
        __m128i v = _mm_add_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(t + i)), bias);
        v = _mm_add_epi8(v, _mm_slli_si128(v, 1));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 2));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 4));
        v = _mm_add_epi8(v, _mm_slli_si128(v, 8));
        v = _mm_add_epi8(v, carry);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(t + i), v);
        carry = _mm_set1_epi8(char(t[i + 15]));
    }
    for (; i < n; ++i) t[i] = uint8_t(t[i - 1] + t[i] - 128);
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

// out[2i] = lo[i], out[2i+1] = hi[i].
void interleave(const uint8_t* lo, const uint8_t* hi, uint8_t* out, size_t pairs) {
    size_t i = 0;
    for (; i + 16 <= pairs; i += 16) {
        const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(lo + i));
        const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi + i));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 2 * i), _mm_unpacklo_epi8(a, b));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 2 * i + 16), _mm_unpackhi_epi8(a, b));
    }
    for (; i < pairs; ++i) {
        out[2 * i] = lo[i];
        out[2 * i + 1] = hi[i];
    }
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
    undo_predictor(t, out_n);
    // The even bytes are the first half, the odd bytes the second.
    const size_t half = (out_n + 1) / 2;
    interleave(t, t + half, out, out_n / 2);
    if (out_n % 2) out[out_n - 1] = t[half - 1];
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
