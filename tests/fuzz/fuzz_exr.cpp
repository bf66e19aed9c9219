// libFuzzer target: the EXR and pass loader, and everything a file reaches through the C API
// (layers, plan, a filter, the writer). Inputs are whole files.
#include <libfilter/filter.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    static const std::string dir = [] {
        const char* tmp = std::getenv("TMPDIR");
        return std::string(tmp ? tmp : "/tmp");
    }();
    const std::string in = dir + "/lf_fuzz_" + std::to_string(getpid()) + ".exr";
    const std::string out = dir + "/lf_fuzz_" + std::to_string(getpid()) + ".out.exr";
    if (FILE* f = std::fopen(in.c_str(), "wb")) {
        std::fwrite(data, 1, size, f);
        std::fclose(f);
    } else {
        return 0;
    }
    LFPassSet ps = lfReadPassSet(in.c_str(), 1 << 16);  // small images only: fuzz logic, not RAM
    if (ps) {
        const int layers = lfGetPassSetInt(ps, "layerCount");
        for (int i = 0; i < layers; ++i) (void)lfGetPassSetLayerName(ps, i);
        (void)lfGetPassSetAttribute(ps, "cycles.ViewLayer.samples");
        LFFilter f = lfNewFilter(size % 2 ? "auto" : "separable");
        lfSetFilterPassSet(f, ps);
        lfSetFilterInt(f, "threads", 1);
        lfCommitFilter(f);
        lfExecuteFilter(f);
        lfWritePassSet(ps, out.c_str());
        lfReleaseFilter(f);
        lfReleasePassSet(ps);
        std::remove(out.c_str());
    }
    lfGetError(nullptr);
    std::remove(in.c_str());
    return 0;
}
