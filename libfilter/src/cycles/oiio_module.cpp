// Opening the OpenImageIO module (oiio_module.h).
#include "cycles/oiio_module.h"

#include "core/error.h"

#include <dlfcn.h>

#include <algorithm>
#include <mutex>

namespace lf {
namespace {

// The folder of the shared object this code is linked into: libfilter.so, or a test.
std::string own_folder() {
    Dl_info info{};
    if (!dladdr(reinterpret_cast<void*>(&own_folder), &info) || !info.dli_fname) return "";
    const std::string path = info.dli_fname;
    const size_t slash = path.rfind('/');
    return slash == std::string::npos ? "." : path.substr(0, slash);
}

// Beside libfilter first (an installed copy, the add-on's), then where this build put it,
// then where it installs.
std::vector<std::string> candidates() {
    std::vector<std::string> folders = {own_folder()};
#ifdef LIBFILTER_MODULE_BUILD_DIR
    folders.push_back(LIBFILTER_MODULE_BUILD_DIR);
#endif
#ifdef LIBFILTER_MODULE_INSTALL_DIR
    folders.push_back(LIBFILTER_MODULE_INSTALL_DIR);
#endif
    std::vector<std::string> out;
    for (const std::string& f : folders) {
        const std::string path = f + "/" + kOiioModuleFile;
        if (!f.empty() && std::find(out.begin(), out.end(), path) == out.end()) out.push_back(path);
    }
    return out;
}

struct Loaded {
    const OiioModule* module = nullptr;
    std::string error;  // why it could not be opened
};

Loaded load() {
    Loaded l;
    for (const std::string& path : candidates()) {
        void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
        if (!handle) {
            const char* e = dlerror();
            l.error += (l.error.empty() ? "" : "; ") + std::string(e ? e : path + ": cannot open");
            continue;
        }
        using Entry = const OiioModule* (*)();
        auto entry = reinterpret_cast<Entry>(dlsym(handle, kOiioModuleSymbol));
        if (entry && (l.module = entry())) return l;
        l.error += (l.error.empty() ? "" : "; ") + path + ": no " + kOiioModuleSymbol;
    }
    return l;
}

}  // namespace

const OiioModule& oiio_module(const std::string& why) {
    static std::once_flag once;
    static Loaded loaded;
    std::call_once(once, [] { loaded = load(); });
    if (!loaded.module)
        throw Error(Error::Kind::Io, why + " needs OpenImageIO, through " + kOiioModuleFile +
                                         ", which cannot be loaded: " + loaded.error);
    return *loaded.module;
}

}  // namespace lf
