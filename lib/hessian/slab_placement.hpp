#pragma once
// Internal: a packing held in slabs (PackingSlab: any split of its disks over the ranks)
// placed in space for the distributed layout. Each rank receives the strips (Strips) its rows
// of K lie in, and the strips beside them as a halo, so that it finds its pairs, checks its
// part of the file's claims and assembles its rows with nothing of size N on any rank.
#include <mpi.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "hessian/hessian_petsc.hpp"
#include "jamvib/packing_slab.hpp"

namespace jamvib::detail {

/// One rank's disks after placement.
struct PlacedDisks {
    /// This rank's disks and their halo, in the whole packing's box: disks
    /// [0, layout.local_blocks()) are this rank's blocks in block order; contacts are the
    /// network's pairs (each image once) with at least one disk this rank owns, in this
    /// packing's indices, and rattler flags are the network's.
    Packing packing;
    std::vector<std::uint32_t> global;  ///< [packing.size()] index in the whole packing
    std::vector<std::int64_t> block;    ///< [packing.size()] block (−1: fixed or rattler)
    std::vector<char> owned;            ///< [packing.size()] owned by this rank (each disk on one rank)
    /// The layout: n_blocks, this rank's block range, owned_disks by whole-packing index;
    /// disk_of_block stays empty.
    DofLayout layout;
    std::int64_t strips = 1;  ///< number of strips (Strips::count) of the placement
};

/// Places \p slab on \p comm (collective) and checks what the file behind it claims about
/// neighbours, as read_packing does (\p source names it in messages): no pile of disks, no two
/// coincident, the network against the geometry (if given) and the rattler flags against the
/// network (if given; found from it otherwise). A failure on any rank is thrown on all.
/// \p comm spans MPI_COMM_WORLD's ranks (PETSC_COMM_WORLD): failures are agreed over those.
PlacedDisks place_slab(const PackingSlab& slab, const std::string& source, MPI_Comm comm);

/// K assembled on \p comm from the placed disks (this rank's rows), which are then released.
DistributedHessian assemble_placed(PlacedDisks&& placed, const PairLaw& law, const HessianOptions& options,
                                   MPI_Comm comm);

/// The interacting pairs of the placed disks under \p law (law_pairs; those with a rattler
/// left out where \p skip_rattlers), each counted once over \p comm, and of those the pairs
/// of two disks with rows (collective): what plan_spectrum counts of a whole packing.
std::array<double, 2> count_pairs(const PlacedDisks& placed, const PairLaw& law, bool skip_rattlers, MPI_Comm comm);

/// The whole packing on every rank of \p comm from the placed disks (collective), with the
/// network and rattler flags the placement checked or found: for the replicated layout, which
/// holds it whole anyway.
Packing gather_placed(const PlacedDisks& placed, MPI_Comm comm);

}  // namespace jamvib::detail
