#pragma once
/// \file neighbors.hpp
/// O(N) neighbour search: a cell list builds a Verlet list of candidate pairs with
/// r < σ_ij + skin; the list stays valid until some disk has moved half the skin.
#include <cstdint>
#include <vector>

#include "jamvib/packing.hpp"

namespace jamvib {

/// A pair of particle indices (i < j) that may interact, with the periodic image of j:
/// the separation is ξ_i − ξ_j + (sx L_x, sy L_y). Boxes smaller than twice the cutoff
/// (e.g. N = 4) can hold two images of the same pair. Shifts stay valid while the list
/// is valid, because positions are not wrapped between rebuilds.
struct Pair {
    std::uint32_t i, j;
    std::int16_t sx = 0, sy = 0;
};

/// A Verlet list for a packing's current positions.
class NeighborList {
public:
    /// \p skin (length units, ≥ 0) is added to σ_ij when collecting pairs.
    explicit NeighborList(double skin = 0.3) : skin_(skin) {}

    /// Rebuilds from \p position ([2N] interleaved) with the packing's box and diameters.
    /// Cost O(N): cell list with cells at least max σ_ij + skin wide.
    void build(const Packing& packing, const double* position);
    /// True if some disk moved more than skin/2 since the last build (or never built).
    [[nodiscard]] bool needs_rebuild(const Packing& packing, const double* position) const;
    /// Rebuilds if needed; returns true if it rebuilt.
    bool update(const Packing& packing, const double* position);

    [[nodiscard]] const std::vector<Pair>& pairs() const noexcept { return pairs_; }
    [[nodiscard]] double skin() const noexcept { return skin_; }
    [[nodiscard]] std::size_t rebuild_count() const noexcept { return rebuilds_; }

private:
    double skin_;
    std::vector<Pair> pairs_;
    std::vector<double> reference_;
    std::size_t rebuilds_ = 0;
};

/// The reference contact network (Packing::contacts) as pairs with periodic images: the
/// minimum image, or, where a pair is listed k > 1 times (two images in contact in a box
/// smaller than twice the contact distance, e.g. N = 4), its k nearest images.
std::vector<Pair> network_pairs(const Packing& packing, const double* position);

/// All pairs with r < σ_ij + extra for the packing's positions (cell list, O(N)).
std::vector<Pair> find_pairs(const Packing& packing, const double* position, double extra);

/// The number of candidate pairs find_pairs(packing, position, extra) examines, counted in
/// O(N) time and memory without building any list: an upper bound on the pairs it returns
/// (and on its time and memory). Readers of untrusted packings compare it with what a packing
/// of that size can hold before searching: disks piled on top of each other make it grow as N².
double pair_candidates(const Packing& packing, const double* position, double extra);

/// The pairs a law of sidedness \p sides acts on at the packing's positions: the reference
/// network (network_pairs) for a double-sided law, every pair within contact (find_pairs with
/// no extra) for a single-sided one.
std::vector<Pair> law_pairs(const Packing& packing, Sides sides);

}  // namespace jamvib
