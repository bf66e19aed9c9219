// auto's choice per light term (filters/auto.h).
#include <gtest/gtest.h>

#include "filters/auto.h"

using namespace lf;

TEST(Auto, DirectLightGetsOneLevelLessAtTheSameNoise) {
    for (double noise : {0.05, 0.2, 0.4}) {  // below the clamp at 5 levels
        const AutoChoice direct = choose_auto(Pass::DiffDir, noise), indirect = choose_auto(Pass::DiffInd, noise);
        ASSERT_TRUE(direct.filter && indirect.filter) << noise;
        EXPECT_EQ(direct.levels, indirect.levels - 1) << noise;
    }
    for (double noise : {0.1, 0.4}) {  // a volume, which the guides do not see: one level less again
        EXPECT_EQ(choose_auto(Pass::VolumeInd, noise).levels, choose_auto(Pass::DiffInd, noise).levels - 1) << noise;
        EXPECT_EQ(choose_auto(Pass::VolumeDir, noise).levels, choose_auto(Pass::DiffInd, noise).levels - 2) << noise;
    }
    EXPECT_LT(choose_auto(Pass::DiffInd, 0.05).levels, choose_auto(Pass::DiffInd, 0.4).levels);  // grows with the noise
    EXPECT_FALSE(choose_auto(Pass::DiffInd, 0.5 * kNoiseFreeLevel).filter);
    EXPECT_FALSE(choose_auto(Pass::DiffInd, 0.1, 0.1f).filter);  // strength scales the noise
}
