// Exactly and nearly degenerate eigenvalues: the compressed triangular crystal (no rattlers),
// against its analytic phonon spectrum (issue 5, hard cases 3 and 5).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>
#include <utility>
#include <vector>

#include "hard_common.hpp"
#include "jamvib/analysis.hpp"

namespace {

using jamvib::PairLaw;
using jamvib::Sides;

/// nx × ny equal disks (σ = 1) on a triangular lattice of spacing a < 1 in the periodic box
/// nx·a × ny·a·√3/2 (ny even: the lattice wraps without shear), built by hand.
jamvib::Packing crystal(int nx, int ny, double a) {
    jamvib::Packing p;
    p.box.edges = {nx * a, ny * a * std::sqrt(3.0) / 2.0};
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            p.position.push_back((i + 0.5 * (j % 2) + 0.25) * a);
            p.position.push_back((j + 0.5) * a * std::sqrt(3.0) / 2.0);
            p.diameter.push_back(1.0);
        }
    p.validate("crystal");
    jamvib::refresh_network(p);
    return p;
}

/// Analytic spectrum: for a Bravais lattice with pair block k_n per neighbour b_n,
/// D(q) = Σ_n (1 − cos q·b_n) k_n with k_n = V″ n̂n̂ᵀ + (V′/r)(I − n̂n̂ᵀ); q runs over the N
/// wavevectors compatible with the box, distinct modulo the reciprocal lattice.
std::vector<double> analytic(int nx, int ny, double a, double alpha) {
    const double delta = 1.0 - a;                            // σ = 1
    const double v2 = alpha * std::pow(delta, alpha - 1.0);  // V″ = αε/σ² δ^(α−1)
    const double v1_over_r = -std::pow(delta, alpha) / a;    // V′/r = −F/r
    const double lx = nx * a, ly = ny * a * std::sqrt(3.0) / 2.0;
    std::set<std::pair<int, int>> seen;  // fractional coordinates q·a_k/2π in units of 1/(2 nx ny)
    std::vector<double> k;
    const int den = 2 * nx * ny;
    for (int i = 0; i < 2 * nx; ++i)
        for (int j = 0; j < ny; ++j) {
            // q·a1/2π = i/nx, q·a2/2π = i/(2nx) + j/ny with a1 = (a, 0), a2 = (a/2, a√3/2).
            const int f1 = ((2 * ny * i) % den + den) % den, f2 = ((ny * i + 2 * nx * j) % den + den) % den;
            if (!seen.insert({f1, f2}).second) continue;
            const double qx = 2 * std::numbers::pi * i / lx, qy = 2 * std::numbers::pi * j / ly;
            double dxx = 0, dxy = 0, dyy = 0;
            for (int n = 0; n < 6; ++n) {
                const double th = n * std::numbers::pi / 3.0, ux = std::cos(th), uy = std::sin(th);
                const double w = 1.0 - std::cos(a * (qx * ux + qy * uy));
                dxx += w * (v2 * ux * ux + v1_over_r * (1 - ux * ux));
                dxy += w * (v2 - v1_over_r) * ux * uy;
                dyy += w * (v2 * uy * uy + v1_over_r * (1 - uy * uy));
            }
            // Eigenvalues of the symmetric 2×2 block in closed form.
            const double mean = 0.5 * (dxx + dyy), half = std::hypot(0.5 * (dxx - dyy), dxy);
            k.push_back(mean - half);
            k.push_back(mean + half);
        }
    EXPECT_EQ(k.size(), std::size_t(2 * nx * ny));
    std::sort(k.begin(), k.end());
    return std::vector<double>(k.begin() + 2, k.end());  // the two q = 0 translations
}

/// max |VᵀV − I| over the computed eigenvectors (rattler-free, so every entry counts).
double orthonormality_error(const jamvib::Spectrum& s) {
    const std::size_t m = s.size(), dim = 2 * s.n;
    double worst = 0;
    for (std::size_t i = 0; i < m; ++i)
        for (std::size_t j = 0; j <= i; ++j) {
            double dot = 0;
            for (std::size_t c = 0; c < dim; ++c) dot += s.vector(i)[c] * s.vector(j)[c];
            worst = std::max(worst, std::abs(dot - (i == j ? 1.0 : 0.0)));
        }
    return worst;
}

class Crystal : public ::testing::TestWithParam<double> {};

TEST_P(Crystal, DegenerateEigenvaluesMatchPhononsWithOrthonormalVectors) {
    const double alpha = GetParam();
    const int nx = 6, ny = 6;
    const double a = 1.0 - 1e-3;
    const jamvib::Packing p = crystal(nx, ny, a);
    const PairLaw law{alpha, Sides::single};
    const jamvib::PackingSummary sum = jamvib::summarize(p, law);
    EXPECT_EQ(sum.n_rattlers, 0u);                        // a packing with no rattlers
    EXPECT_EQ(sum.n_contacts, std::size_t(3 * nx * ny));  // six neighbours each
    // By symmetry every disk is balanced; the residual is pure rounding (forces ~δ^α ≥ 3e-5).
    EXPECT_LT(sum.max_force_residual, 1e-10);
    const jamvib::Spectrum s = hard::dense_all(p, law, true);
    hard::expect_stable_spectrum(s, "crystal");
    const std::vector<double> ref = analytic(nx, ny, a, alpha);
    ASSERT_EQ(ref.size(), s.size());
    // Tolerance 1e-12 k_max: LAPACK (dsytrd, dstedc) is backward stable (error ~ m ε k_max ≈ 1e-14 k_max for
    // m = 72) and the analytic D(q) is exact up to rounding.
    std::size_t degenerate = 0;
    for (std::size_t k = 0; k < ref.size(); ++k) {
        EXPECT_NEAR(s.eigenvalues[k], ref[k], 1e-12 * s.k_max) << "mode " << k + 1;
        if (k > 0 && std::abs(ref[k] - ref[k - 1]) < 1e-12 * s.k_max) ++degenerate;
    }
    EXPECT_GT(degenerate, 20u);  // the hexagonal star of q makes most levels 6- or 12-fold
    // Within degenerate eigenspaces LAPACK must still return an orthonormal basis.
    EXPECT_LT(orthonormality_error(s), 1e-12);
    for (double r : s.residuals) EXPECT_LT(r, 1e-12 * s.k_max);
}

TEST_P(Crystal, NearlyDegenerateSplittingIsResolvedWithOrthonormalVectors) {
    // Displacing one disk by η = 1e-7 lifts the degeneracies by O(η k): eigenvalues that
    // were equal become 1e-10..1e-8 apart, the regime where eigenvectors are most fragile
    // (their sensitivity is ~ε‖K‖/gap ≈ 1e-8). Checks: still orthonormal to 1e-12 (LAPACK
    // returns orthogonal vectors regardless of gaps), residuals ≤ 1e-12 k_max, and
    // eigenvalues move by no more than first-order perturbation allows (Weyl: |Δk| ≤ ‖ΔK‖₂,
    // ΔK of the moved disk's 6 pair blocks, each changing by ≲ (V″ + |V‴| + |V′|/r)·η:
    // ‖ΔK‖₂ ≤ 24 (V″ + |V‴|) η with a factor-2 margin; V‴ = α(α−1)δ^(α−2) dominates for Hertz).
    const double alpha = GetParam();
    const double a = 1.0 - 1e-3, eta = 1e-7;
    const PairLaw law{alpha, Sides::single};
    const jamvib::Packing p0 = crystal(6, 6, a);
    jamvib::Packing p = p0;
    p.position[2 * 7] += eta;
    const jamvib::Spectrum s0 = hard::dense_all(p0, law), s = hard::dense_all(p, law, true);
    hard::expect_stable_spectrum(s, "perturbed crystal");
    ASSERT_EQ(s.size(), s0.size());
    EXPECT_LT(orthonormality_error(s), 1e-12);
    const double v2 = alpha * std::pow(1.0 - a, alpha - 1.0);
    const double v3 = alpha * std::abs(alpha - 1.0) * std::pow(1.0 - a, alpha - 2.0);
    double moved = 0, smallest_gap = 1e300;
    for (std::size_t k = 0; k < s.size(); ++k) {
        moved = std::max(moved, std::abs(s.eigenvalues[k] - s0.eigenvalues[k]));
        EXPECT_LT(s.residuals[k], 1e-12 * s.k_max);
        if (k > 0) smallest_gap = std::min(smallest_gap, s.eigenvalues[k] - s.eigenvalues[k - 1]);
    }
    EXPECT_LT(moved, 24 * (v2 + v3) * eta);
    EXPECT_GT(moved, 0.0);
    EXPECT_GE(smallest_gap, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Laws, Crystal, ::testing::Values(1.0, 1.5),
                         [](const auto& info) { return info.param == 1.0 ? "linear" : "hertz"; });

}  // namespace
