// Awkward packings (issue 5): N = 4, many rattlers, polydisperse, and contacts exactly at
// r = σ_ij (the kink of the single-sided law).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hard_common.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/precision.hpp"

namespace {

using jamvib::PairLaw;
using jamvib::Sides;

/// Checks shared by all jammed states: force balance at the double rounding floor
/// (near_onset_test.cpp explains 1e-14/Δφ ≈ 11 ulp(L)/Δφ at L ≈ 5.5; boxes here reach L ≈ 14,
/// so the floor is written as 32 ulp(L)/Δφ: a disk sums ≤ 6 contact errors of ≤ 2 ulp(L)
/// each, ×~3 margin), rigidity count, exactly two zero modes, rattler
/// rows removed from the spectrum and zero in every eigenvector.
void expect_mechanically_stable(const jamvib::Packing& p, const PairLaw& law, const char* what) {
    const jamvib::PackingSummary s = jamvib::summarize(p, law);
    const double l = std::max(p.box.edges[0], p.box.edges[1]);
    const double ulp = std::nextafter(l, 2 * l) - l;
    EXPECT_LE(s.max_force_residual, 32 * ulp / p.parameters.delta_phi) << what;
    EXPECT_GE(s.n_contacts, s.isostatic_contacts) << what;
    const jamvib::Spectrum sp = hard::dense_all(p, law, true);
    hard::expect_stable_spectrum(sp, what);
    EXPECT_EQ(sp.n_rattlers, s.n_rattlers) << what;
    EXPECT_EQ(sp.n_dof, 2 * (p.size() - s.n_rattlers)) << what;
    for (std::size_t k = 0; k < sp.size(); ++k)
        for (std::size_t i = 0; i < p.size(); ++i)
            if (p.rattler[i]) {
                EXPECT_EQ(sp.vector(k)[2 * i], 0.0);
                EXPECT_EQ(sp.vector(k)[2 * i + 1], 0.0);
            }
}

TEST(HardPackings, FourDisks) {
    // The smallest jammed periodic system: the box is ~2σ wide, so pairs interact through
    // two periodic images at once (the neighbour list must keep both).
    for (double alpha : {1.0, 1.5}) {
        const jamvib::Packing p = hard::jammed(4, 1e-6, alpha, 1);
        ASSERT_EQ(p.size(), 4u);
        expect_mechanically_stable(p, {alpha, Sides::single}, alpha == 1.0 ? "N=4 linear" : "N=4 hertz");
    }
}

TEST(HardPackings, ManyRattlers) {
    // Size ratio 4 with 20% large disks: small disks sit in the holes of the large-disk
    // network and many of them rattle (18 of 48 for seed 5, measured; 6–18 over seeds 1–8).
    // The spectrum must drop exactly their rows.
    const jamvib::Packing p = hard::jammed(48, 1e-6, 1.0, 5, 0.0, 4.0, 0.2);
    const jamvib::PackingSummary s = jamvib::summarize(p, {1.0, Sides::single});
    EXPECT_GE(s.n_rattlers, 8u) << "this protocol should leave many rattlers";
    expect_mechanically_stable(p, {1.0, Sides::single}, "many rattlers");
    // Extended precision copes with them too (their overlaps are relaxed, not solved for).
    jamvib::Packing q = p;
    EXPECT_LE(jamvib::refine_extended(q, {1.0, Sides::single}).final_relative, 1e-12);
}

TEST(HardPackings, Polydisperse) {
    // Diameters uniform in [1, 1.4]: no two σ_ij coincide, so no accidental symmetry.
    for (double alpha : {1.0, 1.5}) {
        jamvib::Packing p = hard::jammed(32, 1e-7, alpha, 1, 0.4);
        double lo = 1e9, hi = 0;
        for (double d : p.diameter) lo = std::min(lo, d), hi = std::max(hi, d);
        EXPECT_GE(lo, 1.0);
        EXPECT_LE(hi, 1.4);
        EXPECT_GT(hi - lo, 0.2);
        expect_mechanically_stable(p, {alpha, Sides::single}, "polydisperse");
        EXPECT_LE(jamvib::refine_extended(p, {alpha, Sides::single}).final_relative, 1e-12);
    }
}

/// Two disks (σ_ij = 1) at distance r along x in a large open box.
jamvib::Packing pair_at(double r) {
    jamvib::Packing p;
    p.box.edges = {10.0, 10.0};
    p.box.periodic = false;
    p.position = {2.0, 5.0, 2.0 + r, 5.0};
    p.diameter = {1.0, 1.0};
    p.validate("pair");
    p.contacts = {{0, 1}};
    return p;
}

double force_on_0(const jamvib::Packing& p, const PairLaw& law) {
    jamvib::ForceField field(p, law);
    std::vector<double> f(4);
    field.compute(p.position.data(), f.data());
    return f[0];
}

double hessian_xx(const jamvib::Packing& p, const PairLaw& law) {
    jamvib::HessianOptions o;
    o.mass_weighted = false;
    o.skip_rattlers = false;
    double xx = 0;
    for (const auto& t : jamvib::hessian_triplets(p, law, o))
        if (t.row == 0 && t.col == 0) xx += t.value;
    return xx;
}

TEST(ContactKink, SingleSidedForceIsZeroAndContinuousAtSigma) {
    for (double alpha : {1.0, 1.5}) {
        const PairLaw law{alpha, Sides::single};
        // r = σ exactly (2 + 1 = 3 is exact in binary): no force, no energy, no stiffness.
        const jamvib::Packing at = pair_at(1.0);
        EXPECT_EQ(force_on_0(at, law), 0.0);
        EXPECT_EQ(jamvib::ForceField(at, law).energy(at.position.data()), 0.0);
        EXPECT_EQ(hessian_xx(at, law), 0.0);
        // Continuity: F(σ − h) = h^α/σ → 0 (pushing 0 to −x), F(σ + h) = 0. Exact to rounding
        // of r (1 ulp of 3 ≈ 4e-16 in δ), hence the relative 1e-3 at h = 1e-12.
        for (double h : {1e-4, 1e-8, 1e-12}) {
            EXPECT_NEAR(force_on_0(pair_at(1.0 - h), law), -std::pow(h, alpha), 1e-3 * std::pow(h, alpha));
            EXPECT_EQ(force_on_0(pair_at(1.0 + h), law), 0.0);
        }
    }
}

TEST(ContactKink, HessianMatchesFiniteDifferencesAwayFromTheKink) {
    // −∂F_0x/∂x_0 by central differences with step h ≪ the overlap δ (the pair never
    // crosses r = σ within ±h), O(h²) truncation plus rounding ε|F|/h: relative 1e-6.
    // At the kink itself the one-sided derivatives differ (V″ jumps from α δ^(α−1) to 0):
    // the analytic value there is the open side's (0), and the closed side tends to the
    // jump, ε/σ² for the linear law and 0 for Hertz (V″ ~ δ^½).
    for (double alpha : {1.0, 1.5}) {
        const PairLaw law{alpha, Sides::single};
        for (double delta : {1e-2, 1e-5}) {
            const double h = 1e-3 * delta;
            const jamvib::Packing p = pair_at(1.0 - delta);
            jamvib::Packing plus = p, minus = p;
            plus.position[0] += h;
            minus.position[0] -= h;
            const double fd = -(force_on_0(plus, law) - force_on_0(minus, law)) / (2 * h);
            EXPECT_NEAR(hessian_xx(p, law), fd, 1e-6 * std::abs(fd)) << "alpha " << alpha << " delta " << delta;
        }
        const double h = 1e-9;
        jamvib::Packing closed = pair_at(1.0);
        closed.position[0] += h;  // the overlap opens by h
        const double one_sided = -(force_on_0(closed, law) - 0.0) / h;
        if (alpha == 1.0) EXPECT_NEAR(one_sided, 1.0, 1e-5);
        else EXPECT_LT(std::abs(one_sided), 2 * std::sqrt(h));
    }
}

TEST(ContactKink, DoubleSidedForceIsSmoothThroughSigma) {
    // The double-sided law pulls when stretched: F(σ ± h) = ∓h^α, continuous and odd about
    // σ, and its stiffness is continuous (ε/σ² linear; α h^(α−1) → 0 Hertz).
    for (double alpha : {1.0, 1.5}) {
        const PairLaw law{alpha, Sides::double_sided};
        EXPECT_EQ(force_on_0(pair_at(1.0), law), 0.0);
        for (double h : {1e-4, 1e-8}) {
            const double in = force_on_0(pair_at(1.0 - h), law), out = force_on_0(pair_at(1.0 + h), law);
            EXPECT_NEAR(in, -std::pow(h, alpha), 1e-6 * std::pow(h, alpha));
            EXPECT_NEAR(out, std::pow(h, alpha), 1e-6 * std::pow(h, alpha));
            const double k_in = hessian_xx(pair_at(1.0 - h), law), k_out = hessian_xx(pair_at(1.0 + h), law);
            EXPECT_NEAR(k_in, k_out, 1e-6 + 2 * alpha * std::pow(h, alpha - 1.0) * (alpha == 1.0 ? 1e-6 : 1.0));
        }
    }
}

}  // namespace
