// The kernel polynomial D(ω) (lib/spectrum/kpm.cpp) against two independent routes: the
// analytic spectrum of a compressed triangular crystal and the dense spectrum of a jammed
// packing, compared by the Wasserstein-1 distance of their cumulative weights.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/kpm.hpp"
#include "spectrum_fixtures.hpp"
#include "support/dos_distance.hpp"

namespace {

using jamvib::KpmMoments;
using jamvib::KpmOptions;
using jamvib_test::edges_to;
using jamvib_test::wasserstein_relative;

std::vector<double> frequencies_of(const std::vector<double>& eigenvalues) {
    std::vector<double> w;
    for (double k : eigenvalues) w.push_back(std::sqrt(std::max(0.0, k)));
    return w;
}

TEST(Kpm, TriangularCrystalMatchesAnalyticSpectrum) {
    const int nx = 16, ny = 16;
    const double a = 0.98;
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    const jamvib::Packing p = spectrum_test::triangular_crystal(nx, ny, a);
    KpmOptions o;
    o.moments = 512;
    o.probes = 16;
    const KpmMoments k = jamvib::kpm_moments(p, law, o);
    EXPECT_EQ(k.dimension, std::size_t(2 * nx * ny - 2));  // the two translations removed
    EXPECT_EQ(k.matvecs, o.probes * o.moments / 2);
    EXPECT_NEAR(k.moments[0], 1.0, 1e-14);  // normalization by Σ rᵀr, exact up to rounding
    const double hi = jamvib::kpm_omega_limit({&k});
    const jamvib::KpmDensity d = jamvib::kpm_density({&k}, edges_to(hi, 400));
    double total = 0;
    for (std::size_t b = 0; b < d.density.size(); ++b) total += d.density[b] * (d.edges[b + 1] - d.edges[b]);
    // The edges cover [0, √(2a)], all of x ∈ [−1, 1]: the integral is g_0 μ_0 = 1 exactly,
    // up to the rounding of 400 differences of the primitive.
    EXPECT_NEAR(total, 1.0, 1e-12);
    const std::vector<double> exact = frequencies_of(spectrum_test::triangular_crystal_spectrum(nx, ny, a, law, true));
    // Kernel broadening: |dω/dθ| ≤ √a and the Jackson kernel spreads ~π/M in θ, so the
    // kernel alone moves weight by ≲ π√a/M = 2.2/M of √(2a) (0.0043); the probes add a
    // relative error ~1/√(probes·D') = 0.011 to the cumulative weight at its worst point,
    // less averaged over ω. 0.01 holds both (measured: 0.003 here, 0.002 below).
    const double w1 = wasserstein_relative(d, exact);
    EXPECT_LT(w1, 0.01) << "W1/omega_max = " << w1;
    // The mean frequency from the damped series against the exact ⟨ω⟩.
    double mean = 0;
    for (double w : exact) mean += w / double(exact.size());
    EXPECT_NEAR(jamvib::kpm_mean_frequency({&k}), mean, 0.02 * mean);
}

TEST(Kpm, JammedPackingMatchesDenseSpectrumAndErrorsShrinkWithProbes) {
    const jamvib::Packing p = spectrum_test::quenched(256, 3);
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    const jamvib::Spectrum s = jamvib::dense_spectrum(p, law);
    KpmOptions o;
    o.moments = 512;
    o.probes = 16;
    const KpmMoments k = jamvib::kpm_moments(p, law, o);
    EXPECT_EQ(k.dimension, s.frequencies.size() + s.n_zero_unexpected);
    const double hi = jamvib::kpm_omega_limit({&k});
    EXPECT_GE(hi, s.frequencies.back());  // the Gershgorin bound is an upper bound on k_max
    const jamvib::KpmDensity d = jamvib::kpm_density({&k}, edges_to(hi, 400));
    const double w1 = wasserstein_relative(d, s.frequencies);
    EXPECT_LT(w1, 0.01) << "W1/omega_max = " << w1;  // the reasoning of the crystal test
    // A stable packing has no zero modes besides the translations: the weight within the
    // kernel's resolution of ω = 0 is that of the few softest modes (the exact count there,
    // plus the kernel's spill and the probes' noise ~1/√(probes·D')).
    std::size_t soft = 0;
    for (double w : s.frequencies) soft += w <= d.resolution;
    EXPECT_LT(d.zero_weight, double(soft) / double(s.frequencies.size()) + 0.02);
    // The probes' standard error shrinks as 1/√probes: 4 → 16 probes halves it (±40 %,
    // the spread of a standard deviation estimated from 4 samples).
    KpmOptions few = o;
    few.probes = 4;
    const KpmMoments k4 = jamvib::kpm_moments(p, law, few);
    const jamvib::KpmDensity coarse = jamvib::kpm_density({&k}, edges_to(hi, 20));
    const jamvib::KpmDensity coarse4 = jamvib::kpm_density({&k4}, edges_to(hi, 20));
    double e16 = 0, e4 = 0;
    for (std::size_t b = 0; b < 20; ++b) e16 += coarse.error[b], e4 += coarse4.error[b];
    EXPECT_GT(e16, 0.0);
    EXPECT_NEAR(e4 / e16, 2.0, 0.8);
    // Two packings' average is the average of their densities.
    const jamvib::KpmDensity both = jamvib::kpm_density({&k, &k4}, edges_to(hi, 20));
    for (std::size_t b = 0; b < 20; ++b)
        EXPECT_NEAR(both.density[b], 0.5 * (coarse.density[b] + coarse4.density[b]), 1e-12);
}

TEST(Kpm, RefusesBadOptions) {
    const jamvib::Packing p = spectrum_test::quenched(32, 1);
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    KpmOptions o;
    o.moments = 7;
    EXPECT_THROW((void)jamvib::kpm_moments(p, law, o), jamvib::Error);
    o.moments = 8;
    o.probes = 0;
    EXPECT_THROW((void)jamvib::kpm_moments(p, law, o), jamvib::Error);
    EXPECT_THROW((void)jamvib::kpm_density({}, {0.0, 1.0}), jamvib::Error);
}

}  // namespace
