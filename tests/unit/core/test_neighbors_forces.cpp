// Cell lists against brute force, and forces against finite differences of the energy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <set>
#include <tuple>

#include "core/neighbor_scan.hpp"
#include "core/thread_team.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/threads.hpp"

using namespace jamvib;

namespace {
Packing random_packing(std::size_t n, double l, std::uint64_t seed, bool periodic = true) {
    Packing p;
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    p.box.edges = {l, l * 1.1};
    p.box.periodic = periodic;
    for (std::size_t i = 0; i < n; ++i) {
        p.diameter.push_back(i % 2 ? 1.4 : 1.0);
        p.position.push_back(l * u(rng));
        p.position.push_back(1.1 * l * u(rng));
    }
    p.validate("test");
    return p;
}

// All (i, j, image) with |ξ_i − ξ_j + shift| < σ_ij + extra, by brute force over images.
std::set<std::tuple<int, int, int, int>> brute(const Packing& p, double extra) {
    std::set<std::tuple<int, int, int, int>> out;
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j)
            for (int sx = -2; sx <= 2; ++sx)
                for (int sy = -2; sy <= 2; ++sy) {
                    if (!p.box.periodic && (sx || sy)) continue;
                    const double dx = p.position[2 * i] - p.position[2 * j] + sx * p.box.edges[0];
                    const double dy = p.position[2 * i + 1] - p.position[2 * j + 1] + sy * p.box.edges[1];
                    const double c = p.sigma(i, j) + extra;
                    if (dx * dx + dy * dy < c * c) out.insert({int(i), int(j), sx, sy});
                }
    return out;
}

std::set<std::tuple<int, int, int, int>> as_set(const std::vector<Pair>& pairs) {
    std::set<std::tuple<int, int, int, int>> out;
    for (const Pair& q : pairs) out.insert({int(q.i), int(q.j), q.sx, q.sy});
    return out;
}
}  // namespace

TEST(Neighbors, CellListMatchesBruteForce) {
    // Exact set equality: the cell list must find every pair and image, no more.
    for (std::uint64_t seed : {1, 2, 3}) {
        const Packing big = random_packing(400, 20.0, seed);
        EXPECT_EQ(as_set(find_pairs(big, big.position.data(), 0.3)), brute(big, 0.3));
        const Packing open = random_packing(300, 18.0, seed, false);
        EXPECT_EQ(as_set(find_pairs(open, open.position.data(), 0.2)), brute(open, 0.2));
    }
}

TEST(Neighbors, ThreadedScanGivesTheSameListInOrder) {
    // From 2e4 disks the cell rows are scanned in the team's parts; the list must be the
    // one-thread list, element for element (FIRE's trajectories depend on the order), for
    // any team size, and from the public call on the library-wide thread count.
    const Packing big = random_packing(30000, 173.0, 5);
    detail::ThreadTeam serial(1);
    const std::vector<Pair> one = detail::find_pairs(big, big.position.data(), 0.3, serial);
    ASSERT_GT(one.size(), 30000u);
    std::vector<std::vector<Pair>> lists;
    for (unsigned t : {2u, 3u, 7u}) {
        detail::ThreadTeam team(t);
        lists.push_back(detail::find_pairs(big, big.position.data(), 0.3, team));
    }
    set_thread_count(3);
    lists.push_back(find_pairs(big, big.position.data(), 0.3));
    set_thread_count(0);
    for (const std::vector<Pair>& two : lists) {
        ASSERT_EQ(one.size(), two.size());
        for (std::size_t k = 0; k < one.size(); ++k) {
            ASSERT_EQ(one[k].i, two[k].i) << k;
            ASSERT_EQ(one[k].j, two[k].j) << k;
            ASSERT_EQ(one[k].sx, two[k].sx) << k;
            ASSERT_EQ(one[k].sy, two[k].sy) << k;
        }
    }
}

TEST(Neighbors, TinyBoxesFindEveryImage) {
    // N = 4 in a box narrower than two diameters: a disk can overlap two images of another.
    const Packing tiny = random_packing(4, 2.2, 7);
    const auto got = as_set(find_pairs(tiny, tiny.position.data(), 0.0));
    EXPECT_EQ(got, brute(tiny, 0.0));
}

TEST(Neighbors, UnwrappedPositionsGiveTheSamePairs) {
    Packing p = random_packing(300, 16.0, 5);
    const auto wrapped = as_set(find_pairs(p, p.position.data(), 0.1));
    for (std::size_t k = 0; k < p.position.size(); k += 3) p.position[k] += 2 * p.box.edges[k % 2];
    // Shifts change with the unwrapping, so compare the (i, j) pairs and their distances.
    auto strip = [](const std::set<std::tuple<int, int, int, int>>& s) {
        std::multiset<std::pair<int, int>> out;
        for (auto& t : s) out.insert({std::get<0>(t), std::get<1>(t)});
        return out;
    };
    EXPECT_EQ(strip(as_set(find_pairs(p, p.position.data(), 0.1))), strip(wrapped));
}

TEST(Neighbors, PairCandidatesBoundTheListAndCountPiles) {
    // pair_candidates is what the scan examines: never fewer than the pairs it finds.
    for (std::uint64_t seed : {1, 2}) {
        for (const Packing& p :
             {random_packing(400, 20.0, seed), random_packing(300, 18.0, seed, false), random_packing(4, 2.2, seed)}) {
            const double bound = pair_candidates(p, p.position.data(), 0.3);
            EXPECT_GE(bound, double(find_pairs(p, p.position.data(), 0.3).size()));
            EXPECT_LE(bound, 0.5 * double(p.size()) * double(p.size() - 1) * 25.0);
        }
    }
    // Analytic counts. A tiny periodic box (brute force): every pair times the images a
    // cutoff 1.4 + 0.3 reaches in a 2.2 × 2.42 box, (floor(3.4/2.2)+1)(floor(3.4/2.42)+1) = 4.
    const Packing tiny = random_packing(4, 2.2, 3);
    EXPECT_EQ(pair_candidates(tiny, tiny.position.data(), 0.3), 6.0 * 4.0);
    // n disks piled into one cell of a large box: all n(n−1)/2 pairs are candidates, and
    // all are found (each within 0.01 of the others).
    Packing pile = random_packing(1000, 100.0, 4);
    for (std::size_t i = 0; i < pile.size(); ++i) {
        pile.position[2 * i] = 50.0 + 1e-5 * double(i);
        pile.position[2 * i + 1] = 50.0;
    }
    EXPECT_EQ(pair_candidates(pile, pile.position.data(), 0.0), 1000.0 * 999.0 / 2.0);
    EXPECT_EQ(find_pairs(pile, pile.position.data(), 0.0).size(), 1000u * 999u / 2u);
}

TEST(Neighbors, OpenBoxOfFarApartDisksKeepsCellsLinear) {
    // 64 touching pairs spread over 1e6 σ: the cells of an open box used to cover the disks'
    // extent at σ_max per cell (4e11 cells here); capped, the search stays O(N) and exact.
    Packing p;
    p.box.periodic = false;
    for (int k = 0; k < 64; ++k) {
        const double x = 1e6 * double(k % 8) / 7.0, y = 1e6 * double(k / 8) / 7.0;
        p.position.insert(p.position.end(), {x, y, x + 0.9, y});
        p.diameter.insert(p.diameter.end(), {1.0, 1.0});
    }
    p.box.edges = {1e6 + 2.0, 1e6 + 2.0};
    p.validate("test");
    const auto pairs = find_pairs(p, p.position.data(), 0.0);
    ASSERT_EQ(pairs.size(), 64u);
    for (const Pair& q : pairs) EXPECT_EQ(q.j, q.i + 1);
    EXPECT_LE(pair_candidates(p, p.position.data(), 0.0), 4.5 * 128.0 * 128.0 / 1024.0 + 128.0);
}

TEST(Neighbors, VerletListRebuildsOnlyAfterHalfSkin) {
    Packing p = random_packing(200, 15.0, 9);
    NeighborList list(0.4);
    list.build(p, p.position.data());
    std::vector<double> x = p.position;
    x[0] += 0.19;  // below skin/2 = 0.2
    EXPECT_FALSE(list.needs_rebuild(p, x.data()));
    x[0] += 0.02;
    EXPECT_TRUE(list.needs_rebuild(p, x.data()));
}

TEST(Forces, MatchFiniteDifferencesOfEnergy) {
    // Central differences, h = 1e-7 on an overlapped random configuration: truncation
    // ~h² V''' ~ 1e-14, rounding ~ eps·V/h ~ 1e-9·V; 1e-6 absolute on forces of O(0.1).
    for (Sides s : {Sides::single, Sides::double_sided})
        for (double alpha : {1.0, 1.5, 2.0}) {
            Packing p = random_packing(60, 7.5, 11);
            refresh_network(p);  // reference network for the double-sided law
            ForceField field(p, PairLaw{alpha, s, 1.0});
            std::vector<double> f(2 * p.size());
            field.compute(p.position.data(), f.data());
            std::vector<double> x = p.position;
            const double h = 1e-7;
            for (std::size_t k = 0; k < x.size(); k += 7) {
                const double x0 = x[k];
                x[k] = x0 + h;
                const double ep = field.energy(x.data());
                x[k] = x0 - h;
                const double em = field.energy(x.data());
                x[k] = x0;
                EXPECT_NEAR(f[k], -(ep - em) / (2 * h), 1e-6) << "alpha " << alpha << " dof " << k;
            }
        }
}

TEST(Forces, VirialGivesPressureOfAffineCompression) {
    // p = −dV/dA under affine scaling: compare W/(2A) with a finite difference of V(A).
    Packing p = random_packing(80, 9.0, 13);
    const PairLaw law{1.5, Sides::single, 1.0};
    ForceField field(p, law);
    std::vector<double> f(2 * p.size());
    const double w = field.compute(p.position.data(), f.data()).virial;
    const double a0 = p.box.area(), h = 1e-6;
    auto energy_at = [&](double scale) {
        Packing q = p;
        q.scale(scale);
        ForceField fq(q, law);
        return fq.energy(q.position.data());
    };
    const double da = a0 * ((1 + h) * (1 + h) - (1 - h) * (1 - h));
    const double dvda = (energy_at(1 + h) - energy_at(1 - h)) / da;
    // Relative 1e-6: central difference truncation is O(h²) and rounding O(eps/h) ~ 1e-10.
    EXPECT_NEAR(w / (2 * a0), -dvda, 1e-6 * std::abs(dvda));
}
