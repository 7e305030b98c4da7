// MD hard cases (issue 5): E/N = 1e-16 perturbations resolved to one bin, 10^7-step runs
// conserving energy, and the double-sided law crossing r = σ_ij every period.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "hard_common.hpp"
#include "jamvib/md.hpp"

namespace {

using jamvib::PairLaw;
using jamvib::Sides;

/// Verlet's bounded energy error for harmonic motion: a mode of frequency ω oscillates in
/// energy by a relative (ω dt)²/4 at most; with dt = 2π/(60 ω_max) that is (2π/60)²/4.
constexpr double kVerletFluctuation = (2 * std::numbers::pi / 60) * (2 * std::numbers::pi / 60) / 4;

jamvib::MdResult run(const jamvib::Packing& p, const PairLaw& law, jamvib::PerturbationKind kind, std::size_t mode,
                     double energy_per_particle, std::size_t steps, bool vacf = false, double dt_fraction = 1.0 / 60) {
    const jamvib::Spectrum s = jamvib::vibration_spectrum(p, law);
    jamvib::Perturbation pert;
    pert.kind = kind;
    pert.mode = mode;
    pert.energy_per_particle = energy_per_particle;
    jamvib::MdOptions o;
    o.law = law;
    o.steps = steps;
    o.dt_fraction = dt_fraction;
    o.observe.vacf = vacf;
    o.observe.contacts = true;
    return jamvib::run_vibration(p, s, pert, o);
}

TEST(HardMd, TinyPerturbationResolvesEachModeToOneBin) {
    // E/N = 1e-16 along mode l: displacements ~1e-9 on coordinates ~5, which only the
    // double-double reference separations keep. The run is linear (no contact opens), so
    // D(ω^v) must peak at ω_l; the bound is one native bin 2π/(L Δs) (the padded grid is
    // twice as fine, so the peak bin centre is within half a bin when the estimate is right).
    for (double alpha : {1.0, 1.5}) {
        const PairLaw law{alpha, Sides::single};
        const jamvib::Packing p = hard::jammed(16, 1e-5, alpha, 1);
        const jamvib::Spectrum s = jamvib::vibration_spectrum(p, law);
        for (std::size_t mode : {std::size_t(1), s.size() / 2, s.size()}) {
            const jamvib::MdResult r = run(p, law, jamvib::PerturbationKind::mode, mode, 1e-16, 0, true);
            ASSERT_FALSE(r.vacf_density.empty());
            const auto peak = std::max_element(r.vacf_density.begin(), r.vacf_density.end()) - r.vacf_density.begin();
            EXPECT_LE(std::abs(r.vacf_omega[std::size_t(peak)] - s.frequencies[mode - 1]), r.vacf_resolution)
                << "alpha " << alpha << " mode " << mode;
            EXPECT_FALSE(r.contact_broken);
        }
    }
}

TEST(HardMd, TenMillionStepsConserveEnergy) {
    // 10^7 steps at N = 4, 16, 32 (measured 0.5–5 s each on the 2-core machine, 14 ns per
    // particle-step). Bounds: the Verlet shadow energy has no secular drift for harmonic
    // motion; what remains is anharmonicity (u/δ ~ 1e-2 at E/N = 1e-16, Δφ = 1e-6) and
    // rounding (a random walk ~√(10^7)·1e-16), both ≪ 1e-5. The plain energy oscillates
    // within Verlet's (ω dt)²/4. Single-sided at N = 4 (no contact opens at this energy),
    // double-sided linear (smooth) at N = 16 and 32.
    struct Case {
        std::size_t n;
        Sides sides;
    };
    for (const Case c : {Case{4, Sides::single}, Case{16, Sides::double_sided}, Case{32, Sides::double_sided}}) {
        const PairLaw law{1.0, c.sides};
        const jamvib::Packing p = hard::jammed(c.n, 1e-6, 1.0, 1);
        const jamvib::MdResult r = run(p, law, jamvib::PerturbationKind::all_modes, 0, 1e-16, 10'000'000);
        EXPECT_GE(r.steps, 10'000'000u);
        EXPECT_LT(std::abs(r.energy.drift), 1e-5) << "N " << c.n;
        EXPECT_LT(r.energy.fluctuation, kVerletFluctuation) << "N " << c.n;
        if (c.sides == Sides::single) EXPECT_FALSE(r.contact_broken) << "N " << c.n;
    }
}

TEST(HardMd, DoubleSidedLawCrossesSigmaEveryPeriod) {
    // E/N = 1e-12 at Δφ = 1e-6: displacements ~1e-6..1e-5 exceed the overlaps ~1e-6, so the
    // network's springs are stretched past r = σ_ij and back in every period (many MS
    // contacts open at every sample). The double-sided linear law V = ½δ² is smooth through
    // σ, so energy is conserved as for a harmonic system (bounds as above).
    const jamvib::Packing p = hard::jammed(32, 1e-6, 1.0, 1);
    const jamvib::MdResult r =
        run(p, {1.0, Sides::double_sided}, jamvib::PerturbationKind::all_modes, 0, 1e-12, 2'000'000);
    EXPECT_TRUE(r.contact_broken);
    EXPECT_GT(r.contacts_missing_mean, 5.0);
    EXPECT_LT(std::abs(r.energy.drift), 1e-5);
    EXPECT_LT(r.energy.fluctuation, kVerletFluctuation);
    // Hertz, V = |δ|^{5/2}/(5/2), is only C² at σ (V‴ jumps), so Verlet's error there is
    // larger; but the forces are continuous, so the error is a discretisation error that
    // shrinks with dt: halving dt must reduce the energy fluctuation by at least 2 (it is
    // O(dt²) for smooth parts, ≥ O(dt) at the crossings).
    const jamvib::Packing h = hard::jammed(32, 1e-6, 1.5, 1);
    const PairLaw hertz{1.5, Sides::double_sided};
    const jamvib::MdResult coarse = run(h, hertz, jamvib::PerturbationKind::all_modes, 0, 1e-12, 500'000);
    const jamvib::MdResult fine =
        run(h, hertz, jamvib::PerturbationKind::all_modes, 0, 1e-12, 1'000'000, false, 1.0 / 120);
    EXPECT_TRUE(coarse.contact_broken);
    EXPECT_LT(fine.energy.fluctuation, 0.5 * coarse.energy.fluctuation);
}

// In boxes this small a pair touches through two periodic images and packing.contacts lists
// it twice; jamvib::network_pairs must give the two entries their two nearest images, or the
// double-sided law sees a different network (before the fix: max|ΣF|/⟨F⟩ = 3.5 and a negative
// mode at N = 4). The spectrum must be that of a stable packing.
TEST(HardMd, FourDisksDoubleSidedNetworkKeepsBothImages) {
    const jamvib::Packing p = hard::jammed(4, 1e-6, 1.0, 1);
    hard::expect_stable_spectrum(hard::dense_all(p, {1.0, Sides::double_sided}), "N=4 double-sided");
}

}  // namespace
