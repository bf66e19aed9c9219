// The memory of every image plane: large buffers on huge-page boundaries, kept in a pool
// between uses so that they are faulted in once.
#pragma once

#include <cstddef>
#include <limits>
#include <new>
#include <utility>
#include <vector>

namespace lf {

/// Allocates large buffers (4 MiB and up) on 2 MiB boundaries and asks for transparent huge
/// pages: on a virtual machine, faulting a plane in 4 KiB pages can cost more than filtering
/// it, and huge pages also spare the TLB on the strided taps of the filters.
/// Freed large blocks are kept in a pool and handed out again (faulted in already), until
/// trim_buffer_pool() gives them back; the C API trims after every execute unless the caller
/// asks it to keep them (keep_buffers). A kept block serves a smaller request split (the
/// rest stays kept), kept neighbours are joined, and a request larger than any kept block
/// grows the largest (mremap): the planes of one denoise come and go in many sizes, and a
/// block freed only to map a new one of another size would be faulted in again.
void* pool_allocate(size_t bytes);
void pool_release(void* p, size_t bytes);
void trim_buffer_pool();
/// Bytes the pool keeps for reuse now.
size_t buffer_pool_kept();

template <class T>
struct PageAllocator {
    using value_type = T;
    static constexpr size_t kLarge = size_t(4) << 20;
    PageAllocator() = default;
    template <class U>
    PageAllocator(const PageAllocator<U>&) {}
    T* allocate(size_t n) {
        const size_t bytes = n * sizeof(T);
        if (bytes < kLarge) return static_cast<T*>(::operator new(bytes));
        return static_cast<T*>(pool_allocate(bytes));
    }
    void deallocate(T* p, size_t n) {
        if (n * sizeof(T) < kLarge) ::operator delete(p);
        else pool_release(p, n * sizeof(T));
    }
    /// Elements made without a value are left uninitialised (Buffer(n), resize(n)): every
    /// plane is written in full before it is read, and zero-filling large planes only to
    /// overwrite them costs memory bandwidth. Buffer(n, 0.0f) fills.
    template <class U>
    void construct(U* p) noexcept {
#if defined(__SANITIZE_ADDRESS__)
        ::new (static_cast<void*>(p)) U(std::numeric_limits<U>::quiet_NaN());  // a read before a write shows
#else
        ::new (static_cast<void*>(p)) U;
#endif
    }
    template <class U, class... A>
    void construct(U* p, A&&... a) { ::new (static_cast<void*>(p)) U(std::forward<A>(a)...); }
    template <class U>
    bool operator==(const PageAllocator<U>&) const { return true; }
};

/// The float buffer of every image plane and large temporary.
using Buffer = std::vector<float, PageAllocator<float>>;

}  // namespace lf
