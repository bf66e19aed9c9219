// OpenEXR's ZIP chunk transform through ISA-L and libdeflate (cycles/exr_zip.h): what zip_compress
// stores, zip_decompress gives back, whatever the length; incompressible chunks are stored as
// they are; corrupt data is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "cycles/exr_zip.h"

using namespace lf;

namespace {

// Bytes like a chunk of float pixels: smooth values, a few noisy ones.
std::vector<uint8_t> pixel_like(size_t n, unsigned seed) {
    std::mt19937 rng(seed);
    std::vector<uint8_t> out(n);
    for (size_t i = 0; i + 4 <= n; i += 4) {
        const float v = 0.5f + 0.25f * std::sin(float(i) * 0.001f) + (rng() % 16 == 0 ? float(rng() % 100) : 0.0f);
        std::memcpy(out.data() + i, &v, 4);
    }
    for (size_t i = n / 4 * 4; i < n; ++i) out[i] = uint8_t(rng());
    return out;
}

}  // namespace

TEST(ExrZip, RoundTripsAtEveryLengthAndLevel) {
    for (size_t n : {size_t(1), size_t(2), size_t(15), size_t(16), size_t(17), size_t(33), size_t(4097),
                     size_t(1920 * 16 * 4 * 7 + 3)})
        for (int level : {0, 1, 4, 12}) {  // 0: ISA-L
            const std::vector<uint8_t> raw = pixel_like(n, unsigned(n));
            const std::vector<uint8_t> stored = zip_compress(raw.data(), raw.size(), level);
            ASSERT_LE(stored.size(), raw.size());
            std::vector<uint8_t> back(n, 0xAB);
            ASSERT_TRUE(zip_decompress(stored.data(), stored.size(), back.data(), back.size())) << n;
            EXPECT_EQ(back, raw) << "n " << n << " level " << level;
        }
}

TEST(ExrZip, CompressesPixelsAndStoresNoiseAsItIs) {
    std::vector<uint8_t> smooth(1 << 16);  // floats that change every 64 pixels, as flat walls do
    for (size_t i = 0; i < smooth.size() / 4; ++i) {
        const float v = 0.125f * float((i / 64) % 50);
        std::memcpy(smooth.data() + 4 * i, &v, 4);
    }
    std::mt19937 rng(7);
    std::vector<uint8_t> noise(5000);
    for (auto& b : noise) b = uint8_t(rng());
    for (int level : {0, 4}) {
        EXPECT_LT(zip_compress(smooth.data(), smooth.size(), level).size(), smooth.size() / 2);
        const std::vector<uint8_t> stored = zip_compress(noise.data(), noise.size(), level);
        EXPECT_EQ(stored, noise);  // the chunk is stored uncompressed
        std::vector<uint8_t> back(noise.size());
        ASSERT_TRUE(zip_decompress(stored.data(), stored.size(), back.data(), back.size()));
        EXPECT_EQ(back, noise);
    }
}

TEST(ExrZip, RefusesCorruptOrShortData) {
    const std::vector<uint8_t> raw = pixel_like(10000, 3);
    std::vector<uint8_t> stored = zip_compress(raw.data(), raw.size(), 4);
    ASSERT_LT(stored.size(), raw.size());
    std::vector<uint8_t> back(raw.size());
    // Cut short.
    EXPECT_FALSE(zip_decompress(stored.data(), stored.size() / 2, back.data(), back.size()));
    // A flipped byte breaks the stream or its checksum.
    stored[stored.size() / 2] ^= 0x5a;
    EXPECT_FALSE(zip_decompress(stored.data(), stored.size(), back.data(), back.size()));
    // Larger than the chunk can hold.
    std::vector<uint8_t> big(back.size() + 1);
    EXPECT_FALSE(zip_decompress(big.data(), big.size(), back.data(), back.size()));
}
