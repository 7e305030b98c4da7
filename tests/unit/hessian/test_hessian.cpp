// The exact Hessian against central finite differences of the analytic forces, for both laws
// and both sidednesses; the unstressed form against the stressed one minus the tension term.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "jamvib/analysis.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/jamming.hpp"

using namespace jamvib;

namespace {

Packing perturbed_packing(std::uint64_t seed) {
    // Random bidisperse disks at φ = 0.9 with the network refreshed: many overlaps, no
    // minimization needed (the Hessian is exact everywhere, not only at minima). A small
    // random displacement afterwards stretches some network springs, so double-sided pairs
    // are attractive as well as compressed.
    Packing p;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    double area = 0;
    for (int i = 0; i < 32; ++i) {
        p.diameter.push_back(i % 2 ? 1.4 : 1.0);
        area += M_PI * p.diameter.back() * p.diameter.back() / 4;
    }
    const double l = std::sqrt(area / 0.9);
    p.box.edges = {l, l};
    for (int i = 0; i < 64; ++i) p.position.push_back(l * u(rng));
    p.validate("random packing");
    refresh_network(p);
    std::normal_distribution<double> g(0.0, 2e-3);
    for (double& x : p.position) x += g(rng);
    return p;
}

/// Dense K from the triplets (not mass weighted, all pairs).
std::vector<double> dense_hessian(const Packing& p, const PairLaw& law, bool stressed) {
    HessianOptions h;
    h.stressed = stressed;
    h.mass_weighted = false;
    h.skip_rattlers = false;
    const std::size_t m = 2 * p.size();
    std::vector<double> k(m * m, 0.0);
    for (const Triplet& t : hessian_triplets(p, law, h)) k[std::size_t(t.row) * m + std::size_t(t.col)] += t.value;
    return k;
}

}  // namespace

// Central differences of −F with step h: error ~ h² V‴ plus rounding ε|F|/h ~ 1e-10; a pair
// within h of the single-sided kink at δ = 0 would break this, so the check skips nothing but
// relies on random overlaps being far from 1e-6 (probability ~1e-5 per pair). Tolerance
// 1e-6 · max|K| leaves a wide margin while any wrong term (e.g. a sign of the tension
// block, which is ~1e-2 of V″) would fail by orders of magnitude.
TEST(HessianFiniteDifference, BothLawsBothSides) {
    for (double alpha : {1.0, 1.5})
        for (Sides sides : {Sides::single, Sides::double_sided}) {
            const Packing p = perturbed_packing(7);
            const PairLaw law{alpha, sides, 1.0};
            const std::size_t m = 2 * p.size();
            const std::vector<double> k = dense_hessian(p, law, true);
            ForceField field(p, law, 0.3);
            std::vector<double> x = p.position, fp(m), fm(m);
            const double h = 1e-6;
            double kmax = 0, err = 0;
            for (double v : k) kmax = std::max(kmax, std::abs(v));
            for (std::size_t c = 0; c < m; ++c) {
                x[c] = p.position[c] + h;
                field.compute(x.data(), fp.data());
                x[c] = p.position[c] - h;
                field.compute(x.data(), fm.data());
                x[c] = p.position[c];
                for (std::size_t r = 0; r < m; ++r)
                    err = std::max(err, std::abs(-(fp[r] - fm[r]) / (2 * h) - k[r * m + c]));
            }
            EXPECT_LT(err, 1e-6 * kmax) << "alpha " << alpha << " sides " << to_string(sides);
            EXPECT_GT(kmax, 0.0);
        }
}

// Unstressed = stressed − (V′/r)(I − n̂n̂ᵀ) per pair, with V′ = −F from the law itself.
TEST(HessianForms, UnstressedDropsTensionOnly) {
    const Packing p = perturbed_packing(9);
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        const PairLaw law{1.5, sides, 1.0};
        HessianOptions s, u;
        u.stressed = false;
        const auto bs = hessian_pair_blocks(p, law, s), bu = hessian_pair_blocks(p, law, u);
        ASSERT_EQ(bs.size(), bu.size());
        ASSERT_GT(bs.size(), 0u);
        std::size_t tension = 0;
        for (std::size_t q = 0; q < bs.size(); ++q) {
            double dx = p.position[2 * bs[q].i] - p.position[2 * bs[q].j];
            double dy = p.position[2 * bs[q].i + 1] - p.position[2 * bs[q].j + 1];
            p.box.minimum_image(dx, dy);
            const double r = std::hypot(dx, dy), nx = dx / r, ny = dy / r;
            const PairTerms t = evaluate_pair(law, r, p.sigma(bs[q].i, bs[q].j));
            const double ten = -t.force / r;
            EXPECT_NEAR(bs[q].xx - bu[q].xx, ten * (1 - nx * nx), 1e-14);
            EXPECT_NEAR(bs[q].xy - bu[q].xy, -ten * nx * ny, 1e-14);
            EXPECT_NEAR(bs[q].yy - bu[q].yy, ten * (1 - ny * ny), 1e-14);
            EXPECT_NEAR(bu[q].xx * bu[q].yy - bu[q].xy * bu[q].xy, 0.0, 1e-12);  // rank one: V″ n̂n̂ᵀ
            tension += ten != 0.0 ? 1 : 0;
        }
        EXPECT_GT(tension, 0u);
    }
}
