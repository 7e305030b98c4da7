// Newton on the rigid core (MinimizeOptions::newton_only): convergence to the rounding floor
// from a perturbed minimum, and the rigidity verdict checked against independent routes
// (FIRE relaxing an unjammed state to zero energy; the dense spectrum's zero modes).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

#include "jamvib/analysis.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/spectrum.hpp"
#include "minimize/newton.hpp"

using namespace jamvib;

namespace {

Packing jammed(double alpha, double delta_phi) {
    JammingOptions o;
    o.n = 64;
    o.delta_phi = delta_phi;
    o.alpha = alpha;
    o.seed = 4;
    return make_jammed_packing(o);
}

double ulp_of_box(const Packing& p) {
    const double l = std::max(p.box.edges[0], p.box.edges[1]);
    return std::nextafter(l, 2 * l) - l;
}

}  // namespace

TEST(Newton, ReturnsToTheMinimumFromAPerturbedStateAtTheFloor) {
    for (double alpha : {1.0, 1.5}) {
        const Packing reference = jammed(alpha, 1e-4);
        Packing p = reference;
        // 1e-9 displacements: far above the floor (forces ~1e-9 k against ⟨F⟩ ~ 1e-4), small
        // enough that no contact of the network opens or closes.
        std::mt19937_64 rng(7);
        std::normal_distribution<double> g(0.0, 1e-9);
        for (double& x : p.position) x += g(rng);
        MinimizeOptions o;
        o.newton_only = true;
        const MinimizeResult r = minimize(p, PairLaw{alpha}, o);
        EXPECT_TRUE(r.rigid) << alpha;
        EXPECT_FALSE(r.unjammed) << alpha;
        EXPECT_EQ(r.fire_steps, 0u) << "newton_only must not run FIRE on the core";
        EXPECT_TRUE(same_network(reference, p)) << alpha;
        // The floor of hard/packings_test.cpp: a disk sums ≤ 6 contact errors of ≤ 2 ulp(L)·k,
        // against ⟨F⟩ ~ Δφ^α (here written with the measured ⟨F⟩), ×~3 margin.
        const PackingSummary s = summarize(p, PairLaw{alpha});
        EXPECT_LE(s.max_force, 32 * ulp_of_box(p)) << alpha;
        // Same minimum as the reference, up to the rigid translation that the held reference
        // disk's own perturbation carries along (removed here): 1e-9 perturbations are undone
        // to ~1e-13 (force noise at the floor over the softest stiffness, ~1e-3 at Δφ = 1e-4),
        // so 1e-11 is far below where they started and far above the floor.
        double shift[2] = {0.0, 0.0};
        std::size_t core = 0;
        for (std::size_t i = 0; i < p.size(); ++i)
            if (!p.rattler[i]) {
                shift[0] += p.position[2 * i] - reference.position[2 * i];
                shift[1] += p.position[2 * i + 1] - reference.position[2 * i + 1];
                ++core;
            }
        double worst = 0.0;
        for (std::size_t k = 0; k < p.position.size(); ++k)
            if (!p.rattler[k / 2])
                worst = std::max(worst, std::abs(p.position[k] - reference.position[k] - shift[k % 2] / double(core)));
        EXPECT_LT(worst, 1e-11) << alpha;
    }
}

TEST(Newton, ReportsACoreThatCannotHoldBelowOnset) {
    // Decompressed 1e-2 below its onset a packing has no rigid network: Newton alone must not
    // call it jammed. Independent route: FIRE relaxes the same state to zero energy.
    const Packing reference = jammed(1.0, 1e-4);
    Packing below = reference;
    const double phi_j = reference.parameters.phi_j;
    below.scale(std::sqrt(below.packing_fraction() / (phi_j - 1e-2)));
    Packing newton_state = below;
    MinimizeOptions o;
    o.newton_only = true;
    const MinimizeResult r = minimize(newton_state, PairLaw{}, o);
    const bool called_jammed = !r.unjammed && r.rigid && r.converged;
    EXPECT_FALSE(called_jammed);
    Packing fire_state = below;
    MinimizeOptions f;
    f.use_newton = false;
    f.unjammed_energy_per_particle = 1e-20;
    const MinimizeResult fr = minimize(fire_state, PairLaw{}, f);
    // (FIRE stops either at the energy threshold or when no contact is left: zero force)
    EXPECT_TRUE(fr.unjammed || fr.energy < 1e-20 * double(fire_state.size()))
        << "the reference route must agree that the state is unjammed, energy " << fr.energy;
}

// A continuation step (newton_only, single-sided) from a state whose Hessian has a real
// negative direction returns before its first step, not converged, where plain Newton would
// take Levenberg–Marquardt-shifted steps. The state: random positions at φ = 0.86, every
// compressed pair contributing its negative tangential stiffness −f/r. Independent route: the
// dense Hessian of the pairs between non-rattlers (rattler rows zero: they only add zero
// eigenvalues). The core Hessian Newton factorizes is that matrix without the rattlers' and
// the held reference disk's rows, so by Cauchy interlacing, once this one's third eigenvalue
// is negative, the core's lowest lies at or below it; that one below −1e-3 of the largest
// diagonal entry means no shift under 1e-3 can make the core positive definite, so the rule's
// 1e-4 must trip.
TEST(Newton, AContinuationStepStopsAtAHessianWithANegativeDirection) {
    JammingOptions o;
    o.n = 64;
    o.seed = 3;
    MinimizeOptions none;
    none.max_fire_steps = 0;
    none.use_newton = false;
    Packing start = quenched_packing(o, 0.86, none);
    refresh_network(start);  // (the contacts and rattlers Newton starts from)
    const PairLaw law{};
    HessianOptions ho;
    ho.mass_weighted = false;
    ho.skip_rattlers = true;  // (pairs between non-rattlers only; a rattler's rows stay zero)
    const Eigen::Index dim = Eigen::Index(2 * start.size());
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(dim, dim);
    for (const Triplet& t : hessian_triplets(start, law, ho)) h(t.row, t.col) += t.value;
    const Eigen::VectorXd lambda = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(h).eigenvalues();
    ASSERT_LT(lambda[2], -1e-3 * h.diagonal().maxCoeff()) << "the test state must be unstable";

    const double floor = detail::rounding_floor(start, law);
    Packing stopped = start;
    const detail::CoreNewtonResult a = detail::newton_core(stopped, law, 1e-13, floor, 60, 1, true);
    EXPECT_FALSE(a.converged);
    EXPECT_EQ(a.iterations, 0u);
    EXPECT_EQ(stopped.position, start.position) << "no step may be taken";
    Packing shifted = start;
    const detail::CoreNewtonResult b = detail::newton_core(shifted, law, 1e-13, floor, 60, 1, false);
    EXPECT_GT(b.iterations, 0u) << "without the rule Newton takes shifted steps";
    // The public route: a Newton-only minimization is such a continuation step.
    Packing via_minimize = start;
    MinimizeOptions mo;
    mo.newton_only = true;
    const MinimizeResult r = minimize(via_minimize, law, mo);
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.newton_steps, 0u);
}

TEST(Newton, RigidVerdictAgreesWithTheDenseSpectrum) {
    // Rigid (positive definite core Hessian) ⇔ no zero mode beyond the two translations.
    for (double alpha : {1.0, 1.5}) {
        Packing p = jammed(alpha, 1e-6);
        MinimizeOptions o;
        o.newton_only = true;
        const MinimizeResult r = minimize(p, PairLaw{alpha}, o);
        const Spectrum sp = compute_spectrum(p, PairLaw{alpha});
        EXPECT_TRUE(r.rigid) << alpha;
        EXPECT_EQ(sp.n_zero_unexpected, 0u) << alpha;
        EXPECT_GT(sp.frequencies.front(), 0.0) << alpha;
    }
}

// The tangent of the pressure on a packing's own network by linear response (one solve with
// the core Hessian) against the same network (double-sided law, so no contact opens)
// re-balanced by Newton at φ ± h and differenced. h = 1e-3 Δφ: the centred difference's
// error is ~(h/Δφ)² times the branch's relative curvature (P ∝ Δφ^α: O(1)), ~1e-6, and the
// floor's rounding of P (~1e-13 relative) divided by h/Δφ adds ~1e-10; hence 1e-5. The
// affine part alone (no relaxation) is checked to be far off, so the relaxation is what
// is being tested.
TEST(Newton, PressureSlopeOfTheNetworkMatchesCentredDifferences) {
    for (double alpha : {1.0, 1.5}) {
        const Packing a = jammed(alpha, 1e-3);
        const PairLaw network{alpha, Sides::double_sided, 1.0};
        const double slope = detail::network_pressure_slope(a, network);
        ASSERT_TRUE(std::isfinite(slope)) << alpha;
        const double phi = a.packing_fraction(), h = 1e-3 * a.parameters.delta_phi;
        auto pressure_at = [&](double target) {
            Packing b = a;
            b.scale(std::sqrt(phi / target));
            MinimizeOptions mo;
            mo.newton_only = true;
            minimize(b, network, mo);
            return summarize(b, network).pressure;
        };
        const double difference = (pressure_at(phi + h) - pressure_at(phi - h)) / (2.0 * h);
        EXPECT_NEAR(slope / difference, 1.0, 1e-5) << alpha;
        // Affine only (no relaxation): the state scaled by φ ± h without Newton.
        auto affine_at = [&](double target) {
            Packing b = a;
            b.scale(std::sqrt(phi / target));
            return summarize(b, network).pressure;
        };
        const double affine = (affine_at(phi + h) - affine_at(phi - h)) / (2.0 * h);
        EXPECT_GT(std::abs(affine / difference - 1.0), 0.1) << alpha;
    }
}
