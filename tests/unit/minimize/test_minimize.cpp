// minimize() (lib/minimize/minimize.cpp): the rattlers are relaxed with the core held, on the
// sub-packing within reach of them or, when one moves beyond that reach, on the whole packing.
// Both routes must free the rattler and leave the core where Newton balanced it.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "jamvib/analysis.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"

using namespace jamvib;

namespace {

// A jammed packing with one extra disk of diameter 0.1 (it fits the voids between three
// unit disks, 0.155) at centre distance `depth` (in contact distances) from a core disk, in a
// direction where it overlaps that disk alone: a rattler with one contact. The smallest
// diameter is then 0.1, so the reach is 0.05.
Packing with_inserted_rattler(double depth, std::size_t* inserted) {
    JammingOptions o;
    o.n = 64;
    o.delta_phi = 1e-3;
    o.seed = 4;
    Packing p = make_jammed_packing(o);
    const PairLaw law{1.0, Sides::single, 1.0};
    const std::size_t n = p.size();
    // Try hosts and directions until the new disk overlaps its host and nothing else.
    for (std::size_t host = 0; host < n; ++host) {
        if (p.rattler[host]) continue;
        for (int k = 0; k < 16; ++k) {
            const double angle = 2.0 * std::numbers::pi * k / 16.0;
            Packing q = p;
            const double sigma = 0.5 * (q.diameter[host] + 0.1);
            q.position.push_back(q.position[2 * host] + depth * sigma * std::cos(angle));
            q.position.push_back(q.position[2 * host + 1] + depth * sigma * std::sin(angle));
            q.diameter.push_back(0.1);
            q.mass.push_back(1.0);
            q.species.push_back(0);
            q.fixed.push_back(0);
            q.rattler.push_back(0);
            q.wrap_positions();
            refresh_network(q);
            std::size_t contacts = 0;
            for (const Contact& c : q.contacts) contacts += std::size_t(c[0]) == n || std::size_t(c[1]) == n;
            if (contacts == 1 && q.rattler[n] && summarize(q, law).n_rattlers == summarize(p, law).n_rattlers + 1) {
                *inserted = n;
                return q;
            }
        }
    }
    ADD_FAILURE() << "no place for a rattler found";
    return p;
}

}  // namespace

// depth 0.95 of contact: the rattler frees itself within the reach (it moves ≥ 0.05 σ ≈ 0.03);
// depth 0.2: it must move ≥ 0.8 σ ≈ 0.44, beyond the reach, so the relaxation is
// repeated on the whole packing. Newton-only minimization: the core starts balanced (the
// extra disk is a rattler, whose forces Newton does not see), so only the rattler moves.
// Tolerances: the rattler's force is relaxed to FIRE's target (1e-3 of the minimizer's 1e-13,
// relative to ⟨|F|⟩, or the floor); the core is held, so it moves only by the final wrap
// into the box (a few ulp(L) ~ 1e-15; 1e-12 allows it and catches any relaxation, whose
// displacements would be ≥ the rattler's forces / k ~ 1e-4).
TEST(Minimize, RattlersAreFreedWithTheCoreHeldNearAndBeyondTheReach) {
    for (double depth : {0.95, 0.2}) {
        std::size_t r = 0;
        const Packing start = with_inserted_rattler(depth, &r);
        ASSERT_EQ(start.size(), 65u);
        Packing p = start;
        MinimizeOptions mo;
        mo.newton_only = true;
        minimize(p, PairLaw{1.0, Sides::single, 1.0}, mo);
        const double moved =
            std::hypot(p.position[2 * r] - start.position[2 * r], p.position[2 * r + 1] - start.position[2 * r + 1]);
        // Which route ran: within the reach (0.05) for the shallow overlap, beyond it for the deep one.
        if (depth > 0.5) EXPECT_LT(moved, 0.05) << depth;
        else EXPECT_GT(moved, 0.05) << depth;
        // No contact left on the rattler: its force is zero, not just small.
        std::size_t contacts = 0;
        for (const Contact& c : p.contacts) contacts += std::size_t(c[0]) == r || std::size_t(c[1]) == r;
        EXPECT_EQ(contacts, 0u) << depth;
        for (std::size_t i = 0; i < start.size(); ++i) {
            if (start.rattler[i]) continue;
            // (positions are wrapped at the end: compare modulo the box)
            for (int d = 0; d < 2; ++d) {
                const double l = p.box.edges[d];
                double delta = std::fmod(p.position[2 * i + d] - start.position[2 * i + d], l);
                if (delta > 0.5 * l) delta -= l;
                if (delta < -0.5 * l) delta += l;
                EXPECT_LE(std::abs(delta), 1e-12) << "core disk " << i << " moved, depth " << depth;
            }
        }
    }
}
