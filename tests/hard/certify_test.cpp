// Certified spectra near onset (issue 28 part 3): at Δφ = 1e-8 the softest mode is a real
// mode far below the bulk, and neither the zero threshold nor the shift may take it for one
// of the translations.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "hard_common.hpp"

namespace {

using jamvib::PairLaw;
using jamvib::Sides;
using jamvib::SolverKind;
using jamvib::Spectrum;
using jamvib::SpectrumRequest;

constexpr double kDeltaPhi = 1e-8;
constexpr std::size_t kDisks = 512;

SpectrumRequest lowest(std::size_t count, std::size_t block) {
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = count;
    r.solver = SolverKind::shift_invert;
    r.tuning.block = block;
    r.distributed = false;
    return r;
}

class NearOnsetCertified : public ::testing::TestWithParam<double> {};

// ω₁ from --lowest (both shift-invert routes) equals the dense route's, the mode is not
// counted as zero, the inertia count certifies it, and a slicing range from ω = 0 counts
// exactly the two translations below the zero threshold (the MUMPS inertias at ±threshold:
// the threshold is above their rounding and below the soft mode).
TEST_P(NearOnsetCertified, SoftestModeMatchesDenseAndIsNotAZeroMode) {
    const double alpha = GetParam();
    const PairLaw law{alpha, Sides::single};
    const jamvib::Packing p = hard::jammed(kDisks, kDeltaPhi, alpha, 1);
    ASSERT_EQ(p.size(), kDisks);
    const Spectrum dense = hard::dense_all(p, law);
    hard::expect_stable_spectrum(dense, "dense");
    const double k1 = dense.eigenvalues[0];
    std::printf("alpha %g: k_1/k_max = %.3e, zero threshold/k_max = %.3e\n", alpha, k1 / dense.k_max,
                dense.zero_threshold / dense.k_max);
    // The softest mode is far below the bulk yet far above the threshold.
    EXPECT_GT(k1, 100.0 * dense.zero_threshold);
    for (const std::size_t block : {std::size_t(8), std::size_t(0)}) {
        const Spectrum s = jamvib::compute_spectrum(p, law, lowest(6, block));
        const std::string what = "block " + std::to_string(block);
        ASSERT_EQ(s.size(), 6u) << what;
        EXPECT_EQ(s.n_zero_unexpected, 0u) << what;
        EXPECT_EQ(s.n_negative, 0u) << what;
        EXPECT_GT(s.eigenvalues[0], s.zero_threshold) << what;
        EXPECT_TRUE(s.certified) << what;
        EXPECT_EQ(s.inertia_below, 8) << what;  // six modes and the two translations
        // Each eigenvalue lies within its residual of a true one (symmetric K), and the
        // lowest are simple here: the two routes agree to the sum of their residual bounds.
        for (std::size_t k = 0; k < 6; ++k)
            EXPECT_NEAR(s.eigenvalues[k], dense.eigenvalues[k], s.residual_bound + dense.residual_bound)
                << what << " mode " << k + 1;
        EXPECT_NEAR(s.frequencies[0], dense.frequencies[0],
                    (s.residual_bound + dense.residual_bound) / (2.0 * dense.frequencies[0]))
            << what;
    }
    SpectrumRequest range;
    range.which = SpectrumRequest::Which::range;
    range.solver = SolverKind::slicing;
    range.distributed = false;
    range.omega_min = 0.0;
    range.omega_max = 0.5 * (dense.frequencies[9] + dense.frequencies[10]);
    const Spectrum sl = jamvib::slepc_spectrum(p, law, range, SolverKind::slicing);
    EXPECT_EQ(sl.n_zero_unexpected, 0u);
    EXPECT_EQ(sl.n_negative, 0u);
    EXPECT_TRUE(sl.certified);
    ASSERT_EQ(sl.size(), 10u);
    for (std::size_t k = 0; k < 10; ++k)
        EXPECT_NEAR(sl.eigenvalues[k], dense.eigenvalues[k], sl.residual_bound + dense.residual_bound) << k + 1;
}

INSTANTIATE_TEST_SUITE_P(Laws, NearOnsetCertified, ::testing::Values(1.0, 1.5),
                         [](const auto& info) { return info.param == 1.0 ? "linear" : "hertz"; });

}  // namespace
