// Test helper: one light term through run_filter, as a stack of one.
#pragma once

#include <string>
#include <vector>

#include "filters/run_filter.h"

namespace lf::test {

/// Every filter type's name, in the registry's order: what the tests run on each filter.
inline std::vector<const char*> every_filter() {
    std::vector<const char*> names;
    for (const FilterTypeSpec& t : kFilterTypes) names.push_back(t.name);
    return names;
}

/// The filtered illumination of one term; empty where auto left it as is. `note` receives
/// what was chosen and why.
inline Image filter_one(const FilterSettings& s, Pass light, const Image& illumination, const SharedGuides& guides,
                        std::string* note = nullptr, double noise = -1.0) {
    StackResult r = run_filter(s, {StackTerm{light, noise}}, illumination, guides);
    if (note) *note = r.notes[0];
    return r.filtered[0] ? std::move(r.out) : Image();
}

}  // namespace lf::test
