// The search over roundings at the floor (lib/minimize/rounding_search.cpp): it never raises
// the largest net force, it agrees with summarize()'s own pair loop, it moves positions by a
// few ulp and opens or closes no contact, and on packings that Newton left at the floor it
// finds lower roundings.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "jamvib/analysis.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"
#include "minimize/rounding_search.hpp"

using namespace jamvib;

namespace {

// A packing at the floor as Newton leaves it: the protocol with the search switched off in
// its final polish.
Packing at_floor(double alpha, std::uint64_t seed) {
    JammingOptions o;
    o.n = 128;
    o.delta_phi = 1e-3;
    o.alpha = alpha;
    o.seed = seed;
    o.minimize.rounding_search_moves = 0;
    return make_jammed_packing(o);
}

}  // namespace

TEST(RoundingSearch, LowersTheLargestNetForceByUlpMovesOnly) {
    double ratio_sum = 0.0;
    int count = 0;
    for (double alpha : {1.0, 1.5}) {
        for (std::uint64_t seed : {1, 2, 3}) {
            Packing p = at_floor(alpha, seed);
            const PairLaw law{alpha, Sides::single, 1.0};
            const Packing start = p;
            const PackingSummary before = summarize(p, law);
            const detail::RoundingSearchResult r = detail::search_rounding(p, law, 20000);
            const PackingSummary after = summarize(p, law);
            // The search's running sums against summarize()'s fresh pair loop: the same pair
            // forces summed in another order, so they differ by rounding of sums of F_ij
            // (~1e-16 ⟨F⟩ each), far below the net forces at the floor (~1e-13 ⟨F⟩): 1 %.
            EXPECT_NEAR(r.max_force_before, before.max_force, 1e-2 * before.max_force) << alpha << " " << seed;
            EXPECT_NEAR(r.max_force_after, after.max_force, 1e-2 * after.max_force) << alpha << " " << seed;
            EXPECT_LE(r.max_force_after, r.max_force_before);
            EXPECT_LE(after.max_force, before.max_force * (1 + 1e-2));
            // One ulp (of a coordinate in [0, L): at most ulp(L)) per accepted move.
            const double l = std::max(p.box.edges[0], p.box.edges[1]);
            const double ulp = std::nextafter(l, 2 * l) - l;
            double moved = 0.0;
            for (std::size_t k = 0; k < p.position.size(); ++k)
                moved = std::max(moved, std::abs(p.position[k] - start.position[k]));
            EXPECT_LE(moved, double(r.moves) * ulp) << alpha << " " << seed;
            EXPECT_EQ(find_contacts(p), find_contacts(start)) << "a one-ulp move opened or closed a contact";
            ratio_sum += after.max_force / before.max_force;
            ++count;
        }
    }
    // Measured on these six packings: the search lowers the largest net force to 0.55–0.91 of
    // Newton's rounding (3 to 120 moves), mean 0.70; a search that accepted nothing would
    // leave the mean at 1.
    EXPECT_LT(ratio_sum / count, 0.9);
}

TEST(RoundingSearch, EmptyAndZeroMovesLeaveThePackingAlone) {
    Packing p = at_floor(1.0, 1);
    const Packing start = p;
    const detail::RoundingSearchResult r = detail::search_rounding(p, PairLaw{}, 0);
    EXPECT_EQ(r.moves, 0u);
    EXPECT_EQ(p.position, start.position);
    Packing empty;
    EXPECT_EQ(detail::search_rounding(empty, PairLaw{}, 100).moves, 0u);
}
