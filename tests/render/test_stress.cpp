// Many denoises at once in one process, through the C API only: each thread its own pass set
// and filter, and threads sharing one reference. Built and run under ThreadSanitizer too.
#include <gtest/gtest.h>
#include <libfilter/filter.h>

#include <atomic>
#include <cmath>
#include <string>
#include <thread>
#include <vector>

namespace {
std::string fixture(const char* n) { return std::string(LF_FIXTURES) + "/" + n; }

// Under ThreadSanitizer each filter and pass set runs on its calling thread: oneTBB is not instrumented,
// and TSan takes its work stealing for races. The races looked for here are those between
// API calls on different threads; results for 1 and 2 worker threads are compared elsewhere.
#if defined(__SANITIZE_THREAD__)
int workers(int) { return 1; }
#else
int workers(int i) { return 1 + i % 2; }
#endif
}  // namespace

TEST(Stress, ParallelDenoisesAgreeWithEachOther) {
    const int kThreads = 8, kRounds = 3;
    LFPassSet ref = lfReadPassSet(fixture("box_reference.exr").c_str(), 0);
    ASSERT_NE(ref, nullptr);
    lfSetPassSetInt(ref, "threads", workers(0));
    const char* types[] = {"auto", "separable", "atrous", "manifold"};
    std::vector<double> first(kThreads * kRounds, -1.0);
    std::atomic<int> failures{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < kThreads; ++t)
        pool.emplace_back([&, t] {
            for (int r = 0; r < kRounds; ++r) {
                LFPassSet in = lfReadPassSet(fixture("box_4spp.exr").c_str(), 0);
                lfSetPassSetInt(in, "threads", workers(t + r));
                LFFilter f = lfNewFilter(types[t % 4]);
                lfSetFilterPassSet(f, in);
                lfSetFilterInt(f, "threads", workers(t + r));
                lfCommitFilter(f);
                lfExecuteFilter(f);
                LFMetrics m{};
                lfComparePassSet(in, ref, 0, "denoised", &m);
                const char* msg = nullptr;
                if (lfGetError(&msg) != LF_ERROR_NONE || !std::isfinite(m.relmse)) ++failures;
                first[size_t(t * kRounds + r)] = m.relmse;
                lfReleaseFilter(f);
                lfReleasePassSet(in);
            }
        });
    for (auto& th : pool) th.join();
    lfReleasePassSet(ref);
    EXPECT_EQ(failures.load(), 0);
    // Same filter, same input: the same result, whatever ran beside it and on how many threads.
    for (int t = 0; t < kThreads; ++t)
        for (int r = 0; r < kRounds; ++r) EXPECT_EQ(first[size_t(t * kRounds + r)], first[size_t((t % 4) * kRounds)]);
}

TEST(Stress, ErrorsStayOnTheirThread) {
    std::vector<std::thread> pool;
    std::atomic<int> wrong{0};
    for (int t = 0; t < 8; ++t)
        pool.emplace_back([&, t] {
            for (int i = 0; i < 50; ++i) {
                const std::string name = "nosuch" + std::to_string(t);
                LFFilter f = lfNewFilter(name.c_str());
                const char* msg = nullptr;
                if (f || lfGetError(&msg) == LF_ERROR_NONE || std::string(msg).find(name) == std::string::npos) ++wrong;
            }
        });
    for (auto& th : pool) th.join();
    EXPECT_EQ(wrong.load(), 0);
}

TEST(Stress, NeighbouringFramesDenoisedAtOnce) {
    // Two filters at once, each on one frame with the other frame as its neighbour: each pass
    // set is the one's own and the other's neighbour, and a frame lends what it lends while it
    // is denoised itself. Both finish: neither holds its own lock while it waits for the other.
    LFPassSet frames[2] = {lfReadPassSet(fixture("moving_0001.exr").c_str(), 0),
                           lfReadPassSet(fixture("moving_0002.exr").c_str(), 0)};
    ASSERT_TRUE(frames[0] && frames[1]);
    auto denoise = [&](int k, LFPassSet own, LFPassSet other) {
        LFFilter f = lfNewFilter("auto");
        lfSetFilterPassSet(f, own);
        lfSetFilterNeighbour(f, k == 0 ? 1 : -1, other);
        lfSetFilterInt(f, "threads", workers(k));
        lfCommitFilter(f);
        lfExecuteFilter(f);
        const char* msg = nullptr;
        const bool ok = lfGetError(&msg) == LF_ERROR_NONE;
        lfReleaseFilter(f);
        return ok;
    };
    for (int round = 0; round < 3; ++round) {
        std::atomic<int> failures{0};
        std::thread a([&] { failures += !denoise(0, frames[0], frames[1]); });
        std::thread b([&] { failures += !denoise(1, frames[1], frames[0]); });
        a.join(), b.join();
        EXPECT_EQ(failures.load(), 0);
    }
    for (LFPassSet p : frames) lfReleasePassSet(p);
}
