#pragma once
// Internal: the last step of a polish at the rounding floor, a search over the roundings of
// the positions to neighbouring doubles.
#include <cstddef>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// Outcome of search_rounding().
struct RoundingSearchResult {
    std::size_t moves = 0;        ///< one-ulp moves accepted
    double max_force_before = 0;  ///< max |Σ_j F_ij| over mobile non-rattlers, on entry
    double max_force_after = 0;   ///< the same at the end (≤ max_force_before)
};

/// At the rounding floor no Newton step lowers the force residual any more: each lands on
/// another rounding of the same minimum. This greedy search then moves single coordinates by
/// one ulp: at every step it takes the disk with the largest net force among the mobile
/// non-rattlers, tries the eight one-ulp moves (x, y, diagonal) of that disk and of each of its
/// contacts, and accepts the move that lowers the largest net force among the disks it changes
/// the most, provided that this is below the current maximum; it stops where no such move
/// exists or after \p max_moves moves. The maximum never increases. Contacts are those within
/// σ_ij at entry (one ulp opens or closes none at the floor); the forces are the law's pair
/// forces, as summarize() evaluates them. Periodic or open box; fixed disks are not moved.
RoundingSearchResult search_rounding(Packing& packing, const PairLaw& law, std::size_t max_moves);

}  // namespace jamvib::detail
