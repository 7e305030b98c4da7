// The linear-response criteria (jamvib validate) against analytic cases: a VACF that is
// exactly the Hann-windowed line of a pure sinusoid, whose weight, peak offset and overlap
// are known in closed form, and one real run far below and one far above contact breaking.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include "jamvib/error.hpp"
#include "jamvib/linear_response.hpp"
#include "md_fixture.hpp"

using namespace jamvib;

namespace {

// A run whose D(ω^v) is the estimator's response to sinusoids at \p lines: the VACF grid is
// the zero-padded one (spacing half a native bin), normalized to Σ D Δω = 1.
MdResult synthetic_run(const std::vector<double>& lines, double resolution, std::size_t points) {
    MdResult r;
    r.perturbation.energy_per_particle = 1e-14;
    r.vacf_resolution = resolution;
    const double dw = resolution / 2;
    double sum = 0;
    for (std::size_t k = 0; k < points; ++k) {
        const double w = double(k) * dw;
        double d = 0;
        for (double line : lines) d += hann_power((w - line) / resolution) + hann_power((w + line) / resolution);
        r.vacf_omega.push_back(w);
        r.vacf_density.push_back(d);
        sum += d * dw;
    }
    for (double& d : r.vacf_density) d /= sum;
    r.covariance_frequencies = lines;
    r.contacts_mean = 63;
    return r;
}

}  // namespace

// The Hann window's power response |W(x)|² / |W(0)|² in closed form: 1 at 0, 1/4 at one bin
// (the formula's removable singularity), 0 at every further integer, [4/(3π/2)]² at half a
// bin; continuous across x = 1. Rounding only: 1e-14.
TEST(LinearResponse, HannPowerMatchesClosedForm) {
    EXPECT_DOUBLE_EQ(hann_power(0.0), 1.0);
    EXPECT_DOUBLE_EQ(hann_power(1.0), 0.25);
    EXPECT_DOUBLE_EQ(hann_power(-1.0), 0.25);
    for (int k = 2; k < 6; ++k) EXPECT_NEAR(hann_power(double(k)), 0.0, 1e-14);
    EXPECT_NEAR(hann_power(0.5), std::pow(2.0 / std::numbers::pi / 0.75, 2), 1e-14);
    // Across the singularity the formula itself is evaluated: within 1e-6 of x = 1 the
    // response changes by O(1e-6).
    EXPECT_NEAR(hann_power(1.0 + 1e-6), 0.25, 1e-5);
    EXPECT_NEAR(hann_power(1.0 - 1e-6), 0.25, 1e-5);
}

// A single line at a known offset from the grid: the peak is at the nearest grid point, so
// its offset is exactly the distance in native bins; the window's main lobe (±2 bins) lies
// inside ±3 bins, so the weight is > 0.999; D_v equals D_d, so the overlap is 1 to rounding.
TEST(LinearResponse, PureSinusoidHoldsWithKnownPeakOffset) {
    const double res = 0.01;
    const double line = 200 * (res / 2) + 0.3 * (res / 2);  // 0.3 grid spacings above point 200
    const MdResult r = synthetic_run({line}, res, 1000);
    const HarmonicComparison c = compare_with_harmonic(r, {line});
    EXPECT_NEAR(c.peak_offset_bins, 0.15, 1e-9);  // 0.3 spacings = 0.15 native bins
    EXPECT_GT(c.harmonic_weight, 0.999);
    EXPECT_LE(c.harmonic_weight, 1.0);
    EXPECT_NEAR(c.overlap, 1.0, 1e-12);
    EXPECT_EQ(c.omega_c_error, 0.0);
    EXPECT_EQ(c.energy_per_particle, 1e-14);
    EXPECT_TRUE(c.holds());
    EXPECT_EQ(c.failures(), "");
}

// Each criterion fails alone when its quantity crosses its threshold.
TEST(LinearResponse, EachCriterionFailsOnItsOwn) {
    const double res = 0.01;
    const double line = 0.5;
    const MdResult r = synthetic_run({line}, res, 1000);
    // (1, 2, 4) predicted 10 bins away from the measured line: no weight near it, the
    // peak 10 bins off, overlap ~0; ω^c still measured against the prediction (2 % off).
    const double shifted = line + 10 * res;
    HarmonicComparison c = compare_with_harmonic(r, {shifted});
    EXPECT_LT(c.harmonic_weight, 1e-3);
    EXPECT_NEAR(c.peak_offset_bins, 10.0, 1e-9);
    EXPECT_LT(c.overlap, 1e-3);
    EXPECT_NEAR(c.omega_c_error, 1.0 - line / shifted, 1e-15);
    EXPECT_EQ(c.failures(), "weight,peak,omega_c,overlap");
    // (3) alone: ω^c 2 % above ω^d; 0.5 % holds.
    MdResult cov = r;
    cov.covariance_frequencies = {line * 1.02};
    EXPECT_EQ(compare_with_harmonic(cov, {line}).failures(), "omega_c");
    cov.covariance_frequencies = {line * 1.005};
    EXPECT_TRUE(compare_with_harmonic(cov, {line}).holds());
    // No covariance frequency: unmeasured, +inf, fails.
    cov.covariance_frequencies.clear();
    EXPECT_EQ(compare_with_harmonic(cov, {line}).omega_c_error, std::numeric_limits<double>::infinity());
    // (5) alone.
    MdResult broken = r;
    broken.contact_broken = true;
    EXPECT_EQ(compare_with_harmonic(broken, {line}).failures(), "contacts");
    // Tolerances are the caller's: a stricter weight threshold than the line provides fails.
    HarmonicTolerances strict;
    strict.min_weight = 1.0 + 1e-12;
    EXPECT_EQ(compare_with_harmonic(r, {line}).failures(strict), "weight");
}

// All modes: two lines closer than 8 bins are not isolated, so their peaks are not checked,
// and a third far away is; a missing covariance frequency fails (3).
TEST(LinearResponse, AllModesChecksOnlyIsolatedPeaks) {
    const double res = 0.01;
    const std::vector<double> lines = {0.5, 0.5 + 4 * res, 1.5};
    MdResult r = synthetic_run(lines, res, 2000);
    HarmonicComparison c = compare_with_harmonic(r, lines);
    EXPECT_LT(c.peak_offset_bins, 0.5);  // only 1.5, on the grid
    EXPECT_GT(c.harmonic_weight, 0.999);
    EXPECT_NEAR(c.overlap, 1.0, 1e-12);
    EXPECT_TRUE(c.holds());
    r.covariance_frequencies.pop_back();
    EXPECT_EQ(compare_with_harmonic(r, lines).failures(), "omega_c");
}

// 8 ω₁/Δω_min periods, clamped to [64, 2000].
TEST(LinearResponse, AllModesPeriodsFromTheSmallestGap) {
    Spectrum s;
    s.frequencies = s.eigenvalues = {1.0, 1.1, 1.5};
    EXPECT_NEAR(all_modes_periods(s), 80.0, 1e-9);
    s.frequencies = s.eigenvalues = {1.0, 2.0};
    EXPECT_EQ(all_modes_periods(s), 64.0);
    s.frequencies = s.eigenvalues = {1.0, 1.0001};
    EXPECT_EQ(all_modes_periods(s), 2000.0);
    s.frequencies = s.eigenvalues = {1.0};
    EXPECT_EQ(all_modes_periods(s), 64.0);
}

TEST(LinearResponse, BadModeAndEnergyNameTheValue) {
    const Spectrum& s = md_test::spectrum(1.0);
    Perturbation p = md_test::mode(s.size() + 1, 1e-14);
    try {
        predicted_frequencies(s, p);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("mode " + std::to_string(s.size() + 1)), std::string::npos) << e.what();
    }
    LinearResponseOptions o;
    o.perturbation = md_test::mode(1, 1e-14);
    o.md.law = PairLaw{1.0, Sides::single, 1.0};
    o.energies = {1e-14, -1.0};
    try {
        validate_linear_response(md_test::packing(1.0), s, o);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("-1"), std::string::npos) << e.what();
    }
}

// The real packing (N = 32, Δφ = 1e-4, mode 12): E/N = 1e-14 is decades below contact
// breaking (harmonic); 1e-4 is far above it (contacts open, the line moves). The serial
// and the distributed grid give the same rows on one rank.
TEST(LinearResponse, RealRunHoldsBelowBreakingAndFailsAbove) {
    LinearResponseOptions o;
    o.perturbation = md_test::mode(12, 0);
    o.md.law = PairLaw{1.0, Sides::single, 1.0};
    o.md.periods = 32;
    o.energies = {1e-14, 1e-4};
    o.distribute = false;
    const LinearResponseResult r = validate_linear_response(md_test::packing(1.0), md_test::spectrum(1.0), o);
    ASSERT_EQ(r.rows.size(), 2u);
    EXPECT_TRUE(r.rows[0].holds()) << r.rows[0].failures();
    EXPECT_TRUE(r.holds_at_lowest_energy);
    EXPECT_FALSE(r.rows[1].holds());
    EXPECT_NE(r.rows[1].failures().find("contacts"), std::string::npos);
    EXPECT_EQ(r.breakdown, 1u);
    EXPECT_EQ(r.rows[1].energy_per_particle, 1e-4);
    EXPECT_GT(r.steps, 0u);
    o.distribute = true;
    const LinearResponseResult d = validate_linear_response(md_test::packing(1.0), md_test::spectrum(1.0), o);
    for (std::size_t m = 0; m < 2; ++m) {
        EXPECT_EQ(d.rows[m].harmonic_weight, r.rows[m].harmonic_weight);
        EXPECT_EQ(d.rows[m].overlap, r.rows[m].overlap);
        EXPECT_EQ(d.rows[m].kinetic_temperature, r.rows[m].kinetic_temperature);
    }
}
