#include <algorithm>
#include <cmath>

#include "../core/pair_kernel.hpp"
#include "hessian/hessian_petsc.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/neighbors.hpp"

namespace jamvib {

namespace {

/// The pair blocks of the pairs accepted by \p keep(i, j), evaluated only for those.
template <typename Keep>
std::vector<PairBlock> pair_blocks_if(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                      Keep keep) {
    law.validate();
    const std::vector<Pair> pairs = law_pairs(packing, law.sides);
    const double lx = packing.box.edges[0], ly = packing.box.edges[1];
    const bool has_rattlers = packing.rattler.size() == packing.size();
    auto wanted = [&](const Pair& p) {
        if (options.skip_rattlers && has_rattlers && (packing.rattler[p.i] || packing.rattler[p.j])) return false;
        return keep(p.i, p.j);
    };
    // Counted first: one allocation of the kept blocks, not a doubling vector (or one sized
    // for every pair where a rank keeps its own rows' share).
    std::vector<PairBlock> blocks;
    blocks.reserve(std::size_t(std::count_if(pairs.begin(), pairs.end(), wanted)));
    for (const Pair& p : pairs) {
        if (!wanted(p)) continue;
        const double dx = packing.position[2 * p.i] - packing.position[2 * p.j] + p.sx * lx;
        const double dy = packing.position[2 * p.i + 1] - packing.position[2 * p.j + 1] + p.sy * ly;
        const double r = std::sqrt(dx * dx + dy * dy);
        const PairTerms t = evaluate_pair(law, r, packing.sigma(p.i, p.j));
        if (t.energy == 0.0 && t.stiffness == 0.0 && t.force == 0.0) continue;
        const double nx = dx / r, ny = dy / r;
        // V″ n̂n̂ᵀ + (V′/r)(I − n̂n̂ᵀ) with V′ = −force.
        const double tension = options.stressed ? -t.force / r : 0.0;
        blocks.push_back({p.i, p.j, t.stiffness * nx * nx + tension * (1.0 - nx * nx),
                          (t.stiffness - tension) * nx * ny, t.stiffness * ny * ny + tension * (1.0 - ny * ny)});
    }
    return blocks;
}

}  // namespace

std::vector<PairBlock> hessian_pair_blocks(const Packing& packing, const PairLaw& law, const HessianOptions& options) {
    return pair_blocks_if(packing, law, options, [](std::uint32_t, std::uint32_t) { return true; });
}

namespace detail {

std::vector<PairBlock> pair_blocks_touching(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                            const std::vector<char>& touches) {
    return pair_blocks_if(packing, law, options,
                          [&](std::uint32_t i, std::uint32_t j) { return touches[i] != 0 || touches[j] != 0; });
}

}  // namespace detail

std::vector<Triplet> hessian_triplets(const Packing& packing, const PairLaw& law, const HessianOptions& options) {
    const auto blocks = hessian_pair_blocks(packing, law, options);
    std::vector<Triplet> t;
    t.reserve(16 * blocks.size());
    const bool weighted = options.mass_weighted && packing.mass.size() == packing.size();
    for (const PairBlock& b : blocks) {
        const double k[2][2] = {{b.xx, b.xy}, {b.xy, b.yy}};
        const double mi = weighted ? packing.mass[b.i] : 1.0, mj = weighted ? packing.mass[b.j] : 1.0;
        const double wii = 1.0 / mi, wjj = 1.0 / mj, wij = 1.0 / std::sqrt(mi * mj);
        for (int a = 0; a < 2; ++a)
            for (int c = 0; c < 2; ++c) {
                const std::int64_t ri = 2 * std::int64_t(b.i) + a, rj = 2 * std::int64_t(b.j) + a;
                const std::int64_t ci = 2 * std::int64_t(b.i) + c, cj = 2 * std::int64_t(b.j) + c;
                t.push_back({ri, ci, k[a][c] * wii});
                t.push_back({rj, cj, k[a][c] * wjj});
                t.push_back({ri, cj, -k[a][c] * wij});
                t.push_back({rj, ci, -k[a][c] * wij});
            }
    }
    return t;
}

}  // namespace jamvib
