// Certified spectra (issue 28 part 3): the inertia count after a lowest-K solve, enforced
// residuals, the rounding-derived zero threshold and the 32-bit index guards.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <utility>

#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"
#include "linalg/index_range.hpp"
#include "spectrum/thresholds.hpp"
#include "spectrum_fixtures.hpp"

namespace {

using namespace jamvib;

SpectrumRequest lowest(std::size_t count, std::size_t block) {
    SpectrumRequest r;
    r.solver = SolverKind::shift_invert;
    r.which = SpectrumRequest::Which::lowest;
    r.count = count;
    r.tuning.block = block;
    r.distributed = false;
    return r;
}

// The triangular crystal's lowest levels are degenerate (multiplicity 6 and more): a --lowest K
// that cuts a level makes the count above the K-th eigenvalue larger than K, which must be
// resolved by solving for every counted mode, and the count itself is checked against the
// analytic spectrum (an independent count: how many exact eigenvalues lie below the shift).
// Eigenvalues to 1e-9 k_max as in KnownSpectra.TriangularCrystalSlepc (tolerance 1e-12 of the
// inverted problem).
TEST(Certify, LowestKCountedAgainstTheAnalyticSpectrumOnBothShiftInvertRoutes) {
    const Packing p = spectrum_test::triangular_crystal(12, 10, 0.99);
    const PairLaw law{1.5, Sides::single, 1.0};
    const auto expect = spectrum_test::triangular_crystal_spectrum(12, 10, 0.99, law, true);
    // K ends inside a degenerate level: expect[K − 1] == expect[K] to rounding.
    std::size_t cut = 0;
    for (std::size_t k = 4; k + 1 < 40 && cut == 0; ++k)
        if (std::abs(expect[k] - expect[k - 1]) < 1e-9 * expect.back()) cut = k;  // modes 1..k end inside a level
    ASSERT_GT(cut, 0u) << "the crystal has no degenerate level among its lowest 40 modes";
    for (const std::size_t block : {std::size_t(8), std::size_t(0)}) {
        const Spectrum s = compute_spectrum(p, law, lowest(cut, block));
        ASSERT_EQ(s.size(), cut);
        EXPECT_TRUE(s.certified) << "block " << block;
        ASSERT_GE(s.inertia_below, 0);
        const auto analytic_below =
            std::int64_t(std::count_if(expect.begin(), expect.end(), [&](double k) { return k < s.inertia_shift; }));
        EXPECT_EQ(s.inertia_below - std::int64_t(s.n_zero_removed), analytic_below) << "block " << block;
        EXPECT_GT(analytic_below, std::int64_t(cut)) << "the shift must lie above the cut level's partners";
        for (std::size_t k = 0; k < cut; ++k) EXPECT_NEAR(s.eigenvalues[k], expect[k], 1e-9 * s.k_max) << k;
        for (double r : s.residuals) EXPECT_LE(r, s.residual_bound);
    }
    // A K that ends below a gap: counted once, exactly K below the shift.
    std::size_t gap = 0;
    for (std::size_t k = 4; k + 1 < 40 && gap == 0; ++k)
        if (expect[k] - expect[k - 1] > 1e-3 * expect[k]) gap = k;
    ASSERT_GT(gap, 0u);
    const Spectrum g = compute_spectrum(p, law, lowest(gap, 8));
    EXPECT_TRUE(g.certified);
    EXPECT_EQ(g.inertia_below, std::int64_t(gap + 2));
    EXPECT_GT(g.inertia_shift, g.eigenvalues.back());
    EXPECT_LT(g.inertia_shift, expect[gap]);
}

// --no-certify (SpectrumRequest::certify = false) runs no count and says so; the modes are
// the certified run's (same route, same shift).
TEST(Certify, SkippedOnRequestAndReportedAsUncertified) {
    const Packing p = spectrum_test::jammed(300, 1e-3, 2);
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r = lowest(12, 8);
    const Spectrum on = compute_spectrum(p, law, r);
    r.certify = false;
    const Spectrum off = compute_spectrum(p, law, r);
    EXPECT_TRUE(on.certified);
    EXPECT_EQ(on.inertia_below, 14);
    EXPECT_FALSE(off.certified);
    EXPECT_EQ(off.inertia_below, -1);
    ASSERT_EQ(off.size(), on.size());
    for (std::size_t k = 0; k < on.size(); ++k) EXPECT_NEAR(off.eigenvalues[k], on.eigenvalues[k], 1e-9 * on.k_max);
    // The dense route computes everything, the slicing route matches every slice's count.
    const Spectrum d = compute_spectrum(p, law, [] {
        SpectrumRequest q;
        q.solver = SolverKind::dense;
        return q;
    }());
    EXPECT_TRUE(d.certified);
}

// The residual bound is enforced, not reported: a pair above it is a numerical error that
// names the pair, its residual and the bound (a spectrum built by hand, since the solvers
// meet the bound).
TEST(Certify, ResidualAboveTheBoundIsAnError) {
    const double nan = std::numeric_limits<double>::quiet_NaN();  // a direct solve: no shift term
    Spectrum s;
    s.k_max = 10.0;
    s.n_dof = 400;
    s.eigenvalues = {0.1, 0.2};
    s.residuals = {1e-13, 1e-9};
    // Bound 10 k_max max(1e-12, ε √400 = 4.4e-15) = 1e-10: the first passes, the second not.
    try {
        detail::enforce_residual_bound(s, 1e-12, nan);
        ADD_FAILURE() << "a residual of 1e-9 passed the bound " << s.residual_bound;
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::numerical);
        EXPECT_NE(std::string(e.what()).find("pair 2 of the 2"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("1e-09"), std::string::npos) << e.what();
    }
    EXPECT_NEAR(s.residual_bound, 1e-10, 1e-24);
    s.residuals[1] = 0.9e-10;
    EXPECT_NO_THROW(detail::enforce_residual_bound(s, 1e-12, nan));
    s.residuals[1] = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(detail::enforce_residual_bound(s, 1e-12, nan), Error);
    // The rounding floor: a tolerance below ε √rows does not make the bound unreachable.
    s.residuals = {0.0, 0.0};
    detail::enforce_residual_bound(s, 1e-20, nan);
    EXPECT_NEAR(s.residual_bound, 100.0 * std::numeric_limits<double>::epsilon() * 20.0, 1e-25);
    // Shift-invert at σ = −1e-9 next to an undeflated zero mode (k_low = 0): the inverted
    // operator's rounding, 10 ε k_max (k − σ)/(k_low − σ), widens the bound of the higher pair.
    s.eigenvalues = {0.0, 0.2};
    s.residuals = {0.0, 1e-9};
    EXPECT_NO_THROW(detail::enforce_residual_bound(s, 1e-12, -1e-9));
    EXPECT_NEAR(s.residual_bound, 1e-10 + 10 * std::numeric_limits<double>::epsilon() * 10 * (0.2 + 1e-9) / 1e-9,
                1e-18);
}

// The zero threshold follows K's rounding: ε √nnz k_max with margin 64, growing as √N, and
// below 1e-10 k_max up to nnz ≈ 5e7 (N ≈ 1.6e6).
TEST(Certify, ZeroThresholdAndShiftScaleWithTheMatrix) {
    const double eps = std::numeric_limits<double>::epsilon();
    EXPECT_NEAR(detail::zero_threshold(2.0, 10000), 2.0 * 64 * eps * 100, 1e-25);
    EXPECT_NEAR(detail::zero_threshold(2.0, 40000) / detail::zero_threshold(2.0, 10000), 2.0, 1e-12);
    EXPECT_LT(detail::zero_threshold(1.0, 2'800'000), 1e-10);      // N ≈ 1e5
    EXPECT_GT(detail::zero_threshold(0.0, 10), 0.0);               // a zero K: the smallest normal double
    EXPECT_LT(detail::shift_below_zero(1e-12, 1.0), -8e-12);       // below the rounded translations
    EXPECT_LE(detail::shift_below_zero(1e-12, 1e4), -1e-9 * 1e4);  // and 1e-9 of the width away
}

// 32-bit indices: a count past 2³¹ − 1 is refused with a message naming the size, the limit
// and the remedy, before the call that would wrap; 64-bit counts pass.
TEST(IndexRange, CountsPastTheLimitAreRefusedBeforeTheCall) {
    EXPECT_EQ(detail::index_limit(32), std::int64_t(2147483647));
    EXPECT_NO_THROW(detail::check_index_range(2147483647.0, 32, "K", "rebuild"));
    try {
        detail::check_index_range(2147483648.0, 32, "the CHOLMOD factor", "rebuild with X");
        ADD_FAILURE() << "2^31 entries passed a 32-bit guard";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::external);
        const std::string m = e.what();
        for (const char* part : {"the CHOLMOD factor", "2.14748e+09", "2147483647", "32-bit", "rebuild with X"})
            EXPECT_NE(m.find(part), std::string::npos) << part << " in: " << m;
    }
    EXPECT_THROW(detail::check_index_range(std::numeric_limits<double>::quiet_NaN(), 32, "K", "r"), Error);
    EXPECT_NO_THROW(detail::check_index_range(1e18, 64, "K", "r"));
    EXPECT_THROW(detail::check_index_range(1e19, 64, "K", "r"), Error);
    const int bits = detail::petsc_index_bits();
    EXPECT_TRUE(bits == 32 || bits == 64) << bits;
    // This build's PetscInt decides whether 3e9 matrix entries are refused.
    if (bits == 32) EXPECT_THROW(detail::check_petsc_index_range(3e9, "K"), Error);
    else EXPECT_NO_THROW(detail::check_petsc_index_range(3e9, "K"));
}

// SLEPc's own slicing (asked for by -eps_all) keeps the translations out by the interval's
// lower end instead of a deflation space: on a range from ω = 0 and on an interior one it
// returns the same modes as jamvib's slicing, to the sum of the two residual bounds (each
// eigenvalue lies within its residual of a true one), checked also against the dense route.
TEST(SlepcSlicing, SameModesAsJamvibSlicingFromZeroAndInside) {
    const Packing p = spectrum_test::jammed(600, 1e-3, 3);
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest d;
    d.solver = SolverKind::dense;
    const Spectrum dense = compute_spectrum(p, law, d);
    for (const auto& [first, last] : {std::pair<std::size_t, std::size_t>{0, 30}, {60, 110}}) {
        SpectrumRequest r;
        r.solver = SolverKind::slicing;
        r.which = SpectrumRequest::Which::range;
        r.distributed = false;
        r.omega_min = first == 0 ? 0.0 : 0.5 * (dense.frequencies[first - 1] + dense.frequencies[first]);
        r.omega_max = 0.5 * (dense.frequencies[last - 1] + dense.frequencies[last]);
        const Spectrum ours = slepc_spectrum(p, law, r, SolverKind::slicing);
        r.solver_options = {"-eps_all"};
        const Spectrum theirs = slepc_spectrum(p, law, r, SolverKind::slicing);
        const std::string what = "modes " + std::to_string(first + 1) + ".." + std::to_string(last);
        ASSERT_EQ(ours.size(), last - first) << what;
        ASSERT_EQ(theirs.size(), ours.size()) << what;
        EXPECT_TRUE(theirs.certified) << what;
        EXPECT_EQ(theirs.n_zero_unexpected, 0u) << what;
        for (std::size_t k = 0; k < ours.size(); ++k) {
            EXPECT_NEAR(theirs.eigenvalues[k], ours.eigenvalues[k], theirs.residual_bound + ours.residual_bound)
                << what << " pair " << k;
            EXPECT_NEAR(theirs.eigenvalues[k], dense.eigenvalues[first + k],
                        theirs.residual_bound + dense.residual_bound)
                << what << " pair " << k;
        }
    }
}

// The options that would misuse SLEPc's slicing are input errors: an -eps_interval (the
// interval is the request's --range) and -eps_all for a lowest-K request.
TEST(SlepcSlicing, IntervalOptionAndLowestKAreRefused) {
    const Packing p = spectrum_test::triangular_crystal(12, 10, 0.99);
    const PairLaw law{1.5, Sides::single, 1.0};
    SpectrumRequest r;
    r.solver = SolverKind::slicing;
    r.which = SpectrumRequest::Which::range;
    r.distributed = false;
    r.omega_min = 0.0;
    r.omega_max = 0.2;
    r.solver_options = {"-eps_interval", "0,0.04"};
    try {
        slepc_spectrum(p, law, r, SolverKind::slicing);
        ADD_FAILURE() << "-eps_interval was accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("-eps_interval"), std::string::npos) << e.what();
    }
    SpectrumRequest low = lowest(5, 8);
    low.solver_options = {"-eps_all"};
    try {
        compute_spectrum(p, law, low);
        ADD_FAILURE() << "-eps_all was accepted with --lowest";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("--lowest"), std::string::npos) << e.what();
    }
}

}  // namespace
