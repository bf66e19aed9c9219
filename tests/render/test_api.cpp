// The C API: misuse gives error text and no crash; a pass set is denoised end to end.
#include <gtest/gtest.h>
#include <OpenImageIO/imageio.h>
#include <libfilter/filter.h>
#include <libfilter/filter.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;

namespace {
std::string fixture(const char* name) { return std::string(LF_FIXTURES) + "/" + name; }

// Returns the pending error's code and expects its message to contain `what`.
LFError expect_error(const char* what) {
    const char* msg = nullptr;
    const LFError e = lfGetError(&msg);
    EXPECT_NE(e, LF_ERROR_NONE) << "expected an error about: " << what;
    if (e != LF_ERROR_NONE) {
        EXPECT_NE(msg, nullptr);
        EXPECT_NE(std::string(msg).find(what), std::string::npos) << msg;
    }
    return e;
}
void expect_no_error() {
    const char* msg = nullptr;
    const LFError e = lfGetError(&msg);
    EXPECT_EQ(e, LF_ERROR_NONE) << (msg ? msg : "");
}
fs::path scratch() {
    fs::path d = fs::temp_directory_path() / ("lf_api_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
}
}  // namespace

TEST(Api, UnknownFilterType) {
    EXPECT_EQ(lfNewFilter("nosuch"), nullptr);
    EXPECT_EQ(expect_error("unknown filter type 'nosuch'"), LF_ERROR_INVALID_ARGUMENT);
    EXPECT_EQ(lfNewFilter(nullptr), nullptr);
    expect_error("unknown filter type");
}

TEST(Api, UnknownAndMistypedParameters) {
    LFFilter f = lfNewFilter("bilateral");
    ASSERT_NE(f, nullptr);
    lfSetFilterInt(f, "radiuss", 3);
    EXPECT_EQ(expect_error("unknown parameter 'radiuss'"), LF_ERROR_INVALID_ARGUMENT);
    lfSetFilterFloat(f, "radius", 3.0f);
    expect_error("is int, not float");
    lfSetFilterInt(f, "radius", 5);
    expect_no_error();
    EXPECT_EQ(lfGetFilterInt(f, "radius"), 5);
    EXPECT_FLOAT_EQ(lfGetFilterFloat(f, "sigma_albedo"), -1.0f);  // by pass
    lfSetFilterInt(f, "radius", -2);
    lfCommitFilter(f);
    expect_error("radius must be in 0..64");
    lfReleaseFilter(f);
}

TEST(Api, MissingImageAndWrongSize) {
    LFFilter f = lfNewFilter("bilateral");
    lfCommitFilter(f);
    expect_error("no \"color\" image");
    std::vector<float> color(8 * 6 * 3, 1.0f), albedo(7 * 6 * 3, 0.5f), out(8 * 6 * 3);
    lfSetFilterImage(f, "color", color.data(), 8, 6, 3);
    lfCommitFilter(f);
    expect_error("no \"output\" image");
    lfSetFilterImage(f, "output", out.data(), 8, 6, 3);
    lfSetFilterImage(f, "albedo", albedo.data(), 7, 6, 3);
    lfCommitFilter(f);
    expect_error("\"albedo\" is 7x6 but \"color\" is 8x6");
    lfSetFilterImage(f, "colour", color.data(), 8, 6, 3);
    expect_error("unknown image 'colour'");
    lfSetFilterImage(f, "albedo", nullptr, 8, 6, 3);
    expect_error("no data");
    lfUnsetFilterImage(f, "albedo");
    lfExecuteFilter(f);
    EXPECT_EQ(expect_error("must be committed"), LF_ERROR_INVALID_OPERATION);
    lfCommitFilter(f);
    lfExecuteFilter(f);
    expect_no_error();
    for (float v : out) EXPECT_NEAR(v, 1.0f, 1e-6f);  // a constant image comes back unchanged
    lfReleaseFilter(f);
}

// keep_buffers keeps a run's large planes for the next run (a frame sequence) and says how
// much in the report; 0, the default, gives them back. The results do not depend on it.
TEST(Api, KeepBuffersForTheNextRun) {
    constexpr int W = 1024, H = 1024;  // planes of 4 MiB, as large as the pool keeps
    std::vector<float> color(size_t(W) * H * 3), albedo(color.size(), 0.5f), out(color.size());
    for (size_t i = 0; i < color.size(); ++i) color[i] = 0.5f + 0.25f * std::sin(float(i % 997));
    auto run = [&](int keep) {
        lf::Filter f("separable");
        f.set("radius", 2);
        f.set("keep_buffers", keep);
        f.setImage("color", color.data(), W, H, 3);
        f.setImage("albedo", albedo.data(), W, H, 3);
        f.setImage("output", out.data(), W, H, 3);
        f.commit();
        f.execute();
        const std::string r = f.report();
        const std::string key = "\"buffers_kept_bytes\":";
        const size_t at = r.find(key);
        EXPECT_NE(at, std::string::npos) << r;
        return std::make_pair(std::stod(r.substr(at + key.size())), out);
    };
    const auto [kept1, out1] = run(1);
    EXPECT_GE(kept1, double(W) * H * 4) << "a run with keep_buffers 1 keeps its planes";
    const auto [kept2, out2] = run(1);
    EXPECT_GE(kept2, double(W) * H * 4);
    const auto [kept0, out0] = run(0);
    EXPECT_EQ(kept0, 0.0) << "keep_buffers 0 gives them back";
    EXPECT_EQ(out1, out0);
    EXPECT_EQ(out2, out0);  // reused planes give the same result
    LFFilter f = lfNewFilter("separable");
    lfSetFilterInt(f, "keep_buffers", 2);
    lfCommitFilter(f);
    expect_error("keep_buffers must be in 0..1");
    lfReleaseFilter(f);
}

TEST(Api, NullHandlesAreErrorsNotCrashes) {
    lfCommitFilter(nullptr);
    expect_error("filter handle is NULL");
    EXPECT_EQ(lfGetPassSetInt(nullptr, "width"), 0);
    expect_error("pass set handle is NULL");
    lfWritePassSet(nullptr, "/tmp/x.exr");
    expect_error("NULL");
    lfReleaseFilter(nullptr);
    lfReleasePassSet(nullptr);
    expect_no_error();
}

TEST(Api, BadFileNamesTheFile) {
    const std::string path = fixture("does_not_exist.exr");
    EXPECT_EQ(lfReadPassSet(path.c_str(), 0), nullptr);
    EXPECT_EQ(expect_error(path.c_str()), LF_ERROR_IO);
}

TEST(Api, NeighboursOfAWindowOfFrames) {
    LFPassSet prev = lfReadPassSet(fixture("moving_0001.exr").c_str(), 0);
    LFPassSet here = lfReadPassSet(fixture("moving_0002.exr").c_str(), 0);
    LFPassSet other = lfReadPassSet(fixture("box_4spp.exr").c_str(), 0);  // 96 px, not 64
    ASSERT_TRUE(prev && here && other);
    LFFilter f = lfNewFilter("auto");
    lfSetFilterPassSet(f, here);
    lfSetFilterNeighbour(f, 0, prev);
    expect_error("offset 0 is not in -8..-1 or 1..8");
    lfSetFilterNeighbour(f, 9, prev);
    expect_error("offset 9");
    lfSetFilterNeighbour(f, -1, here);
    expect_error("own pass set cannot be its neighbour");
    lfSetFilterNeighbour(f, -1, prev);
    lfSetFilterNeighbour(f, 1, other);
    expect_no_error();
    lfCommitFilter(f);
    lfExecuteFilter(f);
    expect_no_error();
    const auto report = nlohmann::json::parse(lfGetFilterReport(f));
    const auto& w = report["layers"][0]["window"];
    EXPECT_TRUE(w["used"].get<bool>());
    ASSERT_EQ(w["frames"].size(), 1u);  // the 96 px frame is left out, and named
    EXPECT_EQ(w["frames"][0]["offset"].get<int>(), -1);
    ASSERT_EQ(w["warnings"].size(), 1u);
    EXPECT_NE(w["warnings"][0].get<std::string>().find("box_4spp.exr"), std::string::npos);
    EXPECT_GT(w["neighbours_bytes"].get<double>(), 64.0 * 64 * 4 * 10);
    // Unset, and window 0: the frame alone.
    lfSetFilterNeighbour(f, 1, nullptr);
    lfSetFilterInt(f, "window", 0);
    lfCommitFilter(f);
    lfExecuteFilter(f);
    expect_no_error();
    EXPECT_FALSE(nlohmann::json::parse(lfGetFilterReport(f))["layers"][0].contains("window"));
    lfReleaseFilter(f);
    for (LFPassSet p : {prev, here, other}) lfReleasePassSet(p);
    lfGetError(nullptr);
}

// Online: each frame's pass set keeps the history its filter made, and the next frame's filter
// averages with it; a pass set denoised with other settings lends its own samples only.
TEST(Api, OnlineHistoryPassesFromFrameToFrame) {
    std::vector<LFPassSet> frames;
    for (int k = 1; k <= 3; ++k) frames.push_back(lfReadPassSet(fixture(("static_000" + std::to_string(k) + ".exr").c_str()).c_str(), 0));
    for (LFPassSet p : frames) ASSERT_NE(p, nullptr);
    auto run = [&](size_t k, int history) {
        LFFilter f = lfNewFilter("auto");
        lfSetFilterPassSet(f, frames[k]);
        if (k > 0) lfSetFilterNeighbour(f, -1, frames[k - 1]);
        lfSetFilterNeighbour(f, 1, frames[(k + 1) % frames.size()]);  // online reads the frame before only
        lfSetFilterInt(f, "history", history);
        lfCommitFilter(f);
        lfExecuteFilter(f);
        expect_no_error();
        const auto w = nlohmann::json::parse(lfGetFilterReport(f))["layers"][0]["window"];
        lfReleaseFilter(f);
        return w;
    };
    const auto first = run(0, 4);
    EXPECT_FALSE(first["used"].get<bool>());
    EXPECT_EQ(first["history"].get<int>(), 4);
    const auto second = run(1, 4), third = run(2, 4);
    ASSERT_EQ(second["frames"].size(), 1u);
    EXPECT_EQ(second["frames"][0]["offset"].get<int>(), -1);
    EXPECT_GT(second["frames"][0]["kept"].get<double>(), 0.9 * 64 * 64);  // nothing moves
    // Frame 2's history is frame 1 (2 frames a pixel); frame 3's holds frames 1 and 2.
    EXPECT_GT(second["mean_samples"].get<double>(), 1.8);
    EXPECT_LT(second["mean_samples"].get<double>(), 2.0 + 1e-6);
    EXPECT_GT(third["mean_samples"].get<double>(), second["mean_samples"].get<double>() + 0.7);
    // History 2 caps it: once full, a = 1/2, and the mean is worth (2 - a) / a = 3 frames at most.
    run(0, 2);
    run(1, 2);
    const auto capped = run(2, 2);
    EXPECT_LT(capped["mean_samples"].get<double>(), third["mean_samples"].get<double>());
    EXPECT_GT(capped["mean_samples"].get<double>(), second["mean_samples"].get<double>());
    // Frame 2's history was made with history 2: with history 4, frame 3's history is frame
    // 2's own samples.
    const auto fresh = run(2, 4);
    EXPECT_NEAR(fresh["mean_samples"].get<double>(), second["mean_samples"].get<double>(), 0.05);
    for (LFPassSet p : frames) lfReleasePassSet(p);
    lfGetError(nullptr);
}

TEST(Api, NoSuchLayer) {
    LFPassSet ps = lfReadPassSet(fixture("two_layers.exr").c_str(), 0);
    ASSERT_NE(ps, nullptr);
    EXPECT_EQ(lfGetPassSetInt(ps, "layerCount"), 2);
    LFFilter f = lfNewFilter("bilateral");
    lfSetFilterPassSet(f, ps);
    lfSetFilterString(f, "view_layer", "Nope");
    lfCommitFilter(f);
    expect_error("no layer 'Nope' (layers: ");
    lfSetFilterString(f, "view_layer", "Back Layer");
    lfCommitFilter(f);
    lfExecuteFilter(f);
    expect_no_error();
    // The layer that was not run has no denoised image; the one that was has.
    ASSERT_EQ(lfGetPassSetInt(ps, "layerCount"), 2);
    const int back = std::string(lfGetPassSetLayerName(ps, 0)) == "Back Layer" ? 0 : 1;
    const std::string png = (std::filesystem::temp_directory_path() / "lf_no_such_layer.png").string();
    lfWritePassSetPreview(ps, png.c_str(), 1 - back, "denoised", "Standard");
    expect_error("has not been denoised");
    lfWritePassSetPreview(ps, png.c_str(), back, "denoised", "Standard");
    expect_no_error();
    std::filesystem::remove(png);
    lfReleaseFilter(f);
    lfReleasePassSet(ps);
    lfGetError(nullptr);
}

TEST(Api, DenoisesAPassSetAndWritesEveryChannel) {
    const auto dir = scratch();
    lf::PassSet in(fixture("box_4spp.exr"));
    lf::PassSet ref(fixture("box_reference.exr"));
    lf::Filter f("bilateral");
    f.setPassSet(in);
    f.set("passes", 1);
    int calls = 0;
    f.setProgressMonitorFunction([](void* u, double) { ++*static_cast<int*>(u); return 1; }, &calls);
    f.commit();
    f.execute();
    EXPECT_GT(calls, 0);
    const std::string report = f.report();
    for (const char* key : {"\"passes_used\"", "\"timings_ms\"", "\"light_passes\"", "\"DiffInd\""})
        EXPECT_NE(report.find(key), std::string::npos) << key << " in " << report;
    const LFMetrics noisy = in.compare(ref, 0, "noisy"), den = in.compare(ref, 0, "denoised");
    EXPECT_LT(den.relmse, noisy.relmse / 2);
    EXPECT_GT(den.ssim, noisy.ssim);

    const std::string out = (dir / "out.exr").string();
    in.write(out);
    auto a = OIIO::ImageInput::open(fixture("box_4spp.exr"));
    auto b = OIIO::ImageInput::open(out);
    ASSERT_TRUE(a && b);
    const auto& an = a->spec().channelnames;
    const auto& bn = b->spec().channelnames;
    for (const auto& n : an) EXPECT_NE(std::find(bn.begin(), bn.end(), n), bn.end()) << n;
    for (const char* n : {"ViewLayer.Noisy Image.R", "ViewLayer.Noisy Image.A", "ViewLayer.Denoised DiffInd.G"})
        EXPECT_NE(std::find(bn.begin(), bn.end(), n), bn.end()) << n;
    EXPECT_EQ(b->spec().get_string_attribute("cycles.ViewLayer.samples"), "4");

    // Writing onto the input is refused, and the input is untouched.
    const auto before = fs::last_write_time(fixture("box_4spp.exr"));
    EXPECT_THROW(in.write(fixture("box_4spp.exr")), lf::Exception);
    EXPECT_EQ(fs::last_write_time(fixture("box_4spp.exr")), before);
    fs::remove_all(dir);
}

TEST(Api, HalvesAreOneRenderWithMeasuredVariance) {
    // The halves read as one pass set give the 16-spp render: its noisy image scores as the
    // 16-spp file does, and the filter reports the variance it measured from them.
    lf::PassSet halves = lf::PassSet::halves(fixture("box_16spp_A.exr"), fixture("box_16spp_B.exr"));
    lf::PassSet whole(fixture("box_16spp.exr"));
    lf::PassSet ref(fixture("box_reference.exr"));
    lf::Filter f("auto");
    f.setPassSet(halves);
    f.commit();
    f.execute();
    EXPECT_NE(f.report().find("\"variance\":\"halves\""), std::string::npos) << f.report();
    const LFMetrics a = halves.compare(ref, 0, "noisy"), b = whole.compare(ref, 0, "combined");
    EXPECT_NEAR(a.relmse, b.relmse, 1e-3 * b.relmse);
    EXPECT_LT(halves.compare(ref, 0, "denoised").relmse, a.relmse / 2);

    EXPECT_EQ(lfReadPassSetHalves(fixture("box_16spp_A.exr").c_str(), "", 0), nullptr);
    expect_error("a half's path is empty");
    EXPECT_EQ(lfReadPassSetHalves(fixture("box_16spp_A.exr").c_str(), fixture("box_4spp.exr").c_str(), 0), nullptr);
    expect_error("halves of different sample counts");
}

TEST(Api, CancelFromTheProgressFunction) {
    lf::PassSet in(fixture("box_4spp.exr"));
    lf::Filter f("bilateral");
    f.setPassSet(in);
    f.setProgressMonitorFunction([](void*, double) { return 0; }, nullptr);
    f.commit();
    try {
        f.execute();
        FAIL() << "not cancelled";
    } catch (const lf::Exception& e) {
        EXPECT_EQ(e.code(), LF_ERROR_CANCELLED);
    }
    EXPECT_EQ(in.get("denoised"), 0);
}

TEST(Api, WriteReportsProgressAndCancelsCleanly) {
    const auto dir = scratch();
    lf::PassSet in(fixture("box_4spp.exr"));
    lf::Filter f("separable");
    f.setPassSet(in);
    f.commit();
    f.execute();
    std::vector<double> seen;
    in.setProgressMonitorFunction([](void* u, double x) { static_cast<std::vector<double>*>(u)->push_back(x); return 1; },
                                  &seen);
    in.set("threads", 1);
    const std::string out = (dir / "out.exr").string();
    in.write(out);
    ASSERT_FALSE(seen.empty());
    EXPECT_DOUBLE_EQ(seen.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
    // Cancelled: an error, and nothing at the output path (nor a temporary beside it).
    in.setProgressMonitorFunction([](void*, double) { return 0; }, nullptr);
    const std::string cancelled = (dir / "cancelled.exr").string();
    try {
        in.write(cancelled);
        FAIL() << "not cancelled";
    } catch (const lf::Exception& e) {
        EXPECT_EQ(e.code(), LF_ERROR_CANCELLED);
    }
    EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
    // Bad settings are errors that say what is allowed.
    lfSetPassSetString(in.handle(), "compression", "dwaa");
    expect_error("all lossless");
    lfSetPassSetInt(in.handle(), "zipLevel", 13);
    expect_error("outside 0-12");
    lfSetPassSetInt(in.handle(), "nosuch", 1);
    expect_error("known: threads, zipLevel");
    fs::remove_all(dir);
}
