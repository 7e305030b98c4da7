#pragma once
// Shared helpers of the spectrum tests: a PETSc/SLEPc session for the whole test binary,
// small hand-built packings with known spectra, and jammed packings.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <numbers>
#include <random>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "support/session_environment.hpp"

namespace spectrum_test {

/// Keeps one jamvib::Session alive for all tests of the binary (SLEPc routes need it).
using jamvib_test::SessionEnvironment;

/// A compressed triangular crystal of nx × ny equal disks (σ = 1), lattice spacing a < 1,
/// in a periodic box nx·a × ny·a·√3/2 (ny even, so the lattice wraps without shear).
inline jamvib::Packing triangular_crystal(int nx, int ny, double a) {
    jamvib::Packing p;
    p.box.edges = {nx * a, ny * a * std::sqrt(3.0) / 2.0};
    p.box.periodic = true;
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            double x = a * (i + 0.5 * j), y = j * a * std::sqrt(3.0) / 2.0;
            x -= p.box.edges[0] * std::floor(x / p.box.edges[0]);
            p.position.push_back(x);
            p.position.push_back(y);
            p.diameter.push_back(1.0);
        }
    p.validate("triangular crystal");
    jamvib::refresh_network(p);
    return p;
}

/// The analytic spectrum of that crystal (mass 1): for every wave vector q of the box,
/// the eigenvalues of D(q) = Σ_{6 neighbours R} (1 − cos q·R) B(R̂), with the pair block
/// B = V″ R̂R̂ᵀ + (V′/r)(I − R̂R̂ᵀ) (stressed) or V″ R̂R̂ᵀ (unstressed). The two q = 0 zeros
/// (translations) are left out. Ascending.
inline std::vector<double> triangular_crystal_spectrum(int nx, int ny, double a, const jamvib::PairLaw& law,
                                                       bool stressed) {
    const jamvib::PairTerms t = jamvib::evaluate_pair(law, a, 1.0);
    const double kpar = t.stiffness, kperp = stressed ? -t.force / a : 0.0;
    const double lx = nx * a, ly = ny * a * std::sqrt(3.0) / 2.0;
    std::vector<double> k;
    for (int k1 = 0; k1 < nx; ++k1)
        for (int k2 = 0; k2 < ny; ++k2) {
            if (k1 == 0 && k2 == 0) continue;
            const double qx = 2 * M_PI * k1 / lx, qy = 2 * M_PI * k2 / ly;
            double dxx = 0, dxy = 0, dyy = 0;
            for (int d = 0; d < 6; ++d) {
                const double th = M_PI / 3 * d, nx_ = std::cos(th), ny_ = std::sin(th);
                const double w = 1.0 - std::cos(qx * a * nx_ + qy * a * ny_);
                dxx += w * (kpar * nx_ * nx_ + kperp * (1 - nx_ * nx_));
                dxy += w * (kpar - kperp) * nx_ * ny_;
                dyy += w * (kpar * ny_ * ny_ + kperp * (1 - ny_ * ny_));
            }
            // Half the eigenvalue gap without cancellation near degeneracy.
            const double tr = dxx + dyy, disc = std::hypot(0.5 * (dxx - dyy), dxy);
            k.push_back(tr / 2 - disc);
            k.push_back(tr / 2 + disc);
        }
    std::sort(k.begin(), k.end());
    return k;
}

/// A mechanically stable bidisperse packing (cached per (n, Δφ, α, seed) within a test).
inline jamvib::Packing jammed(std::size_t n, double delta_phi, std::uint64_t seed, double alpha = 1.0) {
    jamvib::JammingOptions o;
    o.n = n;
    o.delta_phi = delta_phi;
    o.seed = seed;
    o.alpha = alpha;
    return jamvib::make_jammed_packing(o);
}

/// \p n bidisperse disks (1 and 1.4, alternating) at random positions at φ = 0.86,
/// quenched by the minimizer: mechanically stable, deterministic (identical on every rank),
/// in a fraction of the time the jamming protocol takes at a set Δφ.
inline jamvib::Packing quenched(std::size_t n, std::uint64_t seed) {
    jamvib::Packing p;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double area = 0;
    for (std::size_t i = 0; i < n; ++i) {
        p.diameter.push_back(i % 2 ? 1.4 : 1.0);
        area += std::numbers::pi * p.diameter.back() * p.diameter.back() / 4;
    }
    const double l = std::sqrt(area / 0.86);
    p.box.edges = {l, l};
    for (std::size_t i = 0; i < 2 * n; ++i) p.position.push_back(l * u(rng));
    p.validate("quenched packing");
    jamvib::minimize(p, jamvib::PairLaw{1.0, jamvib::Sides::single, 1.0});
    jamvib::refresh_network(p);
    return p;
}

}  // namespace spectrum_test
