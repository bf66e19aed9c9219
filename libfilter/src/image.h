// Planar float images: the one data type every filter takes and returns.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <limits>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

/// The row kernels of the filters are compiled three times, for x86-64-v4 (AVX-512), x86-64-v3
/// (AVX2) and baseline x86-64, and the loader picks one for the CPU (GCC target_clones, an
/// ifunc): plain loops, no -march in the build, 16- or 8-wide vectors where the machine has
/// them. Not in sanitizer builds: the ifunc resolver runs before the sanitizer's runtime is up.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_THREAD__) && \
    !defined(__SANITIZE_ADDRESS__)
#define LF_ROW_KERNEL __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define LF_ROW_KERNEL
#endif

namespace lf {

/// Allocates large buffers (4 MiB and up) on 2 MiB boundaries and asks for transparent huge
/// pages. A 1080p plane is 8 MiB; faulting it in 4 KiB pages costs more than filtering it on
/// a virtual machine (measured: 80 ms against 2 ms for 24 MiB), and huge pages also spare
/// the TLB on the strided taps of the filters.
/// Freed large blocks are kept in a pool and handed out again (faulted in already), until
/// trim_buffer_pool() gives them back; the C API trims after every execute.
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
    /// plane is written in full before it is read, and zero-filling 8 MiB planes only to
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

/// An error with a message meant for the user (names the file and the problem).
struct Error : std::runtime_error {
    enum class Kind { InvalidArgument, InvalidOperation, Io, Cancelled };
    Kind kind;
    Error(Kind k, const std::string& msg) : std::runtime_error(msg), kind(k) {}
};

/// A width x height image of `channels` planes, stored plane after plane (planar), so that
/// loops over one channel of a row are contiguous and vectorise.
/// What a scan of a plane's values found: how many are NaN or Inf, and the largest finite
/// |value|. Scans add up over the parts of a plane.
struct ValueScan {
    long long nonfinite = 0;
    float peak = 0.0f;
    void add(const ValueScan& o) {
        nonfinite += o.nonfinite;
        peak = peak > o.peak ? peak : o.peak;
    }
};
/// Scans p[0, n) and flushes its denormals to 0 (they carry no visible light, and make every
/// later multiply slow). Vectorised; the decoder runs it on each strip while it is in cache.
ValueScan scan_values(float* p, size_t n);

struct Image {
    int width = 0, height = 0, channels = 0;
    Buffer data;

    Image() = default;
    Image(int w, int h, int c, float fill = 0.0f)
        : width(w), height(h), channels(c), data(size_t(w) * h * c, fill) {}
    /// An image whose planes the caller writes in full before reading them.
    static Image uninitialized(int w, int h, int c) {
        Image im;
        im.width = w, im.height = h, im.channels = c;
        im.data = Buffer(size_t(w) * h * c);
        return im;
    }
    /// Filled with 0 by all threads; the constructor fills on one (the manifold filter's 20
    /// accumulation planes at 1080p are 166 MB).
    static Image zeros(int w, int h, int c);

    size_t pixels() const { return size_t(width) * height; }
    bool empty() const { return data.empty(); }
    float* plane(int c) { return data.data() + size_t(c) * pixels(); }
    const float* plane(int c) const { return data.data() + size_t(c) * pixels(); }
    float* row(int c, int y) { return plane(c) + size_t(y) * width; }
    const float* row(int c, int y) const { return plane(c) + size_t(y) * width; }
    float& at(int c, int x, int y) { return plane(c)[size_t(y) * width + x]; }
    float at(int c, int x, int y) const { return plane(c)[size_t(y) * width + x]; }
    bool same_size(const Image& o) const { return width == o.width && height == o.height; }
};

/// Called with the fraction done in [0,1]; returning false asks the work to stop.
using Progress = bool (*)(void* user, double fraction);
struct ProgressSink {
    Progress fn = nullptr;
    void* user = nullptr;
    double begin = 0.0, end = 1.0;  // the share of the whole job this stage covers
    /// Reports `f` of this stage; throws Error(Cancelled) if the callback says stop.
    void report(double f) const {
        if (fn && !fn(user, begin + (end - begin) * f))
            throw Error(Error::Kind::Cancelled, "cancelled by the progress callback");
    }
    ProgressSink sub(double b, double e) const {
        return {fn, user, begin + (end - begin) * b, begin + (end - begin) * e};
    }
};

}  // namespace lf
