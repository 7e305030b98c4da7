// petsc_options_unused_on_every_rank(): an option counts as used if any rank read it, and
// every rank gets the same list (the CLI refuses a run on it, on every rank or on none).
// The expected lists are known by construction: which rank reads which option.
#include <gtest/gtest.h>
#include <petscsys.h>

#include <algorithm>
#include <string>
#include <vector>

#include "jamvib/parallel.hpp"

using namespace jamvib;

namespace {

// The options of \p all whose names start with the test's own prefix (other tests of the
// executable may leave options of their own), in order.
std::vector<std::string> ours(const std::vector<std::string>& all) {
    std::vector<std::string> out;
    for (const std::string& o : all)
        if (o.rfind("-jamvibtest_", 0) == 0) out.push_back(o);
    std::sort(out.begin(), out.end());
    return out;
}

void read_option(const char* name) {
    PetscInt value = 0;
    PetscBool set = PETSC_FALSE;
    ASSERT_EQ(PetscOptionsGetInt(nullptr, nullptr, name, &value, &set), 0);
    ASSERT_TRUE(set);
}

}  // namespace

TEST(UnusedOptions, ReadOnAnyRankCountsAsUsed) {
    const int rank = world_rank(), size = world_size();
    for (const char* name : {"-jamvibtest_everywhere", "-jamvibtest_last_rank", "-jamvibtest_never"})
        ASSERT_EQ(PetscOptionsSetValue(nullptr, name, "1"), 0);
    read_option("-jamvibtest_everywhere");
    if (rank == size - 1) read_option("-jamvibtest_last_rank");

    // This rank's own view: the option another rank read is unused here.
    const std::vector<std::string> local = ours(unused_petsc_options());
    if (rank == size - 1) {
        EXPECT_EQ(local, std::vector<std::string>{"-jamvibtest_never"});
    } else {
        EXPECT_EQ(local, (std::vector<std::string>{"-jamvibtest_last_rank", "-jamvibtest_never"}));
    }
    // Every rank's view, the same on each.
    EXPECT_EQ(ours(petsc_options_unused_on_every_rank()), std::vector<std::string>{"-jamvibtest_never"});

    for (const char* name : {"-jamvibtest_everywhere", "-jamvibtest_last_rank", "-jamvibtest_never"})
        PetscOptionsClearValue(nullptr, name);
}

TEST(UnusedOptions, NoneLeftGivesAnEmptyListOnEveryRank) {
    ASSERT_EQ(PetscOptionsSetValue(nullptr, "-jamvibtest_read", "1"), 0);
    read_option("-jamvibtest_read");
    EXPECT_TRUE(ours(petsc_options_unused_on_every_rank()).empty());
    PetscOptionsClearValue(nullptr, "-jamvibtest_read");
}
