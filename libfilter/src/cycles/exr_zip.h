// OpenEXR's ZIP and ZIPS chunk compression, with libdeflate in place of zlib.
//
// The format, as OpenEXR defines it: the chunk's packed bytes are split into the even and
// the odd bytes, each byte is stored as its difference from the one before (+128, mod 256),
// and the result is one zlib stream. A chunk the stream would not make smaller is stored as
// it is. libdeflate writes and reads the same zlib streams as zlib, faster.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lf {

/// Unpacks one chunk of `n` stored bytes into `out` (`out_n` bytes, the chunk's unpacked
/// size). False if the data is corrupt.
bool zip_decompress(const uint8_t* in, size_t n, uint8_t* out, size_t out_n);

/// Compresses `n` packed bytes at `level` (1-12, libdeflate's scale) into what the chunk
/// stores: the zlib stream, or the bytes as they are where that is not smaller.
std::vector<uint8_t> zip_compress(const uint8_t* raw, size_t n, int level);

}  // namespace lf
