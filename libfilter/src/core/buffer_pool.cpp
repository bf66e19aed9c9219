// The buffer pool (buffer_pool.h): huge-page-aligned mappings, kept between uses up to a cap,
// split and joined so that a block once faulted in serves requests of any size.
#include "core/buffer_pool.h"

#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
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

// The kept blocks, by address (to join neighbours) and by size (to find the best fit).
struct Pool {
    std::mutex mutex;
    std::map<char*, size_t> by_address;
    std::multimap<size_t, char*> by_size;
    size_t kept = 0;

    void keep(char* block, size_t size) {
        by_address.emplace(block, size);
        by_size.emplace(size, block);
        kept += size;
    }
    void take(std::map<char*, size_t>::iterator it) {
        auto [first, last] = by_size.equal_range(it->second);
        by_size.erase(std::find_if(first, last, [&](const auto& kv) { return kv.second == it->first; }));
        kept -= it->second;
        by_address.erase(it);
    }
};
Pool& pool() {
    static Pool* p = new Pool;  // never destroyed: buffers may be freed during exit
    return *p;
}
size_t rounded(size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }

// A new mapping of `size` bytes on a 2 MiB boundary (the slack either side unmapped).
char* map_new(size_t size) {
    void* p = mmap(nullptr, size + kHuge, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    char* base = static_cast<char*>(p);
    char* block = reinterpret_cast<char*>((reinterpret_cast<uintptr_t>(base) + kHuge - 1) / kHuge * kHuge);
    if (block > base) munmap(base, size_t(block - base));
    if (block + size < base + size + kHuge) munmap(block + size, size_t(base + size + kHuge - (block + size)));
    madvise(block, size, MADV_HUGEPAGE);
    return block;
}

// A kept block grown (or moved) to `size`: its pages are kept, only the rest is faulted in.
// Null where the kernel cannot (the block spans mappings it would not join).
char* grow(char* block, size_t old_size, size_t size) {
    void* p = mremap(block, old_size, size, MREMAP_MAYMOVE);
    if (p == MAP_FAILED) return nullptr;
    madvise(p, size, MADV_HUGEPAGE);
    return static_cast<char*>(p);
}

}  // namespace

void* pool_allocate(size_t bytes) {
    const size_t size = rounded(bytes);
    Pool& p = pool();
    char* larger = nullptr;
    size_t larger_size = 0;
    {
        std::lock_guard<std::mutex> lock(p.mutex);
        // The smallest kept block that holds it, split: the rest stays kept.
        auto fit = p.by_size.lower_bound(size);
        if (fit != p.by_size.end()) {
            char* block = fit->second;
            const size_t block_size = fit->first;
            p.take(p.by_address.find(block));
            if (block_size > size) p.keep(block + size, block_size - size);
            return block;
        }
        // None holds it: the largest is grown to it, outside the lock.
        if (!p.by_size.empty()) {
            larger = std::prev(p.by_size.end())->second;
            larger_size = std::prev(p.by_size.end())->first;
            p.take(p.by_address.find(larger));
        }
    }
    if (larger) {
        if (char* block = grow(larger, larger_size, size)) return block;
        munmap(larger, larger_size);
    }
    return map_new(size);
}

void pool_release(void* released, size_t bytes) {
    char* block = static_cast<char*>(released);
    size_t size = rounded(bytes);
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    if (p.kept + size > pool_cap()) {
        munmap(block, size);
        return;
    }
    // Joined with the kept blocks either side, so that a larger request fits again.
    auto next = p.by_address.find(block + size);
    if (next != p.by_address.end()) size += next->second, p.take(next);
    auto after = p.by_address.lower_bound(block);
    if (after != p.by_address.begin()) {
        auto before = std::prev(after);
        if (before->first + before->second == block) {
            block = before->first, size += before->second;
            p.take(before);
        }
    }
    p.keep(block, size);
}

void trim_buffer_pool() {
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    for (const auto& [block, size] : p.by_address) munmap(block, size);
    p.by_address.clear();
    p.by_size.clear();
    p.kept = 0;
}

size_t buffer_pool_kept() {
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    return p.kept;
}

}  // namespace lf
