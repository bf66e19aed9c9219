#include "image.h"

#include <sys/mman.h>

#include <cstdlib>
#include <map>
#include <mutex>

namespace lf {
namespace {

constexpr size_t kHuge = size_t(2) << 20;
constexpr size_t kPoolCap = size_t(2) << 30;  // at most 2 GiB kept between uses

struct Pool {
    std::mutex mutex;
    std::multimap<size_t, void*> free;  // rounded size -> block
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
    {
        Pool& p = pool();
        std::lock_guard<std::mutex> lock(p.mutex);
        auto it = p.free.find(size);
        if (it != p.free.end()) {
            void* block = it->second;
            p.free.erase(it);
            p.kept -= size;
            return block;
        }
    }
    void* block = std::aligned_alloc(kHuge, size);
    if (!block) throw std::bad_alloc();
    madvise(block, size, MADV_HUGEPAGE);
    return block;
}

void pool_release(void* block, size_t bytes) {
    const size_t size = rounded(bytes);
    Pool& p = pool();
    {
        std::lock_guard<std::mutex> lock(p.mutex);
        if (p.kept + size <= kPoolCap) {
            p.free.emplace(size, block);
            p.kept += size;
            return;
        }
    }
    std::free(block);
}

void trim_buffer_pool() {
    Pool& p = pool();
    std::lock_guard<std::mutex> lock(p.mutex);
    for (auto& [size, block] : p.free) std::free(block);
    p.free.clear();
    p.kept = 0;
}

}  // namespace lf
