// The integrator and its observers on T = 1, 2, 3 threads: bit-identical for a given T
// (static partitions, partial sums combined in part order), and, across T, equal up to the
// rounding of the reordered force and observer sums. The 32-disk packings are far below the
// threaded sizes, so every size is forced threaded (ThreadedFromOverride).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/thread_policy.hpp"
#include "md_fixture.hpp"

using namespace jamvib;
using md_test::mode;
using md_test::packing;
using md_test::spectrum;

namespace {

MdResult run_on(unsigned threads, double alpha, Sides sides) {
    MdOptions o;
    o.law = PairLaw{alpha, sides, 1.0};
    o.observe = ObserverSelection{true, true, true};
    o.steps = 3000;  // (the VACF segment is shortened to the observation window)
    o.threads = threads;
    return run_vibration(packing(alpha), spectrum(alpha), mode(7, 1e-14), o);
}

double max_abs(const std::vector<double>& v) {
    double m = 0;
    for (double x : v) m = std::max(m, std::abs(x));
    return m;
}

}  // namespace

TEST(MdThreads, TheTeamRunsOnTheRequestedThreads) {
    const detail::ThreadedFromOverride any_size(1);
    const Packing& pk = packing(1.0);
    for (unsigned t : {1u, 2u, 3u}) {
        const NveIntegrator md(pk, PairLaw{1.0, Sides::single, 1.0}, 1e-2, 0.0, false, t);
        EXPECT_EQ(md.threads(), t);
    }
    // Without the override a 32-disk packing is below the size where threads pay.
    const detail::ThreadedFromOverride none(0);
    EXPECT_EQ(NveIntegrator(pk, PairLaw{1.0, Sides::single, 1.0}, 1e-2, 0.0, false, 3).threads(), 1u);
}

// E/N = 1e-14 is below contact breaking (E_c/N ~ 2e-13 for these packings, test_md.cpp):
// the motion is harmonic, so last-bit differences of the summation order do not grow. Over
// 3000 steps the VACF densities of different T (sums of the same products in another order)
// agree to 1e-9 of their peak and the covariance eigenvalues to 1e-9 of the largest, as the
// vector and portable kernels' displacements do (VectorKernelMatchesPortableKernel); the
// mean kinetic energy to 1e-6 of E and the relative drift to 1e-6 (differences of sums of
// ~64 terms of size E), and the contact counts exactly.
TEST(MdThreads, RunsAreBitReproducibleForAGivenThreadCountAndAgreeAcrossCounts) {
    const detail::ThreadedFromOverride any_size(1);
    for (double alpha : {1.0, 1.5}) {
        for (Sides sides : {Sides::single, Sides::double_sided}) {
            const std::string what = "alpha " + std::to_string(alpha) + " " + to_string(sides);
            const MdResult one = run_on(1, alpha, sides);
            ASSERT_GT(one.vacf_segments, 0u) << what;
            for (unsigned t : {1u, 2u, 3u}) {
                const MdResult a = run_on(t, alpha, sides), b = run_on(t, alpha, sides);
                // The same T twice: every output bit for bit.
                EXPECT_EQ(a.vacf_density, b.vacf_density) << what << " T " << t;
                EXPECT_EQ(a.covariance_eigenvalues, b.covariance_eigenvalues) << what << " T " << t;
                EXPECT_EQ(a.energy.drift, b.energy.drift) << what << " T " << t;
                EXPECT_EQ(a.energy.fluctuation, b.energy.fluctuation) << what << " T " << t;
                EXPECT_EQ(a.energy.mean_kinetic, b.energy.mean_kinetic) << what << " T " << t;
                EXPECT_EQ(a.contacts_mean, b.contacts_mean) << what << " T " << t;
                // Against one thread.
                ASSERT_EQ(a.vacf_density.size(), one.vacf_density.size());
                const double peak = max_abs(one.vacf_density);
                double err = 0;
                for (std::size_t k = 0; k < a.vacf_density.size(); ++k)
                    err = std::max(err, std::abs(a.vacf_density[k] - one.vacf_density[k]));
                EXPECT_LT(err, 1e-9 * peak) << what << " T " << t;
                EXPECT_NEAR(a.energy.mean_kinetic, one.energy.mean_kinetic, 1e-6 * one.energy.reference) << what;
                EXPECT_NEAR(a.energy.drift, one.energy.drift, 1e-6) << what << " T " << t;
                EXPECT_EQ(a.contacts_mean, one.contacts_mean) << what << " T " << t;
                EXPECT_EQ(a.contacts_min_reference, one.contacts_min_reference) << what << " T " << t;
                ASSERT_EQ(a.covariance_eigenvalues.size(), one.covariance_eigenvalues.size());
                const double c0 = max_abs(one.covariance_eigenvalues);
                for (std::size_t k = 0; k < a.covariance_eigenvalues.size(); ++k)
                    EXPECT_NEAR(a.covariance_eigenvalues[k], one.covariance_eigenvalues[k], 1e-9 * c0) << what;
            }
        }
    }
}

// The integrator's own state: displacements after 2000 steps, repeated and across T (the
// tolerance as above), and the pair observers against one thread.
TEST(MdThreads, TrajectoriesAgreeAcrossThreadCounts) {
    const detail::ThreadedFromOverride any_size(1);
    for (double alpha : {1.0, 1.5}) {
        const Packing& pk = packing(alpha);
        const PairLaw law{alpha, Sides::single, 1.0};
        const std::vector<double> v0 = perturbation_velocities(pk, spectrum(alpha), mode(7, 1e-14));
        const double dt = (1.0 / 60) * 2 * std::numbers::pi / spectrum(alpha).frequencies.back();
        NveIntegrator one(pk, law, dt, 0.0, false, 1);
        one.reset(v0);
        one.advance(2000);
        const double umax = max_abs(one.displacement());
        ASSERT_GT(umax, 0.0);
        for (unsigned t : {2u, 3u}) {
            NveIntegrator a(pk, law, dt, 0.0, false, t), b(pk, law, dt, 0.0, false, t);
            a.reset(v0);
            b.reset(v0);
            a.advance(1000);  // (in two calls: the synchronous state between them holds the total force)
            a.advance(1000);
            b.advance(1000);
            b.advance(1000);
            EXPECT_EQ(a.displacement(), b.displacement()) << "alpha " << alpha << " T " << t;
            EXPECT_EQ(a.velocity(), b.velocity()) << "alpha " << alpha << " T " << t;
            double err = 0;
            for (std::size_t k = 0; k < 2 * pk.size(); ++k)
                err = std::max(err, std::abs(a.displacement()[k] - one.displacement()[k]));
            EXPECT_LT(err, 1e-9 * umax) << "alpha " << alpha << " T " << t;
            const double e = 32 * 1e-14;
            EXPECT_NEAR(a.kinetic_energy(), one.kinetic_energy(), 1e-9 * e);
            EXPECT_NEAR(a.excess_potential_energy(), one.excess_potential_energy(), 1e-9 * e);
            EXPECT_NEAR(a.hessian_velocity_form(), one.hessian_velocity_form(),
                        1e-9 * std::abs(one.hessian_velocity_form()));
            EXPECT_NEAR(a.force_norm2(), one.force_norm2(), 1e-6 * one.force_norm2());
            EXPECT_EQ(a.count_contacts().total, one.count_contacts().total);
            EXPECT_EQ(a.count_contacts().of_reference, one.count_contacts().of_reference);
        }
    }
}
