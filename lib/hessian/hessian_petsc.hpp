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

/// Which rows of K are kept and where they live. Disks that are rattlers or fixed have no
/// rows. Kept disks are renumbered in a spatial order (horizontal strips, then x), so that
/// the contiguous row ranges PETSc gives each rank are compact slabs of the box.
struct DofLayout {
    std::size_t n = 0;                            ///< particles in the packing
    std::size_t n_rattlers = 0;                   ///< disks flagged rattler (rows dropped)
    std::size_t n_fixed = 0;                      ///< fixed disks (rows dropped)
    std::vector<std::int64_t> block_of_disk;      ///< [N] global block (= kept disk) index or −1
    std::vector<std::uint32_t> disk_of_block;     ///< [n_blocks]
    std::int64_t n_blocks = 0;                    ///< kept disks; the matrix is 2·n_blocks square
    std::int64_t first_block = 0, end_block = 0;  ///< this rank's rows: blocks [first, end)
    bool translations = false;                    ///< periodic box without fixed disks: 2 rigid translations

    [[nodiscard]] std::int64_t local_blocks() const noexcept { return end_block - first_block; }
};

/// The layout for \p packing on \p comm (every rank holds the whole packing).
DofLayout make_dof_layout(const Packing& packing, MPI_Comm comm);

/// An assembled Hessian with its layout.
struct DistributedHessian {
    DofLayout layout;
    petsc::MatHandle matrix;
    double gershgorin_bound = 0;  ///< max_row Σ|K_rc|, an upper bound on k_max (all ranks)
    std::int64_t nonzeros = 0;    ///< global nonzero count (scalar entries)
};

/// The pair blocks (as hessian_pair_blocks) of the pairs with at least one disk i flagged in
/// \p touches ([N], nonzero = flagged); the others are neither evaluated nor stored.
std::vector<PairBlock> pair_blocks_touching(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                            const std::vector<char>& touches);

/// Assembles K (mass weighted if options.mass_weighted and the packing has masses) on \p comm.
/// Each rank evaluates the pair blocks of the pairs touching its own rows only (the pair list
/// of the replicated packing is found on every rank, then dropped), inserts its own rows,
/// with per-row preallocation counted exactly, so PETSc never reallocates
/// (MAT_NEW_NONZERO_ALLOCATION_ERR stays on and would throw).
DistributedHessian assemble_hessian(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                    MPI_Comm comm);

/// The two rigid translations in the reduced layout, orthonormal (x̂ and ŷ entries ∝ √m_i
/// when mass weighted). Empty if layout.translations is false.
std::vector<petsc::VecHandle> translation_vectors(const Packing& packing, const DistributedHessian& hessian,
                                                  bool mass_weighted);

}  // namespace jamvib::detail
