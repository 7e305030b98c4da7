// NVE integration and observers against the harmonic prediction (dense eigenmodes), an
// independent velocity-Verlet route through ForceField, and exact contact counts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "md_fixture.hpp"

using namespace jamvib;
using md_test::mode;
using md_test::packing;
using md_test::spectrum;

namespace {
MdOptions options(double alpha, ObserverSelection obs, Sides sides = Sides::single) {
    MdOptions o;
    o.law = PairLaw{alpha, sides, 1.0};
    o.observe = obs;
    return o;
}
ObserverSelection only(bool vacf, bool cov, bool contacts) { return ObserverSelection{vacf, cov, contacts}; }
}  // namespace

// E/N = 1e-16 is ~7 decades below contact breaking for this packing, so the response is
// harmonic: a Hann-windowed spectrum of a pure sinusoid keeps > 99.9% of its weight
// within ±3 native bins; 95% is the threshold.
TEST(Vibrate, ModePerturbationIsSinglePeakAtItsFrequency) {
    const Spectrum& s = spectrum(1.0);
    for (std::size_t l : {1, 12, 40}) {
        const MdResult r = run_vibration(packing(1.0), s, mode(l, 1e-16), options(1.0, only(true, false, false)));
        const double w_l = s.frequencies[l - 1];
        EXPECT_GE(spectral_weight(r.vacf_omega, r.vacf_density, w_l, 3 * r.vacf_resolution), 0.95) << "mode " << l;
        const auto peak = std::max_element(r.vacf_density.begin(), r.vacf_density.end()) - r.vacf_density.begin();
        EXPECT_NEAR(r.vacf_omega[std::size_t(peak)], w_l, r.vacf_resolution) << "mode " << l;
        // ∫ D dω = 1 on the output grid.
        double integral = 0;
        for (double d : r.vacf_density) integral += d * (r.vacf_omega[1] - r.vacf_omega[0]);
        EXPECT_NEAR(integral, 1.0, 1e-12);
    }
}

// Equal velocity amplitude in every mode gives equal weight per mode. Modes closer than
// 8 bins to a neighbour share their windows, so only isolated modes are compared;
// leakage from neighbours 8 bins away is < 1e-4 with a Hann window, and the 10%
// tolerance covers the residual O((ω dt)²) Verlet frequency shift of the window edges.
TEST(Vibrate, AllModesShowEveryFrequencyWithEqualWeight) {
    const Spectrum& s = spectrum(1.0);
    Perturbation p;
    p.kind = PerturbationKind::all_modes;
    p.energy_per_particle = 1e-16;
    MdOptions o = options(1.0, only(true, false, false));
    o.periods = 128;
    o.segment_periods = 64;  // resolution ω₁/64, so most modes are isolated
    const MdResult r = run_vibration(packing(1.0), s, p, o);
    const double res = r.vacf_resolution, k = double(s.size());
    double covered = 0;
    std::size_t isolated = 0;
    for (std::size_t l = 0; l < s.size(); ++l) {
        const double w = s.frequencies[l];
        const double gap_lo = l > 0 ? w - s.frequencies[l - 1] : 1e9;
        const double gap_hi = l + 1 < s.size() ? s.frequencies[l + 1] - w : 1e9;
        if (std::min(gap_lo, gap_hi) < 8 * res) continue;
        ++isolated;
        const double weight = spectral_weight(r.vacf_omega, r.vacf_density, w, 3 * res);
        covered += weight;
        EXPECT_NEAR(weight * k, 1.0, 0.1) << "mode " << l + 1 << " at omega " << w;
    }
    EXPECT_GE(isolated, s.size() / 3);
    EXPECT_GT(covered, 0.95 * double(isolated) / k);
}

// ω^c_k = √(T/c_k) equals ω_k for an equal-amplitude superposition once cross terms
// ⟨q_k q_l⟩ of the in-phase modes have averaged out; with the Hann-weighted time average
// they decay like 1/(T_run Δω)³, so 300 periods of ω₁ (closest pair here Δω = 0.045 ω₁,
// T_run Δω ≈ 85) bring them far below the 1% (measured worst |ω^c/ω − 1| = 1.4e-3,
// the O((ω dt)²) Verlet shift of the stiffest mode). This test once failed (0.86–0.99, up
// to 5× for the stiffest modes) because the constraint shift in the eigen-solve was on
// the wrong scale, not because of the cross terms (their measured correlation: 1.5e-5).
TEST(Vibrate, CovarianceFrequenciesMatchHarmonicToOnePercent) {
    const Spectrum& s = spectrum(1.0);
    Perturbation p;
    p.kind = PerturbationKind::all_modes;
    p.energy_per_particle = 1e-16;
    MdOptions o = options(1.0, only(false, true, false));
    o.periods = 300;
    const MdResult r = run_vibration(packing(1.0), s, p, o);
    ASSERT_EQ(r.covariance_frequencies.size(), s.size());
    for (std::size_t k = 0; k < s.size(); ++k)
        EXPECT_NEAR(r.covariance_frequencies[k] / s.frequencies[k], 1.0, 0.01) << "mode " << k + 1;
}

// A mode-l perturbation excites one mode: the dominant covariance eigenvalue c gives
// ω^c = √(2⟨K⟩/c) = ω_l exactly for a harmonic oscillation sampled over many periods
// (time-average error ~1/(ω_l T) ≈ 1e-4); 1% is the tolerance.
TEST(Vibrate, CovarianceFrequencyOfModePerturbationMatchesToOnePercent) {
    const Spectrum& s = spectrum(1.0);
    for (std::size_t l : {2, 12, 30}) {
        const MdResult r = run_vibration(packing(1.0), s, mode(l, 1e-16), options(1.0, only(false, true, false)));
        ASSERT_FALSE(r.covariance_frequencies.empty());
        EXPECT_NEAR(r.covariance_frequencies[0] / s.frequencies[l - 1], 1.0, 0.01) << "mode " << l;
    }
}

// Hertz contacts have stiffness ∝ δ^(1/2), so a mode of relative overlap amplitude a/δ0
// carries a second harmonic of relative size ~a/δ0 (weight ~(a/δ0)²); linear springs only
// have the geometric nonlinearity a/σ, ~δ0/σ = 1e-4 times smaller. Required: Hertz weight
// at 2ω_l above 1e-5 and at least 1e3 times the linear one (measured ~1e-3 vs ~1e-12).
TEST(Vibrate, HertzShowsSecondHarmonicBelowContactBreaking) {
    const std::size_t l = 12;
    const double e = 1e-16;
    const MdResult h = run_vibration(packing(1.5), spectrum(1.5), mode(l, e), options(1.5, only(true, false, true)));
    const MdResult lin = run_vibration(packing(1.0), spectrum(1.0), mode(l, e), options(1.0, only(true, false, true)));
    ASSERT_FALSE(h.contact_broken);
    ASSERT_FALSE(lin.contact_broken);
    const double wh =
        spectral_weight(h.vacf_omega, h.vacf_density, 2 * spectrum(1.5).frequencies[l - 1], 3 * h.vacf_resolution);
    const double wl = spectral_weight(lin.vacf_omega, lin.vacf_density, 2 * spectrum(1.0).frequencies[l - 1],
                                      3 * lin.vacf_resolution);
    EXPECT_GT(wh, 1e-5);
    EXPECT_GT(wh, 1e3 * wl) << "hertz " << wh << " linear " << wl;
}

// Below E_c no contact opens, so counts are exact integers equal to the packing's own
// contact count (an independent route: analysis.hpp's summary).
TEST(Vibrate, ContactCountsExactBelowBreaking) {
    const MdResult r =
        run_vibration(packing(1.0), spectrum(1.0), mode(12, 1e-16), options(1.0, only(false, false, true)));
    const PackingSummary sum = summarize(packing(1.0), PairLaw{1.0, Sides::single, 1.0});
    EXPECT_EQ(r.contacts_initial, sum.n_contacts);
    EXPECT_EQ(r.contacts_mean, double(sum.n_contacts));
    EXPECT_EQ(r.contacts_missing_mean, 0.0);
    EXPECT_EQ(r.contacts_min_reference, sum.n_contacts);
    EXPECT_FALSE(r.contact_broken);
    // Far above: contacts open.
    const MdResult hot =
        run_vibration(packing(1.0), spectrum(1.0), mode(12, 1e-6), options(1.0, only(false, false, true)));
    EXPECT_TRUE(hot.contact_broken);
    EXPECT_GT(hot.contacts_missing_mean, 1.0);
}

// Velocity Verlet is symplectic: in the harmonic regime the shadow energy has no secular
// drift beyond rounding; the bound is 1e-8 over 1e6 steps at the default dt. The
// bounded oscillation of K + V is (ω dt)²/8 per mode, ≤ (2π/60)²/4 at dt = T_min/60.
TEST(Vibrate, EnergyConservedOverMillionSteps) {
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        for (double alpha : {1.0, 1.5}) {
            Perturbation p;
            p.kind = PerturbationKind::all_modes;
            p.energy_per_particle = 1e-16;
            MdOptions o = options(alpha, only(false, false, false), sides);
            o.steps = alpha == 1.0 ? 1000000 : 200000;
            const MdResult r = run_vibration(packing(alpha), spectrum(alpha), p, o);
            // Linear springs: the 1e-8 (measured 7e-11 on both sides since the force
            // kernel forms the overlap without cancellation; before, rounding of |d⁰ + Δu|
            // gave 3e-7). Hertz: the fitted slope of the O(dt²) shadow Hamiltonian is
            // 3e-6 at 2e5 steps and −4e-6 at 1e6 steps (measured; it changes sign and
            // scales as dt², so it is a bounded O(dt²) residual leaking into a finite fit,
            // not secular drift); bound 1e-4.
            const double bound = alpha != 1.0 ? 1e-4 : 1e-8;
            EXPECT_LT(std::abs(r.energy.drift), bound) << "alpha " << alpha << " sides " << to_string(sides);
            EXPECT_LT(r.energy.fluctuation, std::pow(2 * std::numbers::pi / 60, 2) / 4);
            EXPECT_EQ(r.rebuilds, 0u);
        }
    }
}

// The integrator against plain velocity Verlet on absolute positions with ForceField
// (lib/core's kernel): both integrate the same equations, so they agree to the rounding
// of absolute coordinates (~1e-15 × box per step, amplified mildly over 200 steps).
TEST(Vibrate, TrajectoryMatchesIndependentVerlet) {
    for (double alpha : {1.0, 1.5}) {
        const Packing& pk = packing(alpha);
        const Spectrum& s = spectrum(alpha);
        const PairLaw law{alpha, Sides::single, 1.0};
        const std::vector<double> v0 = perturbation_velocities(pk, s, mode(5, 1e-9));
        const double dt = 0.02 * 2 * std::numbers::pi / s.frequencies.back();
        NveIntegrator md(pk, law, dt);
        md.reset(v0);
        md.advance(200);
        ForceField ff(pk, law);
        const std::size_t m = 2 * pk.size();
        std::vector<double> x = pk.position, v = v0, f(m);
        ff.compute(x.data(), f.data());
        for (int step = 0; step < 200; ++step) {
            for (std::size_t k = 0; k < m; ++k) {
                v[k] += 0.5 * dt * f[k];
                x[k] += dt * v[k];
            }
            ff.compute(x.data(), f.data());
            for (std::size_t k = 0; k < m; ++k) v[k] += 0.5 * dt * f[k];
        }
        double umax = 0, err = 0;
        for (std::size_t k = 0; k < m; ++k) {
            umax = std::max(umax, std::abs(md.displacement()[k]));
            err = std::max(err, std::abs(x[k] - pk.position[k] - md.displacement()[k]));
        }
        EXPECT_LT(err, 1e-9 * umax) << "alpha " << alpha;
        // Excess potential energy against the ForceField difference (which cancels to
        // ~1e-16 V(0), far below V(u) − V(0) at this amplitude).
        std::vector<double> xu(m);
        for (std::size_t k = 0; k < m; ++k) xu[k] = pk.position[k] + md.displacement()[k];
        ForceField ff2(pk, law);
        const double dv = ff2.energy(xu.data()) - ff2.energy(pk.position.data());
        EXPECT_NEAR(md.excess_potential_energy(), dv, 1e-6 * std::abs(dv)) << "alpha " << alpha;
    }
}

// The AVX-512 pair kernel (pairs grouped by an owner disk, fused multiply-adds) against the
// portable kernel (flat pairs): every pair force agrees to a few ulp, so 2000 steps later (E/N = 1e-12, harmonic
// regime, no chaos to amplify last-bit differences) the displacements agree to 1e-9 of the amplitude and the energies
// to 1e-9 of E; a wrong lane, mask or scatter would be off by O(1).
TEST(Vibrate, VectorKernelMatchesPortableKernel) {
    for (double alpha : {1.0, 1.5}) {
        for (Sides sides : {Sides::single, Sides::double_sided}) {
            const Packing& pk = packing(alpha);
            const PairLaw law{alpha, sides, 1.0};
            const std::vector<double> v0 = perturbation_velocities(pk, spectrum(alpha), mode(7, 1e-12));
            const double dt = (1.0 / 60) * 2 * std::numbers::pi / spectrum(alpha).frequencies.back();
            NveIntegrator fast(pk, law, dt), portable(pk, law, dt, 0.0, true);
            EXPECT_FALSE(portable.vector_kernel());
            fast.reset(v0);
            portable.reset(v0);
            fast.advance(2000);
            portable.advance(2000);
            double err = 0, umax = 0;
            for (std::size_t k = 0; k < 2 * pk.size(); ++k) {
                err = std::max(err, std::abs(fast.displacement()[k] - portable.displacement()[k]));
                umax = std::max(umax, std::abs(portable.displacement()[k]));
            }
            EXPECT_GT(umax, 0.0);
            EXPECT_LT(err, 1e-9 * umax) << "alpha " << alpha << " " << to_string(sides);
            EXPECT_NEAR(fast.excess_potential_energy() + fast.kinetic_energy(),
                        portable.excess_potential_energy() + portable.kinetic_energy(), 1e-9 * 32 * 1e-12);
        }
    }
}

// Where contacts open and close (E/N = 1e-9, as in the Verlet-list test below) the AVX-512
// kernel also evaluates the single-sided list's pairs beyond its groups, and both kernels skip
// the pairs that cannot touch yet (a prefix of the gap-sorted list that grows with the largest
// displacement since the build). Skipped pairs have exactly zero force, so the kernels differ
// by summation order only: 5e-12 of the amplitude in the Verlet-list test, bounded here by the
// same 1e-8 (a pair skipped while touching gives a force error of O(1) at once). Hertz at
// 1e-10: at 1e-9 its motion amplifies rounding past that bound (the kernels before the
// grouping differed by 80 times the amplitude there), while at 1e-10 contacts still open.
TEST(Vibrate, VectorKernelMatchesPortableKernelWhileContactsOpen) {
    for (double alpha : {1.0, 1.5}) {
        const Packing& pk = packing(alpha);
        const PairLaw law{alpha, Sides::single, 1.0};
        const std::vector<double> v0 =
            perturbation_velocities(pk, spectrum(alpha), mode(3, alpha == 1.0 ? 1e-9 : 1e-10));
        const double dt = 0.02 * 2 * std::numbers::pi / spectrum(alpha).frequencies.back();
        NveIntegrator fast(pk, law, dt, 1e-3), portable(pk, law, dt, 1e-3, true);
        fast.reset(v0);
        portable.reset(v0);
        const std::size_t contacts0 = fast.count_contacts().total;
        bool opened = false;  // a contact opened or closed at one of the samples
        for (int chunk = 0; chunk < 30; ++chunk) {
            fast.advance(100);
            portable.advance(100);
            opened = opened || fast.count_contacts().total != contacts0;
        }
        EXPECT_TRUE(opened) << "alpha " << alpha;
        EXPECT_GT(fast.rebuild_count(), 0u) << "alpha " << alpha;
        double err = 0, umax = 0;
        for (std::size_t k = 0; k < 2 * pk.size(); ++k) {
            err = std::max(err, std::abs(fast.displacement()[k] - portable.displacement()[k]));
            umax = std::max(umax, std::abs(portable.displacement()[k]));
        }
        EXPECT_GT(umax, 0.0);
        EXPECT_LT(err, 1e-8 * umax) << "alpha " << alpha;
    }
}

// A Verlet list is only an optimization: a tiny skin (many rebuilds) and a large one must
// give the same trajectory up to rounding differences in the pair summation order.
// E/N = 1e-9: contacts open and close (E_c/N ~ 2e-13 for N = 32 at Δφ = 1e-4) and the tight list rebuilds ~220
// times in 3000 steps, but the motion is not yet so chaotic that it amplifies last-bit
// differences: at 1e-7, where nearly every contact is lost, rounding alone (e.g. a 1-ulp
// change of the eigenvector) grows to ~1e-8 of the amplitude (measured), which would test
// the chaos rather than the list. Measured here: 5e-12 of the amplitude.
TEST(Vibrate, VerletListRebuildsOnlyWhenDisksMoveHalfTheSkin) {
    const Packing& pk = packing(1.0);
    const std::vector<double> v0 = perturbation_velocities(pk, spectrum(1.0), mode(3, 1e-9));
    const double dt = 0.02 * 2 * std::numbers::pi / spectrum(1.0).frequencies.back();
    NveIntegrator tight(pk, {1.0, Sides::single, 1.0}, dt, 1e-4), loose(pk, {1.0, Sides::single, 1.0}, dt, 0.4);
    const std::size_t loose_builds = loose.rebuild_count();
    tight.reset(v0);
    loose.reset(v0);
    tight.advance(3000);
    loose.advance(3000);
    EXPECT_GT(tight.rebuild_count(), 0u);
    EXPECT_GT(tight.rebuild_count(), 10 * (loose.rebuild_count() - loose_builds + 1));
    double err = 0, umax = 0;
    for (std::size_t k = 0; k < 2 * pk.size(); ++k) {
        err = std::max(err, std::abs(tight.displacement()[k] - loose.displacement()[k]));
        umax = std::max(umax, std::abs(loose.displacement()[k]));
    }
    EXPECT_LT(err, 1e-8 * umax);
    NveIntegrator dbl(pk, {1.0, Sides::double_sided, 1.0}, dt);
    dbl.reset(v0);
    dbl.advance(3000);
    EXPECT_EQ(dbl.rebuild_count(), 0u);
    EXPECT_EQ(dbl.pair_count(), dbl.reference_contacts());
}

// One mobile disk between three fixed disks at 120° with equal overlap: balanced, with a
// doubly degenerate harmonic frequency. Fixed disks must not move at all.
TEST(Vibrate, FixedDisksStayPutAndModeFrequencyIsRecovered) {
    Packing p;
    p.box.periodic = false;
    p.box.edges = {10.0, 10.0};
    const double r = 0.99;  // 1% overlap for unit diameters
    p.position = {5.0, 5.0};
    for (int k = 0; k < 3; ++k) {
        const double a = 2 * std::numbers::pi * k / 3 + 0.3;
        p.position.push_back(5.0 + r * std::cos(a));
        p.position.push_back(5.0 + r * std::sin(a));
    }
    p.diameter = {1, 1, 1, 1};
    p.fixed = {0, 1, 1, 1};
    p.contacts = {{0, 1}, {0, 2}, {0, 3}};
    p.validate("three fixed disks");
    for (double alpha : {1.0, 1.5}) {
        p.parameters.alpha = alpha;
        const PairLaw law{alpha, Sides::single, 1.0};
        const Spectrum s = vibration_spectrum(p, law);
        ASSERT_EQ(s.size(), 2u);
        MdOptions o = options(alpha, only(true, false, true));
        const MdResult res = run_vibration(p, s, mode(1, 1e-12), o);
        EXPECT_GE(spectral_weight(res.vacf_omega, res.vacf_density, s.frequencies[0], 3 * res.vacf_resolution), 0.95);
        EXPECT_EQ(res.contacts_mean, 3.0);
        NveIntegrator md(p, law, res.timestep);
        md.reset(perturbation_velocities(p, s, mode(1, 1e-12)));
        md.advance(1000);
        for (std::size_t k = 2; k < 8; ++k) EXPECT_EQ(md.displacement()[k], 0.0);
        EXPECT_NE(md.displacement()[0], 0.0);
    }
}

// Random kicks: exact energy, zero total momentum, a stream determined by the seed.
TEST(Vibrate, RandomPerturbationHasZeroMomentumAndExactEnergy) {
    const Packing& pk = packing(1.0);
    Perturbation p;
    p.kind = PerturbationKind::random;
    p.energy_per_particle = 1e-12;
    p.seed = 7;
    const auto v = perturbation_velocities(pk, spectrum(1.0), p);
    double px = 0, py = 0, k = 0, vmax = 0;
    for (std::size_t i = 0; i < pk.size(); ++i) {
        px += v[2 * i];
        py += v[2 * i + 1];
        k += 0.5 * (v[2 * i] * v[2 * i] + v[2 * i + 1] * v[2 * i + 1]);
        vmax = std::max(vmax, std::abs(v[2 * i]));
        if (pk.rattler[i]) EXPECT_EQ(v[2 * i], 0.0);
    }
    EXPECT_LT(std::abs(px) + std::abs(py), 1e-14 * vmax);
    EXPECT_NEAR(k, 1e-12 * double(pk.size()), 1e-13 * k);
    EXPECT_EQ(perturbation_velocities(pk, spectrum(1.0), p), v);
    p.seed = 8;
    EXPECT_NE(perturbation_velocities(pk, spectrum(1.0), p), v);
}

TEST(Vibrate, BadInputNamesTheFlag) {
    try {
        run_vibration(packing(1.0), spectrum(1.0), mode(999, 1e-16), options(1.0, only(false, false, false)));
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("--mode 999"), std::string::npos);
    }
    EXPECT_THROW(ObserverSelection::parse("vacf,bogus"), Error);
    EXPECT_THROW(run_vibration(packing(1.0), spectrum(1.0), mode(1, -1.0), options(1.0, only(false, false, false))),
                 Error);
}
