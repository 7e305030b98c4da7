// The jamming protocol against the physics every packing near onset must show.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "core/thread_policy.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"

using namespace jamvib;

namespace {
Packing make(std::size_t n, double dphi, std::uint64_t seed, double alpha = 1.0) {
    JammingOptions o;
    o.n = n;
    o.delta_phi = dphi;
    o.seed = seed;
    o.alpha = alpha;
    return make_jammed_packing(o);
}

// Least-squares slope of log y against log x.
double log_slope(const std::vector<double>& x, const std::vector<double>& y) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    const double n = double(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) {
        const double a = std::log(x[k]), b = std::log(y[k]);
        sx += a;
        sy += b;
        sxx += a * a;
        sxy += a * b;
    }
    return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

// φ − φ_J of a balanced packing by an independent tangent: g = p^(1/α) on the packing's own
// network (public minimize() with the double-sided law), centred difference over ±h (the
// library uses linear response, one solve with the core Hessian, and differences over ±1e-2
// of the distance only where that fails).
double independent_distance(const Packing& p, double alpha, double h) {
    const PairLaw network{alpha, Sides::double_sided, 1.0};
    double g[2];
    for (int side = 0; side < 2; ++side) {
        Packing b = p;
        b.scale(std::sqrt(p.packing_fraction() / (p.packing_fraction() + (side == 0 ? -h : h))));
        MinimizeOptions mo;
        mo.newton_only = true;
        minimize(b, network, mo);
        g[side] = std::pow(summarize(b, network).pressure, 1.0 / alpha);
    }
    const double pressure = summarize(p, PairLaw{alpha, Sides::single, 1.0}).pressure;
    return std::pow(pressure, 1.0 / alpha) / ((g[1] - g[0]) / (2 * h));
}

// One ulp of the box edge: the rounding floor's unit for forces k·ulp(L).
double ulp_of_edge(const Packing& p) { return std::nextafter(p.box.edges[0], 2 * p.box.edges[0]) - p.box.edges[0]; }
}  // namespace

TEST(Jamming, HitsTargetDeltaPhiWithForceBalance) {
    for (double dphi : {1e-2, 1e-5, 1e-7}) {
        const Packing p = make(32, dphi, 3);
        const PackingSummary s = summarize(p, PairLaw{});
        // Protocol tolerance on Δφ is 1e-3 relative (JammingOptions::delta_phi_tolerance).
        EXPECT_NEAR(s.delta_phi / dphi, 1.0, 1e-3);
        EXPECT_NEAR(s.phi - s.phi_j, s.delta_phi, 1e-12);
        // Issue bound: max|ΣF|/⟨F⟩ ≤ 1e-14/Δφ, about ten times the floor set by rounding
        // the positions to double (force errors ~ ulp(L) against ⟨F⟩ ~ Δφ).
        EXPECT_LE(s.max_force_residual, 1e-14 / dphi) << "delta_phi " << dphi;
        EXPECT_GE(s.n_contacts, s.isostatic_contacts);  // mechanically stable: at least isostatic
    }
}

TEST(Jamming, PressureScalesAsDeltaPhiToTheAlpha) {
    // Fit over Δφ = 1e-6 … 1e-2 on 3 seeds per point: the exponent is within 0.05 of α
    // (issue bound; finite-size fluctuations of the prefactor are ~10 % at N = 32).
    for (double alpha : {1.0, 1.5}) {
        std::vector<double> x, y;
        for (double dphi : {1e-6, 1e-5, 1e-4, 1e-3, 1e-2}) {
            double mean = 0;
            for (std::uint64_t seed : {1, 2, 3})
                mean += summarize(make(32, dphi, seed, alpha), PairLaw{alpha}).pressure / 3;
            x.push_back(dphi);
            y.push_back(mean);
        }
        EXPECT_NEAR(log_slope(x, y), alpha, 0.05) << "alpha " << alpha;
    }
}

TEST(Jamming, NearOnsetPackingsAreIsostatic) {
    // Δφ ≤ 1e-5: N_c = 2N' − 1 for most seeds (the issue); we require 8 of 10.
    int isostatic = 0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
        const PackingSummary s = summarize(make(32, 1e-6, seed), PairLaw{});
        isostatic += s.n_contacts == s.isostatic_contacts ? 1 : 0;
    }
    EXPECT_GE(isostatic, 8);
}

TEST(Jamming, HertzAndLinearShareTheNetworkAndForcesScaleAsRootDeltaPhi) {
    // Re-minimizing with α = 3/2 at the same φ keeps the network; then
    // ⟨F⟩_Hertz/⟨F⟩_linear ∝ Δφ^0.5 (overlaps ∝ Δφ, F ∝ δ^α). Slope within 0.05.
    std::vector<double> x, y;
    for (double dphi : {1e-6, 1e-4, 1e-2}) {
        double ratio = 0;
        int count = 0;
        for (std::uint64_t seed : {5, 6}) {
            const Packing lin = make(32, dphi, seed);
            bool same = false;
            const Packing hz = reminimize_with_law(lin, PairLaw{1.5}, &same);
            if (dphi <= 1e-4) EXPECT_TRUE(same) << "dphi " << dphi << " seed " << seed;
            if (!same) continue;
            ratio += summarize(hz, PairLaw{1.5}).mean_contact_force / summarize(lin, PairLaw{1.0}).mean_contact_force;
            ++count;
        }
        ASSERT_GT(count, 0);
        x.push_back(dphi);
        y.push_back(ratio / count);
    }
    EXPECT_NEAR(log_slope(x, y), 0.5, 0.05);
}

TEST(Jamming, MeanOnsetOfN128IsNear084) {
    // Bidisperse 1.4, N = 128: φ_J ≈ 0.84 (O'Hern et al. 2003; the paper's packings). The
    // mean over 4 seeds has a spread of ~0.003; 0.835..0.85 separates it from crystals
    // (0.9069) and from random loose states.
    double mean = 0;
    for (std::uint64_t seed : {11, 12, 13, 14}) mean += make(128, 1e-3, seed).parameters.phi_j / 4;
    EXPECT_GT(mean, 0.835);
    EXPECT_LT(mean, 0.85);
}

TEST(Jamming, ReproducibleForASeed) {
    const Packing a = make(24, 1e-4, 42), b = make(24, 1e-4, 42);
    EXPECT_EQ(a.position, b.position);
    EXPECT_NE(make(24, 1e-4, 43).position, a.position);
}

// Rearrangements that land back in the basin they left: with FIRE's avx2 clone seed 127
// once compressed straight back to its old state 50 times and gave up, and seed 43 at
// N = 32 needs such a return to be accepted (no other jammed state lies near). Which seeds
// do this depends on rounding and on FIRE's path, so elsewhere this checks that both still
// pack.
TEST(Jamming, RearrangementsDoNotCycleThroughOneBasin) {
    struct Case {
        std::size_t n;
        double delta_phi;
        std::uint64_t seed;
    };
    for (const Case c : {Case{128, 1e-5, 127}, Case{32, 1e-7, 43}}) {
        JammingOptions o;
        o.n = c.n;
        o.delta_phi = c.delta_phi;
        o.seed = c.seed;
        JammingReport report;
        const Packing p = make_jammed_packing(o, &report);
        // The protocol's own tolerance on Δφ (JammingOptions::delta_phi_tolerance).
        EXPECT_NEAR(p.parameters.delta_phi / c.delta_phi, 1.0, o.delta_phi_tolerance) << "seed " << c.seed;
        // The cycle ran into the limit of 50 rearrangements; these seeds need fewer than 20.
        EXPECT_LT(report.rearrangements, 20u) << "seed " << c.seed;
    }
}

TEST(Jamming, RejectsBadOptions) {
    JammingOptions o;
    o.n = 3;
    EXPECT_THROW(make_jammed_packing(o), Error);
    o.n = 16;
    o.delta_phi = -1;
    EXPECT_THROW(make_jammed_packing(o), Error);
    o.delta_phi = 1e-3;
    o.diameter_ratio = 0.5;
    EXPECT_THROW(make_jammed_packing(o), Error);
    o.diameter_ratio = 1.4;
    for (double bad : {0.0, -1.0, std::nan("")}) {
        o.delta_phi_acceptance = bad;
        EXPECT_THROW(make_jammed_packing(o), Error) << bad;
    }
}

TEST(Jamming, QuenchGivesABalancedPackingAtTheRequestedPhi) {
    // An infinite-rate quench: φ is set exactly by the box (1e-14 relative: one square root),
    // and the minimizer balances forces to its 1e-10 tolerance (well above the ~1e-15/Δφ floor
    // at Δφ ≈ 0.02).
    JammingOptions o;
    o.n = 64;
    o.seed = 7;
    MinimizeOptions mo;
    mo.relative_force_tolerance = 1e-10;
    const Packing p = quenched_packing(o, 0.86, mo);
    EXPECT_NEAR(p.packing_fraction(), 0.86, 1e-14);
    const PackingSummary s = summarize(p, PairLaw{});
    EXPECT_LT(s.max_force_residual, 1e-10);
    EXPECT_GE(s.n_contacts, s.isostatic_contacts);
    EXPECT_THROW(quenched_packing(o, 1.5, mo), Error);
}

// The large-N route (JammingOptions::large_n), run at N = 256 by lowering the threshold: the
// recorded Δφ must be what an independent tangent measurement gives for the final packing
// (its own network held double-sided, 1e-3 Δφ below, via the public minimize()), and that
// must be the target within the route's stated limit.
TEST(Jamming, TangentRouteRecordsTheTangentOnsetOfItsPacking) {
    for (double alpha : {1.0, 1.5}) {
        JammingOptions o;
        o.n = 256;
        o.delta_phi = 1e-2;
        o.alpha = alpha;
        o.seed = 2;
        o.large_n = 100;
        const Packing p = make_jammed_packing(o);
        const PairLaw law{alpha, Sides::single, 1.0};
        const PackingSummary s = summarize(p, law);
        // Balanced to the rounding floor: forces k·ulp(L) per contact (k ≤ 1 for both laws
        // at δ < 1), a few contacts per disk; 20 ulp allows Newton's usual excess. (The
        // issue's 1e-14/Δφ lies below this floor here: ~27 ulp(1)/Δφ at L = 15.)
        EXPECT_LE(s.max_force, 20 * ulp_of_edge(p)) << "alpha " << alpha;
        EXPECT_GE(s.n_contacts, s.isostatic_contacts);
        const double distance = independent_distance(p, alpha, 1e-3 * o.delta_phi);
        // A centred difference over 1e-3 of Δφ is off the tangent by g‴h²/6 relative to g′. For
        // Hertz, contacts with overlaps δ ≪ Δφ make g curve on their own scale (measured with
        // the library's former ±1e-2 differences: 2.2e-4 for α = 1.5, < 1e-4 for α = 1);
        // the route's own tolerance on Δφ, 1e-3, is the bound that matters to a user.
        EXPECT_NEAR(distance / p.parameters.delta_phi, 1.0, 1e-3) << "alpha " << alpha;
        // The route stops within delta_phi_tolerance (1e-3) or, where one contact flips the
        // tangent between two networks on either side of the target, at the better of them;
        // at N = 256 one contact moves φ_J by ~1/N of the distance, so 2 % bounds it.
        EXPECT_NEAR(p.parameters.delta_phi / o.delta_phi, 1.0, 2e-2) << "alpha " << alpha;
    }
}

// Where the large-N route's tangent moves stop short of the tolerance, a state whose Δφ is
// off the target by more than delta_phi_acceptance is a failure, not a packing at another Δφ:
// with a tolerance and an acceptance of 1e-15 (no move lands within rounding of the target)
// the run of the test above must end in a numerical error naming the Δφ it reached.
TEST(Jamming, TangentRouteRefusesAStateAtAnotherDeltaPhi) {
    JammingOptions o;
    o.n = 256;
    o.delta_phi = 1e-2;
    o.seed = 2;
    o.large_n = 100;
    o.delta_phi_tolerance = 1e-15;
    o.delta_phi_acceptance = 1e-15;
    try {
        (void)make_jammed_packing(o);
        ADD_FAILURE() << "a state off the target by more than the acceptance was returned";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::numerical) << e.what();
        EXPECT_NE(std::string(e.what()).find("large-N route reached delta_phi"), std::string::npos) << e.what();
    }
}

// The aimed start of the large-N route (JammingOptions::aimed_start_n: a pilot packing, a
// partial quench, a move to the aimed φ), run at N = 2000 with a pilot of 500 disks by
// lowering the thresholds. It must run at Δφ = 1e-2 and not at Δφ = 2e-3 (below a quarter of
// the quench's distance from onset, ~1.5e-2 at φ = 0.86), and what it ends with must pass
// the checks of the quench route's packings: balance at the floor, the recorded Δφ that of
// an independent tangent of the final packing, and that Δφ the target.
TEST(Jamming, AimedStartReachesTheTargetAndRecordsItsTangent) {
    for (double alpha : {1.0, 1.5}) {
        for (double dphi : {1e-2, 2e-3}) {
            JammingOptions o;
            o.n = 2000;
            o.delta_phi = dphi;
            o.alpha = alpha;
            o.seed = 3;
            o.large_n = 100;
            o.aimed_start_n = 1000;
            o.pilot_n = 500;
            JammingReport report;
            const Packing p = make_jammed_packing(o, &report);
            EXPECT_EQ(report.aimed_start, dphi == 1e-2) << "alpha " << alpha << " dphi " << dphi;
            const PairLaw law{alpha, Sides::single, 1.0};
            const PackingSummary s = summarize(p, law);
            // The floor as in the test above (k ≤ 1, a few contacts per disk, Newton's excess).
            EXPECT_LE(s.max_force, 20 * ulp_of_edge(p)) << "alpha " << alpha << " dphi " << dphi;
            EXPECT_GE(s.n_contacts, s.isostatic_contacts);
            // Tolerances and their reasons as in the test above; at N = 2000 one contact moves
            // φ_J by ~1/N of the distance, so the best of two alternating networks is within
            // 5e-3 of the target.
            const double distance = independent_distance(p, alpha, 1e-3 * dphi);
            EXPECT_NEAR(distance / p.parameters.delta_phi, 1.0, 1e-3) << "alpha " << alpha << " dphi " << dphi;
            EXPECT_NEAR(p.parameters.delta_phi / dphi, 1.0, 5e-3) << "alpha " << alpha << " dphi " << dphi;
        }
    }
}

// make_packing_at_pressure(): the virial pressure (summarize()'s own pair sum) is the target
// to 1e-8 relative (the continuation stops at 1e-9; the final polish moves positions at the
// rounding floor only), the packing is balanced as the Δφ packings are, and the Δφ it
// records is its own tangent's (as the large-N route records).
TEST(Jamming, PackingAtPressureHasThatPressureAndBalance) {
    for (double alpha : {1.0, 1.5}) {
        for (double pressure : {1e-5, 1e-3}) {
            JammingOptions o;
            o.n = 128;
            o.alpha = alpha;
            o.seed = 4;
            const Packing p = make_packing_at_pressure(o, pressure);
            const PairLaw law{alpha, Sides::single, 1.0};
            const PackingSummary s = summarize(p, law);
            EXPECT_NEAR(s.pressure / pressure, 1.0, 1e-8) << "alpha " << alpha << " P " << pressure;
            ASSERT_GT(s.delta_phi, 0.0);
            EXPECT_NEAR(s.phi - s.phi_j, s.delta_phi, 1e-12);
            EXPECT_LE(s.max_force_residual, 1e-14 / s.delta_phi) << "alpha " << alpha << " P " << pressure;
            EXPECT_GE(s.n_contacts, s.isostatic_contacts);
        }
    }
}

// The physics that links the two routes: Δφ ∝ P^(1/α) over P = 1e-6 … 1e-2 (linear) and
// the same Δφ range for Hertz, exponent within 0.05 (the bound for P ∝ Δφ^α,
// ensemble of 3 seeds per point at N = 64: prefactor fluctuations ~10 %).
TEST(Jamming, PackingAtPressureDeltaPhiScalesAsPressureToOneOverAlpha) {
    for (double alpha : {1.0, 1.5}) {
        std::vector<double> x, y;
        for (double g : {1e-6, 1e-5, 1e-4, 1e-3, 1e-2}) {  // g = P^(1/α), ~0.3 Δφ
            const double pressure = std::pow(g, alpha);
            double mean = 0;
            for (std::uint64_t seed : {1, 2, 3}) {
                JammingOptions o;
                o.n = 64;
                o.alpha = alpha;
                o.seed = seed;
                mean += make_packing_at_pressure(o, pressure).parameters.delta_phi / 3;
            }
            x.push_back(pressure);
            y.push_back(mean);
        }
        EXPECT_NEAR(log_slope(x, y), 1.0 / alpha, 0.05 / alpha) << "alpha " << alpha;
    }
}

TEST(Jamming, PackingAtPressureRejectsBadPressure) {
    JammingOptions o;
    o.n = 32;
    for (double pressure : {0.0, -1e-3, 2.0, std::nan(""), double(INFINITY)})
        EXPECT_THROW(make_packing_at_pressure(o, pressure), Error) << pressure;
}

// The protocol on T = 1, 2, 3 threads (MinimizeOptions::threads; the 64 disks forced threaded):
// the same T twice gives the same packing bit for bit. Across T the FIRE trajectories differ
// in the last bits of the force sums; every T must still reach the same jammed state to the
// precision of the minimization: the same φ to 1e-12, and the non-rattlers' positions, up to
// a rigid translation (free in a periodic box), to 1e-11 (the Newton polish leaves forces at
// the rounding floor, ~1e-16 of ⟨|F|⟩ ~ 1e-3, against the softest stiffness ω₁² ≳ 1e-4 of
// a 64-disk packing at Δφ = 1e-3: ~1e-15, which is what T = 2 and 3 give).
TEST(Jamming, ReproducibleForAThreadCount) {
    const detail::ThreadedFromOverride any_size(1);
    auto make_on = [](unsigned threads) {
        JammingOptions o;
        o.n = 64;
        o.delta_phi = 1e-3;
        o.seed = 3;
        o.minimize.threads = threads;
        return make_jammed_packing(o);
    };
    const Packing one = make_on(1);
    for (unsigned t : {1u, 2u, 3u}) {
        const Packing a = make_on(t), b = make_on(t);
        EXPECT_EQ(a.position, b.position) << "T " << t;
        EXPECT_EQ(a.box.edges, b.box.edges) << "T " << t;
        ASSERT_EQ(a.size(), one.size());
        EXPECT_NEAR(a.packing_fraction(), one.packing_fraction(), 1e-12) << "T " << t;
        // Non-rattler displacements from the T = 1 packing, less their mean (a rigid
        // translation, free in a periodic box); rattlers are free in their cages.
        EXPECT_EQ(a.rattler, one.rattler) << "T " << t;
        std::vector<double> d(a.position.size());
        double mean[2] = {0, 0}, count = 0;
        for (std::size_t k = 0; k < a.position.size(); ++k) {
            const double edge = a.box.edges[k % 2];
            d[k] = a.position[k] - one.position[k];
            d[k] -= edge * std::nearbyint(d[k] / edge);
            if (!one.rattler[k / 2]) mean[k % 2] += d[k];
            count += (!one.rattler[k / 2] && k % 2 == 0) ? 1 : 0;
        }
        double err = 0;
        for (std::size_t k = 0; k < a.position.size(); ++k)
            if (!one.rattler[k / 2]) err = std::max(err, std::abs(d[k] - mean[k % 2] / count));
        EXPECT_LT(err, 1e-11) << "T " << t;
    }
}

// network_difference counts |A △ B| / |A ∪ B| over contacts between non-rattlers: checked
// on edits whose answer is known by counting, and against same_network on re-minimized
// pairs (0 exactly when the contact sets agree).
TEST(Jamming, NetworkDifferenceCountsChangedContacts) {
    const Packing a = make(64, 1e-3, 3);
    EXPECT_EQ(network_difference(a, a), 0.0);
    std::size_t core = 0, first_core = a.contacts.size();
    for (std::size_t k = 0; k < a.contacts.size(); ++k)
        if (!a.rattler[a.contacts[k][0]] && !a.rattler[a.contacts[k][1]]) {
            if (first_core == a.contacts.size()) first_core = k;
            ++core;
        }
    ASSERT_GT(core, 10u);
    Packing b = a;  // one contact removed: 1 of |A ∪ B| = core
    b.contacts.erase(b.contacts.begin() + std::ptrdiff_t(first_core));
    EXPECT_DOUBLE_EQ(network_difference(a, b), 1.0 / double(core));
    EXPECT_DOUBLE_EQ(network_difference(b, a), 1.0 / double(core));
    // ... and one new contact between non-rattlers that were not in contact: 2 of core + 1
    std::uint32_t i = 0, j = 1;
    auto touching = [&](std::uint32_t x, std::uint32_t y) {
        for (const Contact& c : a.contacts)
            if ((c[0] == x && c[1] == y) || (c[0] == y && c[1] == x)) return true;
        return false;
    };
    for (bool found = false; !found; ++j) {
        if (j == a.size()) j = ++i + 1;
        found = !a.rattler[i] && !a.rattler[j] && !touching(i, j);
        if (found) b.contacts.push_back({j, i});  // the order of a pair does not matter
    }
    EXPECT_DOUBLE_EQ(network_difference(a, b), 2.0 / double(core + 1));
    // Hertz re-minimization at the same phi: a difference of 0 is exactly an unchanged
    // contact set (same_network also needs the same rattlers).
    for (std::uint64_t seed : {1, 2, 3, 4}) {
        const Packing lin = make(64, 1e-2, seed);
        bool identical = false;
        const Packing hz = reminimize_with_law(lin, PairLaw{1.5}, &identical);
        const double d = network_difference(lin, hz);
        EXPECT_GE(d, 0.0);
        EXPECT_LE(d, 1.0);
        if (identical) EXPECT_EQ(d, 0.0) << seed;
        if (d > 0) EXPECT_FALSE(identical) << seed;
    }
    Packing small = a;
    small.diameter.pop_back();
    EXPECT_THROW(network_difference(a, small), Error);
}
