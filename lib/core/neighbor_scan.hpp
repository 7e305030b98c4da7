#pragma once
// Internal: find_pairs on a caller's thread team (FIRE and MD rebuild their lists on the
// team they already run on, instead of starting threads per rebuild).
#include <vector>

#include "jamvib/neighbors.hpp"

namespace jamvib::detail {

class ThreadTeam;

/// find_pairs(packing, position, extra), the cell rows scanned in the team's parts from
/// 2e4 disks on; the same list, in the same order, for every team size.
std::vector<Pair> find_pairs(const Packing& packing, const double* position, double extra, ThreadTeam& team);

}  // namespace jamvib::detail
