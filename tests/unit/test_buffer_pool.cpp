// The buffer pool (core/buffer_pool.h): blocks once faulted in serve later requests of any size.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>

#include "core/buffer_pool.h"

namespace {

constexpr size_t MiB = size_t(1) << 20;

TEST(BufferPool, ASmallerRequestTakesPartOfAKeptBlockAndLeavesTheRest) {
    lf::trim_buffer_pool();
    char* big = static_cast<char*>(lf::pool_allocate(12 * MiB));
    std::memset(big, 1, 12 * MiB);
    lf::pool_release(big, 12 * MiB);
    EXPECT_EQ(lf::buffer_pool_kept(), 12 * MiB);
    char* a = static_cast<char*>(lf::pool_allocate(4 * MiB));
    char* b = static_cast<char*>(lf::pool_allocate(8 * MiB));
    EXPECT_EQ(a, big);
    EXPECT_EQ(b, big + 4 * MiB);
    EXPECT_EQ(lf::buffer_pool_kept(), 0u);
    EXPECT_EQ(b[0], 1);  // the same pages, not new ones
    // Freed, the two parts are one block again, which a request of the whole takes.
    lf::pool_release(b, 8 * MiB);
    lf::pool_release(a, 4 * MiB);
    EXPECT_EQ(lf::buffer_pool_kept(), 12 * MiB);
    char* again = static_cast<char*>(lf::pool_allocate(12 * MiB));
    EXPECT_EQ(again, big);
    lf::pool_release(again, 12 * MiB);
    lf::trim_buffer_pool();
    EXPECT_EQ(lf::buffer_pool_kept(), 0u);
}

TEST(BufferPool, ARequestLargerThanAnyKeptBlockGrowsOneKeepingItsPages) {
    lf::trim_buffer_pool();
    char* small = static_cast<char*>(lf::pool_allocate(4 * MiB));
    std::memset(small, 7, 4 * MiB);
    lf::pool_release(small, 4 * MiB);
    char* grown = static_cast<char*>(lf::pool_allocate(10 * MiB));  // rounded to 10 MiB: 2 MiB units
    EXPECT_EQ(lf::buffer_pool_kept(), 0u);  // the kept block went into it
    EXPECT_EQ(grown[4 * MiB - 1], 7);       // its pages moved with it
    std::memset(grown, 3, 10 * MiB);        // and all of it is there
    lf::pool_release(grown, 10 * MiB);
    EXPECT_EQ(lf::buffer_pool_kept(), 10 * MiB);
    lf::trim_buffer_pool();
}

TEST(BufferPool, BlocksOfOddSizesAreKeptInWholeHugePages) {
    lf::trim_buffer_pool();
    void* p = lf::pool_allocate(5 * MiB + 3);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % (2 * MiB), 0u);
    lf::pool_release(p, 5 * MiB + 3);
    EXPECT_EQ(lf::buffer_pool_kept(), 6 * MiB);
    lf::trim_buffer_pool();
}

}  // namespace
