#pragma once
// Internal: a fill-reducing elimination order for a matrix of 2 × 2 blocks (one block per
// disk), found on the graph of the blocks: METIS nested dissection through CHOLMOD's
// interface to it. Shared by SparseCholesky (one rank) and MumpsCholesky (whose MUMPS build
// may have no METIS of its own).
#include <vector>

namespace jamvib::detail {

/// METIS nested dissection of a symmetric graph of \p blocks nodes given by its strict lower
/// triangle: the neighbours r > b of node b are rows[start[b] .. start[b + 1]), sorted.
/// Returns the node order (order[k] = the k-th node eliminated), or empty if METIS failed.
std::vector<int> nested_dissection_order(int blocks, const std::vector<int>& start, const std::vector<int>& rows);

/// The order of the unknowns (block b = unknowns 2b, 2b + 1) that eliminates the blocks in
/// \p block_order, each block's two unknowns together.
std::vector<int> unknowns_of_blocks(const std::vector<int>& block_order);

}  // namespace jamvib::detail
