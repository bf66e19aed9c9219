#include "image.h"

#include <bit>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>

#include <cstdlib>
#include <map>
#include <mutex>

namespace lf {
namespace {

constexpr size_t kHuge = size_t(2) << 20;
// At most a quarter of the machine's memory (2 GiB at least) is kept between uses: a 4K render
// with all its passes cycles more than 2 GiB of planes through one denoise.
size_t pool_cap() {
    static const size_t cap = [] {
        const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGESIZE);
        const size_t quarter = pages > 0 && size > 0 ? size_t(pages) * size_t(size) / 4 : 0;
        return std::max(size_t(2) << 30, quarter);
    }();
    return cap;
}

struct Pool {
    std::mutex mutex;
    std::multimap<size_t, void*> free;      // block size -> block
    std::map<void*, size_t> size_of;        // every live or kept block -> its size
    size_t kept = 0;
};
Pool& pool() {
    static Pool* p = new Pool;  // never destroyed: buffers may be freed during exit
    return *p;
}
size_t rounded(size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }

}  // namespace

void* pool_allocate(size_t bytes) {
    const size_t size = rounded(bytes);
    Pool& p = pool();
    {
        std::lock_guard<std::mutex> lock(p.mutex);
        // A kept block up to a quarter larger serves too (a plane more or less), so that
        // freed planes are reused rather than kept beside new ones.
        auto it = p.free.lower_bound(size);
        if (it != p.free.end() && it->first <= size + size / 4) {
            void* block = it->second;
            p.kept -= it->first;
            p.free.erase(it);
            return block;
        }
    }
    void* block = std::aligned_alloc(kHuge, size);
    if (!block) throw std::bad_alloc();
    madvise(block, size, MADV_HUGEPAGE);
    std::lock_guard<std::mutex> lock(p.mutex);
    p.size_of[block] = size;
    return block;
}

void pool_release(void* block, size_t) {
    Pool& p = pool();
    {
        std::lock_guard<std::mutex> lock(p.mutex);
        const size_t size = p.size_of.at(block);
        if (p.kept + size <= pool_cap()) {
            p.free.emplace(size, block);
            p.kept += size;
            return;
        }
        p.size_of.erase(block);
    }
    std::free(block);
}

void trim_buffer_pool() {
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    for (auto& [size, block] : p.free) {
        p.size_of.erase(block);
        std::free(block);
    }
    p.free.clear();
    p.kept = 0;
}

size_t buffer_pool_kept() {
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    return p.kept;
}

Image Image::zeros(int w, int h, int c) {
    Image im = uninitialized(w, h, c);
    constexpr size_t kChunk = size_t(1) << 16;
    const size_t n = im.data.size();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, (n + kChunk - 1) / kChunk), [&](const tbb::blocked_range<size_t>& r) {
        std::fill(im.data.data() + r.begin() * kChunk, im.data.data() + std::min(n, r.end() * kChunk), 0.0f);
    });
    return im;
}

LF_ROW_KERNEL
ValueScan scan_values(float* p, size_t n) {
    // The peak as the bits of a float: floats >= 0 order as their bits do, and a max over
    // ints vectorises (one over floats would not, for NaN). NaN and Inf count as 0.
    const int* bits = reinterpret_cast<const int*>(p);
    int bad = 0, tiny = 0, mx = 0;
    for (size_t i = 0; i < n; ++i) {
        const int a = bits[i] & 0x7fffffff;
        bad += a >= 0x7f800000;
        tiny += a != 0 && a < 0x00800000;
        const int finite = a < 0x7f800000 ? a : 0;
        mx = finite > mx ? finite : mx;
    }
    if (tiny)
        for (size_t i = 0; i < n; ++i)
            if (std::abs(p[i]) < std::numeric_limits<float>::min()) p[i] = 0.0f;
    return {bad, std::bit_cast<float>(mx)};
}

}  // namespace lf
