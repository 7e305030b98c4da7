#pragma once
// Internal: the dynamical matrix as a distributed PETSc matrix (MATAIJ, block size 2),
// each rank assembling the rows of the disks it owns, preallocated exactly. The same code
// runs on one rank. PETSc types stay inside lib/.
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "jamvib/hessian.hpp"
#include "linalg/petsc_handles.hpp"

namespace jamvib::detail {

/// Horizontal strips of equal height, at least 2 σ_max, that order K's rows: a disk's
/// contacts and double-sided bonds (up to 1.5 σ_ij, io.hpp) lie in its own strip or the two
/// next to it (across the boundary of a periodic box), so a rank holding some strips needs
/// only the strips beside them as a halo. In a periodic box y is wrapped into [0, L) first;
/// in an open box the outer strips take everything beyond them.
struct Strips {
    double edge = 1.0;       ///< box height L_y
    double height = 1.0;     ///< L_y / count
    std::int64_t count = 1;  ///< ⌊L_y / 2σ_max⌋, at least 1 and at most 4√N
    bool periodic = true;
    /// The strip of a disk at height \p y.
    [[nodiscard]] std::int64_t of(double y) const noexcept;
};
/// The strips of \p box for disks up to \p max_diameter, \p disks of them in the packing.
Strips make_strips(const Box& box, double max_diameter, std::size_t disks);

/// x wrapped into [0, edge) in a periodic box (unchanged in an open one): the key of the order
/// inside a strip.
double wrapped(double x, double edge, bool periodic) noexcept;

/// Which rows of K are kept and where they live. Disks that are rattlers or fixed have no
/// rows. Kept disks are renumbered in a spatial order (Strips, then x inside a strip, then
/// disk index), so that the contiguous row ranges PETSc gives each rank are compact slabs of
/// the box.
struct DofLayout {
    std::size_t n = 0;                            ///< particles in the packing
    std::size_t n_rattlers = 0;                   ///< disks flagged rattler (rows dropped)
    std::size_t n_fixed = 0;                      ///< fixed disks (rows dropped)
    std::int64_t n_blocks = 0;                    ///< kept disks; the matrix is 2·n_blocks square
    std::int64_t first_block = 0, end_block = 0;  ///< this rank's rows: blocks [first, end)
    bool translations = false;                    ///< periodic box without fixed disks: 2 rigid translations
    /// [local_blocks] the disk of each of this rank's blocks, by its index in the whole packing.
    std::vector<std::uint32_t> owned_disks;
    /// [n_blocks] the disk of every block where the whole packing is known on this rank;
    /// empty where K was assembled from slabs (gathered_disks_of_blocks).
    std::vector<std::uint32_t> disk_of_block;

    [[nodiscard]] std::int64_t local_blocks() const noexcept { return end_block - first_block; }
};

/// The first block of rank \p rank of \p ranks when \p n_blocks are split evenly (the first
/// n_blocks mod ranks ranks take one more); rank = ranks gives n_blocks.
std::int64_t first_block_of_rank(std::int64_t n_blocks, std::int64_t rank, std::int64_t ranks) noexcept;

/// The layout for \p packing on \p comm (every rank holds the whole packing), with the block
/// of every disk (−1: no rows) in \p block_of_disk.
DofLayout make_dof_layout(const Packing& packing, MPI_Comm comm, std::vector<std::int64_t>& block_of_disk);

/// L.disk_of_block, or where it is not held (K from slabs) every rank's owned disks gathered
/// over \p comm in rank order (collective then): for vectors gathered on every rank.
std::vector<std::uint32_t> gathered_disks_of_blocks(const DofLayout& L, MPI_Comm comm);

/// An assembled Hessian with its layout.
struct DistributedHessian {
    DofLayout layout;
    petsc::MatHandle matrix;
    double gershgorin_bound = 0;  ///< max_row Σ|K_rc|, an upper bound on k_max (all ranks)
    std::int64_t nonzeros = 0;    ///< global nonzero count (scalar entries)
    /// [local_blocks] √m of each of this rank's disks where K is mass weighted, else empty.
    std::vector<double> owned_sqrt_mass;
};

/// The pair blocks (as hessian_pair_blocks) of the pairs with at least one disk i flagged in
/// \p touches ([N], nonzero = flagged); the others are neither evaluated nor stored.
std::vector<PairBlock> pair_blocks_touching(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                            const std::vector<char>& touches);

/// What a rank assembles its rows from: \p packing (the whole packing, or this rank's disks
/// with their halo in the same box), the block of each of its disks (−1: no rows, but a
/// fixed or rattler partner still stiffens a kept disk), the disk of \p packing of each of
/// this rank's blocks (\p owned_local, in block order) and the layout.
DistributedHessian assemble_hessian(const Packing& packing, const std::vector<std::int64_t>& block_of_disk,
                                    const std::vector<std::uint32_t>& owned_local, DofLayout layout, const PairLaw& law,
                                    const HessianOptions& options, MPI_Comm comm);

/// Assembles K (mass weighted if options.mass_weighted and the packing has masses) of the
/// whole \p packing, held on every rank, on \p comm. Each rank evaluates the pair blocks of
/// the pairs touching its own rows only (the pair list is found on every rank, then
/// dropped), inserts its own rows, with per-row preallocation counted exactly, so PETSc
/// never reallocates (MAT_NEW_NONZERO_ALLOCATION_ERR stays on and would throw).
DistributedHessian assemble_hessian(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                    MPI_Comm comm);

/// The two rigid translations in the reduced layout, orthonormal (x̂ and ŷ entries ∝ √m_i
/// when mass weighted). Empty if layout.translations is false.
std::vector<petsc::VecHandle> translation_vectors(const DistributedHessian& hessian);

}  // namespace jamvib::detail
