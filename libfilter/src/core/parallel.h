// Parallel loops over planes in chunks of whole rows (oneTBB). Every result the library
// computes with them is the same for any thread count: a chunk's work never depends on
// which thread runs it or on the order chunks finish in.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstddef>

namespace lf {

/// Runs fn(begin, end) over [0, n) in parallel, in chunks of 16 whole rows of `width` elements.
template <class Fn>
void parallel_chunks(size_t n, size_t width, Fn fn) {
    const size_t chunk = std::max<size_t>(width, 1) * 16;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, (n + chunk - 1) / chunk), [&](const tbb::blocked_range<size_t>& r) {
        fn(r.begin() * chunk, std::min(n, r.end() * chunk));
    });
}

/// Runs fn() on at most `threads` threads (0: every core), the calling one among them.
template <class Fn>
void run_on_threads(int threads, Fn&& fn) {
    tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
    arena.execute(fn);
}

}  // namespace lf
