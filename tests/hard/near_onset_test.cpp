// Packings at Δφ = 1e-8 (issue 5, hard case 1) and the extended-precision path (item 3).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "hard_common.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/io.hpp"
#include "jamvib/precision.hpp"

namespace {

using jamvib::PairLaw;
using jamvib::Sides;

constexpr double kDeltaPhi = 1e-8;

class NearOnset : public ::testing::TestWithParam<double> {};

TEST_P(NearOnset, ForceBalanceAtTheRoundingFloorAndExactlyTwoZeroModes) {
    const double alpha = GetParam();
    const PairLaw law{alpha, Sides::single};
    const jamvib::Packing p = hard::jammed(32, kDeltaPhi, alpha, 1);
    ASSERT_EQ(p.size(), 32u);
    EXPECT_NEAR(p.parameters.delta_phi / kDeltaPhi, 1.0, 2e-3);  // protocol tolerance 1e-3, with margin
    const jamvib::PackingSummary s = jamvib::summarize(p, law);
    // Bound 1e-14/Δφ: a coordinate rounded to double is off by ≤ ulp(L)/2 ≈ 4.4e-16 (L ≈ 5.5
    // for N = 32), which changes an overlap δ ~ Δφ by that much, i.e. a contact force by a
    // relative ulp(L)/Δφ ≈ 1e-7 here; a disk sums ~4 such errors. 1e-14/Δφ = 1e-6 is this
    // rounding floor with a factor ~10 margin: balance in double cannot be asked for better.
    EXPECT_LE(s.max_force_residual, 1e-14 / kDeltaPhi) << "alpha " << alpha;
    // A rigid network needs at least 2N′ − 1 contacts between non-rattlers (periodic 2D).
    EXPECT_GE(s.n_contacts, s.isostatic_contacts);
    hard::expect_stable_spectrum(hard::dense_all(p, law), "alpha " + std::to_string(alpha));
    // The shift-invert route agrees on the lowest modes (independent solver), to 1e-8
    // relative: its tolerance is 1e-12 on residuals, and k_1/k_max ~ 1e-4 near onset.
    jamvib::SpectrumRequest lowest;
    lowest.which = jamvib::SpectrumRequest::Which::lowest;
    lowest.count = 4;
    lowest.solver = jamvib::SolverKind::shift_invert;
    lowest.distributed = false;
    const jamvib::Spectrum si = jamvib::compute_spectrum(p, law, lowest);
    const jamvib::Spectrum dense = hard::dense_all(p, law);
    ASSERT_EQ(si.size(), 4u);
    for (std::size_t k = 0; k < 4; ++k)
        EXPECT_NEAR(si.eigenvalues[k], dense.eigenvalues[k], 1e-8 * dense.eigenvalues[k] + 1e-12 * dense.k_max);
}

TEST_P(NearOnset, ExtendedPrecisionReaches1e12AndSurvivesTheFile) {
    const double alpha = GetParam();
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        const PairLaw law{alpha, sides};
        jamvib::Packing p = hard::jammed(32, kDeltaPhi, alpha, 1);
        const jamvib::ExtendedResidual before = jamvib::extended_residual(p, law);
        // Independent route for the residual: in double it must agree with summarize() to
        // the rounding floor (both measure the same state; they differ only by rounding).
        const jamvib::PackingSummary s = jamvib::summarize(p, law);
        EXPECT_NEAR(before.mean_contact_force, s.mean_contact_force, 1e-6 * s.mean_contact_force);
        EXPECT_LE(before.relative, 1e-14 / kDeltaPhi);
        const jamvib::ExtendedReport rep = jamvib::refine_extended(p, law);
        const jamvib::ExtendedResidual after = jamvib::extended_residual(p, law);
        // Target of the issue: max|ΣF|/⟨F⟩ ≤ 1e-12 at Δφ = 1e-8, measured in double-double.
        EXPECT_LE(after.relative, 1e-12) << "alpha " << alpha << " sides " << jamvib::to_string(sides) << " iterations "
                                         << rep.iterations;
        EXPECT_NEAR(after.relative, rep.final_relative, 1e-3 * rep.final_relative + 1e-30);
        // Iterative refinement gains ~the Hessian's relative accuracy per step: ≤ 6 steps.
        EXPECT_LE(rep.iterations, 6u);
        // The correction is of the size of the rounding (a few ulp(L)), not a new state.
        EXPECT_LT(rep.max_displacement, 1e-12);
        ASSERT_EQ(p.position_low.size(), p.position.size());
        // The low parts are stored in the packing file and give back the same residual.
        const std::string path = ::testing::TempDir() + "/hard_extended_" + std::to_string(int(alpha * 10)) + ".h5";
        jamvib::write_packing(path, p);
        const jamvib::Packing q = jamvib::read_packing(path);
        std::remove(path.c_str());
        ASSERT_EQ(q.position_low, p.position_low);
        EXPECT_LE(jamvib::extended_residual(q, law).relative, 1e-12);
        // Dropping the low parts brings the rounding floor back (the extra digits matter).
        jamvib::Packing rounded = p;
        rounded.position_low.clear();
        EXPECT_GT(jamvib::extended_residual(rounded, law).relative, 1e3 * after.relative);
    }
}

INSTANTIATE_TEST_SUITE_P(Laws, NearOnset, ::testing::Values(1.0, 1.5),
                         [](const auto& info) { return info.param == 1.0 ? "linear" : "hertz"; });

}  // namespace
