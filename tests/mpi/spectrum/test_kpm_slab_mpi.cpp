// The stochastic density of states of a packing held in parts (stochastic_dos with a
// PackingSlab) against the whole packing's, on 1 and 2 ranks: the probes are keyed by disk
// and K is the same matrix, so the moments agree to rounding.
#include <gtest/gtest.h>

#include <cmath>

#include "jamvib/kpm.hpp"
#include "jamvib/parallel.hpp"
#include "support/packing_slabs.hpp"
#include "unit/spectrum/spectrum_fixtures.hpp"

using namespace jamvib;

// Moments are sums of 2N products of O(1) entries: rounding of a different summation order
// (the rows split otherwise, K's entries added in another order) is ~1e-13 of |μ_0| = 1;
// the tolerance 1e-10 leaves room for the Chebyshev recurrence's growth over 64 moments.
TEST(MpiKpmSlab, MomentsOfTheWholePacking) {
    const Packing& p = spectrum_test::jammed(300, 1e-3, 7);
    const PairLaw law{1.0, Sides::single, 1.0};
    for (StochasticDosMethod method : {StochasticDosMethod::kpm, StochasticDosMethod::slq}) {
        SCOPED_TRACE(to_string(method));
        KpmOptions o;
        o.method = method;
        o.moments = 64;
        o.probes = 4;
        const KpmMoments a = stochastic_dos(testing_slabs::scrambled_slab(p, true, true), law, o, "slab");
        const KpmMoments b = stochastic_dos(p, law, o);
        ASSERT_EQ(a.moments.size(), b.moments.size());
        EXPECT_EQ(a.dimension, b.dimension);
        EXPECT_DOUBLE_EQ(a.k_bound, b.k_bound);
        for (std::size_t n = 0; n < a.moments.size(); ++n) EXPECT_NEAR(a.moments[n], b.moments[n], 1e-10) << n;
    }
}
