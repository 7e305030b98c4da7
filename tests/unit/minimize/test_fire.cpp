// FIRE (lib/minimize/fire.cpp): its own force loop and the two-thread split must reach the
// same minimum as an independent route, and fixed disks must not move.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>

#include "core/thread_policy.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"

using namespace jamvib;

namespace {

// A deep minimum (φ = 0.90, far above onset, so the minimum is strict and isolated) with
// every disk displaced by up to 1e-3: any descent method returns to the same minimum.
Packing perturbed_minimum(std::size_t n, double alpha, Packing* minimum) {
    JammingOptions o;
    o.n = n;
    o.alpha = alpha;
    o.seed = 3;
    MinimizeOptions mo;
    mo.relative_force_tolerance = 1e-12;
    *minimum = quenched_packing(o, 0.90, mo);
    Packing p = *minimum;
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1e-3, 1e-3);
    for (double& x : p.position) x += u(rng);
    return p;
}

MinimizeOptions fire_only(double tolerance) {
    MinimizeOptions mo;
    mo.use_newton = false;
    mo.relative_force_tolerance = tolerance;
    return mo;
}

// Largest displacement between a and b over the non-rattlers of b, after removing the mean
// displacement (a uniform translation is a zero mode: the random perturbation shifts the
// centre of mass, and rattlers sit anywhere in their cages).
double max_separation(const Packing& a, const Packing& b) {
    const std::size_t n = a.size();
    std::vector<double> d(2 * n);
    double mean[2] = {0, 0};
    std::size_t count = 0;
    for (std::size_t i = 0; i < n; ++i) {
        double dx = a.position[2 * i] - b.position[2 * i], dy = a.position[2 * i + 1] - b.position[2 * i + 1];
        a.box.minimum_image(dx, dy);
        d[2 * i] = dx;
        d[2 * i + 1] = dy;
        if (b.rattler[i]) continue;
        mean[0] += dx;
        mean[1] += dy;
        ++count;
    }
    mean[0] /= double(count);
    mean[1] /= double(count);
    double m = 0;
    for (std::size_t i = 0; i < n; ++i)
        if (!b.rattler[i]) m = std::max(m, std::hypot(d[2 * i] - mean[0], d[2 * i + 1] - mean[1]));
    return m;
}

/// \p o on \p threads threads at any size (these packings are below FIRE's threaded size).
MinimizeOptions on_threads(MinimizeOptions o, unsigned threads) {
    o.threads = threads;
    return o;
}
struct AnySize {
    detail::ThreadedFromOverride every_size{1};
};

}  // namespace

TEST(Fire, OneAndTwoThreadsReachTheMinimumNewtonFinds) {
    const AnySize any;
    for (double alpha : {1.0, 1.5}) {
        Packing minimum;
        const Packing start = perturbed_minimum(600, alpha, &minimum);
        const PairLaw law{alpha, Sides::single, 1.0};
        Packing one = start, two = start;
        EXPECT_TRUE(minimize(one, law, on_threads(fire_only(1e-10), 1)).converged);
        EXPECT_TRUE(minimize(two, law, on_threads(fire_only(1e-10), 2)).converged);
        // The independent route is the Newton-polished minimum the perturbation started from.
        // A relative residual of 1e-10 (⟨F⟩ ~ 0.05 at φ = 0.9) against the softest stiffness of
        // a 600-disk packing (ω₁² ≳ 1e-3) leaves positions off by ≲ 5e-9; 1e-7 allows 20×.
        EXPECT_LT(max_separation(one, minimum), 1e-7) << "alpha " << alpha;
        EXPECT_LT(max_separation(two, minimum), 1e-7) << "alpha " << alpha;
        // Independent force evaluation (ForceField, the library's reference loop).
        for (const Packing* p : {&one, &two}) {
            const PackingSummary s = summarize(*p, law);
            EXPECT_LT(s.max_force_residual, 1e-9) << "alpha " << alpha;
        }
    }
}

// FIRE on T = 1, 2, 3 threads, with the general kernel too (fixed disks, so masses and masks
// are read): the same T twice gives the same positions bit for bit and the same step count;
// across T the positions agree with T = 1 to 1e-7, the same bound as against the Newton
// minimum in OneAndTwoThreadsReachTheMinimumNewtonFinds (both stop at a relative residual of
// 1e-10, not at the same point).
TEST(Fire, BitReproducibleForAThreadCount) {
    const AnySize any;
    for (bool fixed : {false, true}) {
        Packing minimum;
        Packing start = perturbed_minimum(600, 1.5, &minimum);
        if (fixed)
            for (std::size_t i = 0; i < start.size(); i += 11) start.fixed[i] = 1;
        const PairLaw law{1.5, Sides::single, 1.0};
        Packing one = start;
        ASSERT_TRUE(minimize(one, law, on_threads(fire_only(1e-10), 1)).converged);
        for (unsigned t : {1u, 2u, 3u}) {
            Packing a = start, b = start;
            const MinimizeResult ra = minimize(a, law, on_threads(fire_only(1e-10), t));
            const MinimizeResult rb = minimize(b, law, on_threads(fire_only(1e-10), t));
            EXPECT_TRUE(ra.converged) << "T " << t;
            EXPECT_EQ(ra.fire_steps, rb.fire_steps) << "T " << t;
            EXPECT_EQ(a.position, b.position) << "T " << t << " fixed " << fixed;
            EXPECT_LT(max_separation(a, one), 1e-7) << "T " << t << " fixed " << fixed;
        }
    }
}

TEST(Fire, FixedDisksDoNotMove) {
    Packing minimum;
    Packing p = perturbed_minimum(300, 1.0, &minimum);
    for (std::size_t i = 0; i < p.size(); i += 7) p.fixed[i] = 1;
    const Packing before = p;
    const AnySize any;
    minimize(p, PairLaw{1.0, Sides::single, 1.0}, on_threads(fire_only(1e-8), 2));
    for (std::size_t i = 0; i < p.size(); i += 7) {
        EXPECT_EQ(p.position[2 * i], before.position[2 * i]);
        EXPECT_EQ(p.position[2 * i + 1], before.position[2 * i + 1]);
    }
    EXPECT_GT(max_separation(p, before), 1e-6);  // the others did move
    (void)minimum;
}

// The barostat (MinimizeOptions::target_pressure): a perturbed deep minimum given its own
// pressure P₀ must return to that minimum and box, since the stationary point of
// U + P₀·A at the box edge L₀ is the minimum the perturbation left (a strict minimum,
// φ = 0.9). One and two threads (the affine step runs on both parts).
TEST(Fire, BarostatAtTheMinimumsOwnPressureReturnsToIt) {
    const AnySize any;
    for (unsigned threads : {1u, 2u}) {
        Packing minimum;
        Packing p = perturbed_minimum(600, 1.0, &minimum);
        const PairLaw law{1.0, Sides::single, 1.0};
        const double p0 = summarize(minimum, law).pressure;
        MinimizeOptions mo = fire_only(1e-10);
        mo.target_pressure = p0;
        EXPECT_TRUE(minimize(p, law, on_threads(mo, threads)).converged);
        const PackingSummary s = summarize(p, law);
        // FIRE stops when |P − P*| ≤ 1e-10 P*; summarize() sums the same virial with its own
        // pair search, in another order (rounding ~1e-15): 1e-9 leaves a 10× margin.
        EXPECT_NEAR(s.pressure / p0, 1.0, 1e-9) << threads;
        EXPECT_LT(s.max_force_residual, 1e-9) << threads;
        // The box: δL/L = δP / (2B) with the bulk modulus B ~ 0.5 of a φ = 0.9 linear packing,
        // so ≲ 1e-11 here; positions as in OneAndTwoThreadsReachTheMinimumNewtonFinds.
        EXPECT_NEAR(p.box.edges[0] / minimum.box.edges[0], 1.0, 1e-9) << threads;
        EXPECT_NEAR(p.box.edges[1] / minimum.box.edges[1], 1.0, 1e-9) << threads;
        EXPECT_LT(max_separation(p, minimum), 1e-7) << threads;
    }
}

// From a dilute random state (φ = 0.70, unjammed) the box must shrink by ~10 % in edge to
// jam at the target pressure: the pair list is rebuilt under compression, where the affine
// step brings pairs from beyond the skin into contact. An independent pair search
// (summarize()) must find the state balanced and at P*, for both laws.
TEST(Fire, BarostatCompressesARandomStateToTheTargetPressure) {
    for (double alpha : {1.0, 1.5}) {
        JammingOptions o;
        o.n = 400;
        o.alpha = alpha;
        o.seed = 5;
        MinimizeOptions none;
        none.max_fire_steps = 0;
        none.use_newton = false;
        Packing p = quenched_packing(o, 0.70, none);  // the random positions
        const PairLaw law{alpha, Sides::single, 1.0};
        // p = (0.3 (φ − φ_J))^α (g = p^(1/α) has a slope ~0.3): about 0.03 above onset.
        const double target = std::pow(0.3 * 0.03, alpha);
        MinimizeOptions mo = fire_only(1e-10);
        mo.target_pressure = target;
        const AnySize any;
        EXPECT_TRUE(minimize(p, law, on_threads(mo, 2)).converged) << "alpha " << alpha;
        const PackingSummary s = summarize(p, law);
        EXPECT_NEAR(s.pressure / target, 1.0, 1e-9) << "alpha " << alpha;  // (as above)
        EXPECT_LT(s.max_force_residual, 1e-9) << "alpha " << alpha;
        // Jammed about 0.03 above φ_J ≈ 0.84 (the spread of φ_J at N = 400 is ~0.01).
        EXPECT_GT(p.packing_fraction(), 0.85) << "alpha " << alpha;
        EXPECT_LT(p.packing_fraction(), 0.92) << "alpha " << alpha;
    }
}

TEST(Fire, BarostatRejectsBadInput) {
    Packing minimum;
    Packing p = perturbed_minimum(100, 1.0, &minimum);
    const PairLaw law{1.0, Sides::single, 1.0};
    MinimizeOptions mo = fire_only(1e-8);
    mo.target_pressure = -1.0;
    EXPECT_THROW(minimize(p, law, mo), Error);
    mo.target_pressure = std::nan("");
    EXPECT_THROW(minimize(p, law, mo), Error);
    mo.target_pressure = 1e-2;
    mo.use_newton = true;
    mo.newton_only = true;  // (no FIRE, so no box to relax)
    EXPECT_THROW(minimize(p, law, mo), Error);
    mo.newton_only = false;
    mo.use_newton = false;
    p.fixed[3] = 1;
    EXPECT_THROW(minimize(p, law, mo), Error);
}
