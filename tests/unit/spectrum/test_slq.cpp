// Stochastic Lanczos quadrature (lib/spectrum/slq.cpp) against three independent routes: the
// analytic spectrum of a compressed triangular crystal, the dense spectrum of a jammed packing,
// and the Chebyshev moments KPM computes on the same probes by a different recurrence.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/kpm.hpp"
#include "spectrum_fixtures.hpp"
#include "support/dos_distance.hpp"

namespace {

using jamvib::KpmMoments;
using jamvib::KpmOptions;
using jamvib::StochasticDosMethod;
using jamvib_test::edges_to;
using jamvib_test::wasserstein_relative;

KpmOptions slq_options(std::size_t moments, std::size_t probes) {
    KpmOptions o;
    o.method = StochasticDosMethod::slq;
    o.moments = moments;
    o.probes = probes;
    return o;
}

double integral(const jamvib::KpmDensity& d) {
    double total = 0;
    for (std::size_t b = 0; b < d.density.size(); ++b) total += d.density[b] * (d.edges[b + 1] - d.edges[b]);
    return total;
}

TEST(Slq, TriangularCrystalMatchesAnalyticSpectrum) {
    const int nx = 16, ny = 16;
    const double a = 0.98;
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    const jamvib::Packing p = spectrum_test::triangular_crystal(nx, ny, a);
    const KpmOptions o = slq_options(512, 16);
    const KpmMoments k = jamvib::stochastic_dos(p, law, o);
    EXPECT_EQ(k.method, StochasticDosMethod::slq);
    EXPECT_EQ(k.dimension, std::size_t(2 * nx * ny - 2));
    // The crystal's spectrum is degenerate: a probe's Krylov space closes after as many steps
    // as the probe sees distinct eigenvalues, so at most moments/2 products per probe.
    EXPECT_LE(k.matvecs, o.probes * o.moments / 2);
    EXPECT_GT(k.matvecs, 0u);
    const double hi = jamvib::kpm_omega_limit({&k});
    const jamvib::KpmDensity d = jamvib::kpm_density({&k}, edges_to(hi, 400));
    // Each probe's weights are the squared first components of an orthogonal matrix: they sum
    // to 1 up to rounding, and every node lies inside [0, √lanczos_bound].
    EXPECT_NEAR(integral(d), 1.0, 1e-12);
    const std::vector<double> exact = [&] {
        std::vector<double> w;
        for (double e : spectrum_test::triangular_crystal_spectrum(nx, ny, a, law, true))
            w.push_back(std::sqrt(std::max(0.0, e)));
        return w;
    }();
    // No kernel: the error is the probes' ~1/√(probes·D') = 0.011 on the cumulative at its
    // worst point, less averaged over ω, plus the node spacing (≲ √(2a)π/moments = 0.006 of
    // the range). 0.01 holds both, as for KPM (test_kpm).
    const double w1 = wasserstein_relative(d, exact);
    EXPECT_LT(w1, 0.01) << "W1/omega_max = " << w1;
    double mean = 0;
    for (double w : exact) mean += w / double(exact.size());
    // Gauss quadrature of √λ on each probe: the probes' noise only (1/√(16·510) = 1.1 %).
    EXPECT_NEAR(jamvib::kpm_mean_frequency({&k}), mean, 0.02 * mean);
    // The top node lies below k_max, the bound above it (a Ritz value plus its residual).
    double k_max = 0;
    for (double w : exact) k_max = std::max(k_max, w * w);
    EXPECT_LE(*std::max_element(k.nodes.begin(), k.nodes.end()), k_max * (1 + 1e-12));
    EXPECT_GE(k.lanczos_bound, k_max * (1 - 1e-12));
}

TEST(Slq, JammedPackingMatchesDenseSpectrumAndKpmMoments) {
    const jamvib::Packing p = spectrum_test::quenched(256, 3);
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    const jamvib::Spectrum s = jamvib::dense_spectrum(p, law);
    const KpmOptions o = slq_options(256, 16);
    const KpmMoments k = jamvib::slq_quadrature(p, law, o);
    EXPECT_EQ(k.dimension, s.frequencies.size() + s.n_zero_unexpected);
    EXPECT_EQ(k.matvecs, o.probes * o.moments / 2);  // 128 steps < 510 dimensions: no breakdown
    const double k_max = s.frequencies.back() * s.frequencies.back();
    // The top Ritz value has converged to k_max within its residual after 128 steps.
    EXPECT_GE(k.lanczos_bound, k_max * (1 - 1e-9));
    EXPECT_LT(k.lanczos_bound, k.k_bound);  // tighter than Gershgorin here
    const double hi = jamvib::kpm_omega_limit({&k});
    const jamvib::KpmDensity d = jamvib::kpm_density({&k}, edges_to(hi, 400));
    EXPECT_NEAR(integral(d), 1.0, 1e-12);
    const double w1 = wasserstein_relative(d, s.frequencies);
    EXPECT_LT(w1, 0.01) << "W1/omega_max = " << w1;  // the reasoning of the crystal test
    // Gauss quadrature with moments/2 nodes is exact for polynomials of degree < moments, so
    // the quadrature's Chebyshev moments are those KPM computes on the same probes. Lanczos
    // without reorthogonalization keeps this in rounding (Greenbaum: the finite-precision
    // quadrature is that of a nearby matrix): 1e-8 is far above rounding (~1e-13 over 256
    // moments) and far below the probes' spread (~1e-2).
    KpmOptions ko = o;
    ko.method = StochasticDosMethod::kpm;
    const KpmMoments km = jamvib::stochastic_dos(p, law, ko);
    ASSERT_EQ(km.moments.size(), k.moments.size());
    EXPECT_DOUBLE_EQ(km.scale, k.scale);
    double worst = 0;
    for (std::size_t n = 0; n < k.moments.size(); ++n) worst = std::max(worst, std::abs(k.moments[n] - km.moments[n]));
    EXPECT_LT(worst, 1e-8);
    // The probes' standard error of D is finite and positive where the modes are.
    const jamvib::KpmDensity coarse = jamvib::kpm_density({&k}, edges_to(hi, 20));
    double err = 0;
    for (double e : coarse.error) err += e;
    EXPECT_GT(err, 0.0);
}

TEST(Slq, FileRoundTripAndBadFiles) {
    const jamvib::Packing p = spectrum_test::quenched(64, 2);
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    const KpmMoments k = jamvib::slq_quadrature(p, law, slq_options(32, 3));
    const std::string path = testing::TempDir() + "slq_round_trip_" + std::to_string(::getpid()) + ".h5";
    jamvib::write_kpm_moments(path, k);
    const KpmMoments r = jamvib::read_kpm_moments(path);
    EXPECT_EQ(r.method, StochasticDosMethod::slq);
    EXPECT_EQ(r.nodes, k.nodes);
    EXPECT_EQ(r.node_weights, k.node_weights);
    EXPECT_EQ(r.lanczos_bound, k.lanczos_bound);
    const std::vector<double> e = edges_to(jamvib::kpm_omega_limit({&k}), 10);
    EXPECT_EQ(jamvib::kpm_density({&r}, e).density, jamvib::kpm_density({&k}, e).density);
    std::remove(path.c_str());
}

TEST(Slq, RefusesBadOptions) {
    const jamvib::Packing p = spectrum_test::quenched(32, 1);
    const jamvib::PairLaw law{1.0, jamvib::Sides::single, 1.0};
    KpmOptions o = slq_options(7, 4);
    EXPECT_THROW((void)jamvib::slq_quadrature(p, law, o), jamvib::Error);
    o.moments = 8;
    o.probes = 0;
    EXPECT_THROW((void)jamvib::slq_quadrature(p, law, o), jamvib::Error);
}

}  // namespace
