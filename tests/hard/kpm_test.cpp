// The kernel polynomial D(ω) in the hard regime (issue 27): at Δφ = 1e-8 the softest modes
// lie at k_1/k_max ~ 1e-6 and the packing holds rattlers, whose rows are removed. The
// density must stay finite and normalized and agree with the dense spectrum of the same
// packing as well as at ordinary Δφ (the W1 bound of test_kpm, same reasoning).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "hard_common.hpp"
#include "jamvib/kpm.hpp"
#include "support/dos_distance.hpp"

namespace {

class KpmNearOnset : public ::testing::TestWithParam<double> {};

TEST_P(KpmNearOnset, FiniteNormalizedAndCloseToTheDenseSpectrum) {
    const double alpha = GetParam();
    const jamvib::PairLaw law{alpha, jamvib::Sides::single};
    const jamvib::Packing p = hard::jammed(128, 1e-8, alpha, 1);
    const jamvib::Spectrum dense = hard::dense_all(p, law);
    jamvib::KpmOptions o;
    // 64 probes: the probes' noise on the cumulative is ~1/√(probes · D′), 0.016 for 16
    // probes at D′ ≈ 240 (N = 128), above the bound below; 64 probes bring it to 0.008.
    o.moments = 512;
    o.probes = 64;
    const jamvib::KpmMoments k = jamvib::kpm_moments(p, law, o);
    // Rattlers' rows and the two translations are out of the count, as in the dense route.
    EXPECT_EQ(k.dimension, dense.frequencies.size() + dense.n_zero_unexpected) << "alpha " << alpha;
    for (double mu : k.moments) ASSERT_TRUE(std::isfinite(mu)) << "alpha " << alpha;
    const double hi = jamvib::kpm_omega_limit({&k});
    const jamvib::KpmDensity d = jamvib::kpm_density({&k}, jamvib_test::edges_to(hi, 400));
    // ∫ D dω over the expansion's range is μ_0 = 1: the bins are integrated exactly, so only
    // rounding of the 512-term sums remains (1e-12).
    double integral = 0;
    for (std::size_t b = 0; b + 1 < d.edges.size(); ++b) {
        ASSERT_TRUE(std::isfinite(d.density[b])) << "bin " << b;
        integral += d.density[b] * (d.edges[b + 1] - d.edges[b]);
    }
    const double w1 = jamvib_test::wasserstein_relative(d, dense.frequencies);
    EXPECT_NEAR(integral, 1.0, 1e-12) << "alpha " << alpha;
    EXPECT_LT(w1, 0.01) << "alpha " << alpha;
    EXPECT_TRUE(std::isfinite(d.zero_weight) && d.zero_weight >= 0 && d.zero_weight < 1) << d.zero_weight;
}

INSTANTIATE_TEST_SUITE_P(Laws, KpmNearOnset, ::testing::Values(1.0, 1.5));

}  // namespace
