// The appendix three-disk model against hand derivations.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "jamvib/error.hpp"
#include "jamvib/md.hpp"
#include "jamvib/models.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {
namespace {

// Hand derivation of the mobile disk's 2×2 dynamical matrix from its three bonds:
// V(r) = ε/(α+1)|δ|^(α+1), δ = 1 − r/σ′, so V′ = −(ε/σ′)|δ|^α sgn δ, V″ = (εα/σ′²)|δ|^(α−1) and
// K = Σ_j [V″ n̂n̂ᵀ + (V′/r)(I − n̂n̂ᵀ)] (mass 1, so ω² = eigenvalues of K).
std::array<double, 2> hand_frequencies(const Packing& p, double alpha, bool single_sided) {
    double a = 0, b = 0, c = 0;
    for (std::size_t j = 1; j <= 3; ++j) {
        const double dx = p.position[0] - p.position[2 * j], dy = p.position[1] - p.position[2 * j + 1];
        const double r = std::sqrt(dx * dx + dy * dy), s = 0.5 * (p.diameter[0] + p.diameter[j]);
        const double delta = 1 - r / s;
        if (single_sided && delta <= 0) continue;
        const double d1 = -(1 / s) * std::pow(std::abs(delta), alpha) * (delta > 0 ? 1 : -1);
        const double d2 = alpha / (s * s) * std::pow(std::abs(delta), alpha - 1);
        const double nx = dx / r, ny = dy / r;
        a += d2 * nx * nx + d1 / r * (1 - nx * nx);
        b += d2 * nx * ny - d1 / r * nx * ny;
        c += d2 * ny * ny + d1 / r * (1 - ny * ny);
    }
    const double mean = 0.5 * (a + c), rad = std::sqrt(0.25 * (a - c) * (a - c) + b * b);
    return {std::sqrt(mean - rad), std::sqrt(mean + rad)};
}

TEST(ThreeDisk, EigenfrequenciesMatchHandDerivedHessian) {
    for (Sides sides : {Sides::single, Sides::double_sided})
        for (double delta : {1e-4, 2e-2}) {
            ThreeDiskOptions o;
            o.compression = delta;
            o.sides = sides;
            const Packing p = make_three_disk(o);
            const Spectrum s = dense_spectrum(p, three_disk_law(o));
            ASSERT_EQ(s.size(), 2u);
            const auto hand = hand_frequencies(p, 1.5, sides == Sides::single);
            // Both routes evaluate the same closed form in double precision; the LAPACK solve adds
            // O(1e-16 k_max) to each eigenvalue, so 1e-10 relative leaves a wide margin.
            EXPECT_NEAR(s.frequencies[0], hand[0], 1e-10 * hand[1]) << "delta " << delta;
            EXPECT_NEAR(s.frequencies[1], hand[1], 1e-10 * hand[1]) << "delta " << delta;
            EXPECT_LT(hand[0], hand[1]);  // the asymmetric angles split the two modes
        }
}

TEST(ThreeDisk, SymmetricModelStaysCentredWithAnalyticDegenerateFrequency) {
    // 120° bonds: the mobile disk stays at the centre by symmetry, every bond has r = σ and
    // δ = Δ/(1+Δ); Σ n̂n̂ᵀ = (3/2) I gives the doubly degenerate k = (3/2)(V″ + V′/r).
    ThreeDiskOptions o;
    o.bond_angles_deg = {120, 120, 120};
    o.compression = 1e-3;
    const Packing p = make_three_disk(o);
    const double sp = 1 + o.compression, delta = o.compression / sp;
    const double k = 1.5 * (1.5 / (sp * sp) * std::sqrt(delta) - std::pow(delta, 1.5) / sp);
    const double c = 2 * sp;
    // The minimizer converges to |ΣF|/⟨F⟩ < 1e-13; the displacement this allows is ~1e-13 σ.
    EXPECT_NEAR(p.position[0], c, 1e-12);
    EXPECT_NEAR(p.position[1], c, 1e-12);
    const Spectrum s = dense_spectrum(p, three_disk_law(o));
    ASSERT_EQ(s.size(), 2u);
    EXPECT_NEAR(s.eigenvalues[0], k, 1e-9 * k);
    EXPECT_NEAR(s.eigenvalues[1], k, 1e-9 * k);
}

TEST(ThreeDisk, EquilibriumIsForceFreeAndSameForBothSides) {
    ThreeDiskOptions o;
    o.compression = 1e-4;
    const Packing single = make_three_disk(o);
    o.sides = Sides::double_sided;
    const Packing dbl = make_three_disk(o);
    // All three bonds are compressed at the minimum, where the two laws coincide.
    EXPECT_NEAR(single.position[0], dbl.position[0], 1e-12);
    EXPECT_NEAR(single.position[1], dbl.position[1], 1e-12);
    EXPECT_TRUE(single.fixed[1] && single.fixed[2] && single.fixed[3] && !single.fixed[0]);
    EXPECT_FALSE(single.box.periodic);
    EXPECT_EQ(single.contacts.size(), 3u);
}

// Energy of the mobile disk at (x, y), for the finite-difference route to the force map.
double energy_at(const Packing& p, double x, double y, bool single_sided) {
    double e = 0;
    for (std::size_t j = 1; j <= 3; ++j) {
        const double r = std::hypot(x - p.position[2 * j], y - p.position[2 * j + 1]);
        const double delta = 1 - r / p.diameter[0];
        if (single_sided && delta <= 0) continue;
        e += std::pow(std::abs(delta), 2.5) / 2.5;
    }
    return e;
}

TEST(ThreeDisk, ForceMapIsMinusEnergyGradientAndCountsContacts) {
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        ThreeDiskOptions o;
        o.compression = 1e-2;
        o.sides = sides;
        const Packing p = make_three_disk(o);
        const ForceMap m = three_disk_force_map(p, three_disk_law(o), 41, 41, 3e-2);
        ASSERT_EQ(m.force_magnitude.size(), 41u * 41u);
        // Centre of the grid = equilibrium: force-free up to the minimizer's residual, 3 contacts.
        EXPECT_LT(m.force_magnitude[20 * 41 + 20], 1e-10);
        EXPECT_EQ(m.contacts[20 * 41 + 20], 3);
        bool saw_fewer = false;
        for (std::size_t iy = 0; iy < 41; iy += 5)
            for (std::size_t ix = 0; ix < 41; ix += 5) {
                const double x = m.x[ix], y = m.y[iy], h = 1e-6;
                const double gx =
                    (energy_at(p, x + h, y, sides == Sides::single) - energy_at(p, x - h, y, sides == Sides::single))
                    / (2 * h);
                const double gy =
                    (energy_at(p, x, y + h, sides == Sides::single) - energy_at(p, x, y - h, sides == Sides::single))
                    / (2 * h);
                // Central differences: error O(h² V‴) ~ 1e-12 plus rounding 1e-16 V / h ~ 1e-15;
                // near a contact edge V‴ diverges (δ^(-1/2)), hence the 1e-7 absolute slack.
                EXPECT_NEAR(m.force_magnitude[iy * 41 + ix], std::hypot(gx, gy), 1e-7) << ix << "," << iy;
                int nc = 0;
                for (std::size_t j = 1; j <= 3; ++j)
                    nc += std::hypot(x - p.position[2 * j], y - p.position[2 * j + 1]) < p.diameter[0];
                EXPECT_EQ(m.contacts[iy * 41 + ix], nc);
                saw_fewer = saw_fewer || nc < 3;
            }
        EXPECT_TRUE(saw_fewer);  // a ±3Δ window reaches the regions with broken contacts
    }
}

TEST(ThreeDisk, RejectsBadOptions) {
    ThreeDiskOptions o;
    o.bond_angles_deg = {100, 100, 100};
    EXPECT_THROW(make_three_disk(o), Error);
    o = {};
    o.compression = -1;
    EXPECT_THROW(make_three_disk(o), Error);
    o = {};
    o.bond_angles_deg = {50, 155, 155};
    EXPECT_THROW(make_three_disk(o), Error);
}

// E/N counts the mobile disk only: the kick of every perturbation kind puts exactly
// N_mobile·E/N = 1·E/N of kinetic energy into the model, all of it on disk 0. Independent
// route: ½ m v² summed by hand over the non-fixed disks, and the integrator's own kinetic
// energy after reset. Tolerance 1e-14 relative: δ = √(2E) and the normalization are a few
// roundings (~1e-16 each) away from exact.
TEST(ThreeDisk, KickEnergyCountsTheMobileDiskOnly) {
    ThreeDiskOptions o;
    o.compression = 1e-4;
    const Packing p = make_three_disk(o);
    ASSERT_EQ(p.mobile_count(), 1u);
    const PairLaw law = three_disk_law(o);
    const Spectrum s = vibration_spectrum(p, law);
    const double e = 3e-11;
    for (PerturbationKind kind : {PerturbationKind::random, PerturbationKind::mode, PerturbationKind::all_modes}) {
        Perturbation pert;
        pert.kind = kind;
        pert.mode = 2;
        pert.energy_per_particle = e;
        pert.seed = 5;
        const std::vector<double> v = perturbation_velocities(p, s, pert);
        double k = 0;
        for (std::size_t i = 0; i < p.size(); ++i) {
            if (p.is_fixed(i)) {
                EXPECT_EQ(v[2 * i], 0.0);
                EXPECT_EQ(v[2 * i + 1], 0.0);
                continue;
            }
            const double m = p.mass.empty() ? 1.0 : p.mass[i];
            k += 0.5 * m * (v[2 * i] * v[2 * i] + v[2 * i + 1] * v[2 * i + 1]);
        }
        EXPECT_NEAR(k, double(p.mobile_count()) * e, 1e-14 * e) << to_string(kind);
        NveIntegrator md(p, law, 1e-3);
        md.reset(v);
        EXPECT_NEAR(md.kinetic_energy(), e, 1e-14 * e) << to_string(kind);
    }
}

// Fig. 6(b) is "just below contact breaking, <N_c> = 3" at E/N = 3e-11 (single-sided Hertz,
// Δ = 1e-4): no random kick may open a contact at any sample of the run. The kicks differ
// only in direction (one mobile disk), so eight seeds sample the directions that matter;
// the window is the scene's quick one (512 t₁). Four times the energy (what counting all
// four disks as N gave) must break a contact for some seed, or this check would not see
// the mis-scaling it guards against.
TEST(ThreeDisk, NoRandomKickBreaksAContactJustBelowBreaking) {
    ThreeDiskOptions o;
    o.compression = 1e-4;
    o.alpha = 1.5;
    o.sides = Sides::single;
    const Packing p = make_three_disk(o);
    const PairLaw law = three_disk_law(o);
    const Spectrum s = vibration_spectrum(p, law);
    MdOptions mo;
    mo.law = law;
    mo.periods = 512;
    mo.observe.contacts = true;
    std::size_t broken_at_four_times = 0;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
        Perturbation pert;
        pert.kind = PerturbationKind::random;
        pert.seed = seed;
        pert.energy_per_particle = 3e-11;
        const MdResult r = run_vibration(p, s, pert, mo);
        EXPECT_EQ(r.contacts_initial, 3u);
        EXPECT_EQ(r.contacts_min_reference, 3u) << "seed " << seed;
        EXPECT_FALSE(r.contact_broken) << "seed " << seed;
        pert.energy_per_particle = 4 * 3e-11;
        broken_at_four_times += run_vibration(p, s, pert, mo).contact_broken ? 1 : 0;
    }
    EXPECT_GT(broken_at_four_times, 0u);
}

}  // namespace
}  // namespace jamvib
