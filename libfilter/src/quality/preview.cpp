#include "core/error.h"
#include "quality/preview.h"
#include "cycles/oiio_module.h"

#include <OpenColorIO/OpenColorIO.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sys/stat.h>
#include <vector>

#include "cycles/exr_io.h"

namespace OCIO = OCIO_NAMESPACE;

namespace lf {

std::string default_ocio_config() {
    struct stat st {};
    if (const char* e = std::getenv("LIBFILTER_OCIO"); e && *e) return e;
    const char* blender = "/usr/share/blender/datafiles/colormanagement/config.ocio";
    if (stat(blender, &st) == 0) return blender;
    if (const char* e = std::getenv("OCIO"); e && *e) return e;
    return "";
}

void write_preview(const std::string& png_path, const Image& rgb, const std::string& view,
                   const std::string& config_path) {
    const std::string cfg_path = config_path.empty() ? default_ocio_config() : config_path;
    if (cfg_path.empty())
        throw Error(Error::Kind::Io, png_path + ": no OpenColorIO config for the preview (install "
                                                "blender-data, or set LIBFILTER_OCIO)");
    Image im(rgb.width, rgb.height, 3);
    for (int c = 0; c < 3; ++c)
        for (size_t i = 0; i < im.pixels(); ++i) {
            const float v = rgb.plane(c)[i];
            im.plane(c)[i] = std::isfinite(v) ? v : 0.0f;
        }
    try {
        OCIO::ConstConfigRcPtr config = OCIO::Config::CreateFromFile(cfg_path.c_str());
        const char* display = config->getDefaultDisplay();
        bool known = false;
        std::string views;
        for (int i = 0; i < config->getNumViews(display); ++i) {
            const std::string v = config->getView(display, i);
            known |= v == view;
            views += (views.empty() ? "" : ", ") + v;
        }
        if (!known)
            throw Error(Error::Kind::InvalidArgument,
                        "unknown view '" + view + "' (" + cfg_path + " has: " + views + ")");
        auto t = OCIO::DisplayViewTransform::Create();
        t->setSrc(OCIO::ROLE_SCENE_LINEAR);
        t->setDisplay(display);
        t->setView(view.c_str());
        auto cpu = config->getProcessor(t)->getDefaultCPUProcessor();
        OCIO::PlanarImageDesc desc(im.plane(0), im.plane(1), im.plane(2), nullptr, im.width,
                                   im.height);
        cpu->apply(desc);
    } catch (const OCIO::Exception& e) {
        throw Error(Error::Kind::Io, cfg_path + ": OpenColorIO: " + e.what());
    }
    std::vector<unsigned char> px(im.pixels() * 3);
    for (size_t i = 0; i < im.pixels(); ++i)
        for (int c = 0; c < 3; ++c) {
            const float v = std::min(1.0f, std::max(0.0f, im.plane(c)[i]));
            px[i * 3 + c] = (unsigned char)std::lround(v * 255.0f);
        }
    const std::string tmp = temp_path_for(png_path);
    std::string why;
    if (!oiio_module("writing the PNG preview " + png_path).write_png(tmp, im.width, im.height, px.data(), why)) {
        std::remove(tmp.c_str());
        throw Error(Error::Kind::Io, png_path + ": cannot write PNG (" + why + ")");
    }
    commit_file(tmp, png_path);
}

}  // namespace lf
