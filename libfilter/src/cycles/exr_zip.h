// OpenEXR's ZIP and ZIPS chunk compression, with ISA-L and libdeflate in place of zlib.
//
// The format, as OpenEXR defines it: the chunk's packed bytes are split into the even and
// the odd bytes, each byte is stored as its difference from the one before (+128, mod 256),
// and the result is one zlib stream. A chunk the stream would not make smaller is stored as
// it is. Both libraries write and read the same zlib streams as zlib, faster: ISA-L's igzip
// (Intel's Intelligent Storage Acceleration Library, vectorised for the machine at run time)
// compresses several times faster than zlib's fastest level for files a few percent larger;
// libdeflate's levels trade time for size up to smaller files than zlib's; libdeflate reads.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lf {

/// ISA-L's level (0-3) for zip_compress' level 0: its level 2 is about as fast as its 0 and 1
/// and makes smaller files; 3 takes twice as long.
constexpr int kFastLevel = 2;

/// Unpacks one chunk of `n` stored bytes into `out` (`out_n` bytes, the chunk's unpacked
/// size). False if the data is corrupt.
bool zip_decompress(const uint8_t* in, size_t n, uint8_t* out, size_t out_n);

/// Compresses `n` packed bytes into what the chunk stores: the zlib stream, or the bytes as
/// they are where that is not smaller. `level` 0: ISA-L at kFastLevel; 1-12: libdeflate's
/// levels.
std::vector<uint8_t> zip_compress(const uint8_t* raw, size_t n, int level);

}  // namespace lf
