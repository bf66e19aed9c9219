// The C API's listing of filter types and parameters (lfGetFilterParamInfo), and how a
// filter handle takes its defaults and types from it.
#include <gtest/gtest.h>

#include <libfilter/filter.h>

#include <string>

namespace {

LFParamInfo info_of(const char* type, const std::string& name) {
    for (int i = 0; i < lfGetFilterParamCount(type); ++i) {
        LFParamInfo p;
        lfGetFilterParamInfo(type, i, &p);
        if (name == p.name) return p;
    }
    return LFParamInfo{};
}

}  // namespace

TEST(ParameterApi, ListsTypesAndTheirParameters) {
    ASSERT_EQ(lfGetFilterTypeCount(), 6);
    EXPECT_STREQ(lfGetFilterTypeName(0), "auto");
    EXPECT_STREQ(lfGetFilterTypeName(5), "regression");
    EXPECT_EQ(lfGetFilterTypeName(6), nullptr);
    EXPECT_NE(std::string(lfGetFilterTypeDoc(3)).find("Dammertz"), std::string::npos);
    const LFParamInfo radius = info_of("bilateral", "radius");
    ASSERT_NE(radius.name, nullptr);
    EXPECT_EQ(radius.type, LF_PARAM_INT);
    EXPECT_EQ(radius.minValue, 0);
    EXPECT_EQ(radius.maxValue, 64);
    EXPECT_EQ(info_of("atrous", "radius").name, nullptr);  // atrous takes no radius
    EXPECT_EQ(info_of("regression", "radius").minValue, 1);  // its own spec: the widest window
    EXPECT_EQ(info_of("regression", "sigma_depth").name, nullptr);
    EXPECT_EQ(info_of("atrous", "sigma_depth").defaultValue, 1.0);
    EXPECT_EQ(info_of("bilateral", "sigma_depth").defaultValue, 0.05);
    const LFParamInfo albedo = info_of("auto", "sigma_albedo");
    EXPECT_EQ(albedo.hasSpecialValue, 1);
    EXPECT_EQ(albedo.specialValue, -1.0);
    EXPECT_EQ(info_of("auto", "threads").affectsResult, 0);
    EXPECT_EQ(info_of("auto", "strength").affectsResult, 1);
    EXPECT_EQ(lfGetFilterParamCount("nope"), 0);
    EXPECT_EQ(lfGetError(nullptr), LF_ERROR_INVALID_ARGUMENT);
    LFParamInfo p;
    lfGetFilterParamInfo("auto", 999, &p);
    EXPECT_EQ(lfGetError(nullptr), LF_ERROR_INVALID_ARGUMENT);
}

TEST(ParameterApi, EveryListedParameterHasItsDefaultAndType) {
    for (int t = 0; t < lfGetFilterTypeCount(); ++t) {
        const char* type = lfGetFilterTypeName(t);
        LFFilter f = lfNewFilter(type);
        for (int i = 0; i < lfGetFilterParamCount(type); ++i) {
            LFParamInfo p;
            lfGetFilterParamInfo(type, i, &p);
            if (p.type == LF_PARAM_INT) {
                EXPECT_EQ(lfGetFilterInt(f, p.name), int(p.defaultValue)) << type << " " << p.name;
            } else if (p.type == LF_PARAM_FLOAT) {
                EXPECT_EQ(lfGetFilterFloat(f, p.name), float(p.defaultValue)) << type << " " << p.name;
            } else {
                EXPECT_STREQ(lfGetFilterString(f, p.name), "");
            }
            EXPECT_EQ(lfGetError(nullptr), LF_ERROR_NONE) << type << " " << p.name;
            lfSetFilterString(f, p.name, "x");  // the wrong type is refused, naming the right one
            if (p.type != LF_PARAM_STRING) {
                EXPECT_EQ(lfGetError(nullptr), LF_ERROR_INVALID_ARGUMENT) << p.name;
            }
        }
        lfReleaseFilter(f);
    }
}

TEST(ParameterApi, VersionIsTheProjects) {
    EXPECT_STREQ(lfGetVersionString(), LF_VERSION_STRING);
    EXPECT_EQ(std::string(LF_VERSION_STRING),
              std::to_string(LF_VERSION_MAJOR) + "." + std::to_string(LF_VERSION_MINOR) + "." + std::to_string(LF_VERSION_PATCH));
}
