#include "pipeline/temporal_window.h"

#include <cmath>

#include "core/parallel.h"

namespace lf {

WindowMean window_mean(const Image& here, const std::vector<const Reprojected*>& neighbours) {
    WindowMean out;
    out.planes = here;
    out.samples.assign(here.pixels(), 1);
    parallel_chunks(here.pixels(), size_t(here.width), [&](size_t b, size_t e) {
        for (size_t i = b; i < e; ++i) {
            for (const Reprojected* n : neighbours) {
                if (!n->valid[i]) continue;
                bool finite = true;
                for (int c = 0; c < here.channels; ++c) finite = finite && std::isfinite(n->planes.plane(c)[i]);
                if (!finite) continue;
                for (int c = 0; c < here.channels; ++c) out.planes.plane(c)[i] += n->planes.plane(c)[i];
                ++out.samples[i];
            }
            if (out.samples[i] > 1)
                for (int c = 0; c < here.channels; ++c) out.planes.plane(c)[i] /= float(out.samples[i]);
        }
    });
    return out;
}

}  // namespace lf
