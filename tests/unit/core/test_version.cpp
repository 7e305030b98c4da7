#include <gtest/gtest.h>

#include "jamvib/jamvib.hpp"
#include "jamvib/version_config.hpp"

TEST(Version, MatchesHeaders) { EXPECT_EQ(jamvib::version(), JAMVIB_VERSION_STRING); }
