// The buffer pool (buffer_pool.h): huge-page-aligned blocks, kept between uses up to a cap.
#include "core/buffer_pool.h"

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
        // None fits: give back kept blocks (the largest first) worth the new one, so that
        // kept and live blocks together grow no larger than the live ones need. A block of
        // the wrong size would only be faulted in again under a new address.
        size_t freed = 0;
        while (freed < size && !p.free.empty()) {
            auto last = std::prev(p.free.end());
            freed += last->first;
            p.kept -= last->first;
            p.size_of.erase(last->second);
            std::free(last->second);
            p.free.erase(last);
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

}  // namespace lf
