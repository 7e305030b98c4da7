#pragma once
// Internal: one MUMPS factorization of A − σI shared by the ranks of A's communicator,
// called through MUMPS's own interface rather than PETSc's. Two things PETSc's interface
// (3.18) cannot do: hand MUMPS an elimination order of our own (Debian's MUMPS has neither
// METIS nor SCOTCH, and PORD's factor of a contact network has about 1.7 times the entries
// of a METIS nested dissection's), and drop the triples of A − σI once MUMPS has factored
// them. docs/design.md, "Memory per rank and the layout", has the measurements.
#include <mpi.h>
#include <petscmat.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace jamvib::detail {

/// LDLᵀ of A − σI by MUMPS over A's communicator (collective: every member constructs,
/// solves and destroys it together). A is a PETSc AIJ matrix whose rows are split between
/// the ranks without cutting a 2 × 2 block (rows 2b, 2b + 1 on one rank). The elimination
/// order is METIS nested dissection of the blocks' graph, found on MUMPS's host (rank 0) from
/// the pattern every rank sends it (the strict lower triangle of the block graph: about a
/// quarter of A's pattern); the triples are released once the factor holds them.
///
/// \p positive_definite asks for MUMPS's SPD factorization (SYM = 1: no pivoting, no delayed
/// pivots); where it meets a negative pivot anyway (σ above a negative eigenvalue, an unstable
/// packing), the constructor factors again as a general symmetric matrix (SYM = 2, pivoted),
/// so the result never depends on the claim being true. PETSc options -mat_mumps_icntl_<i>
/// and -mat_mumps_cntl_<i> are passed on, except the ones that fix how the matrix, order,
/// right-hand sides and solution are laid out (5, 7, 18, 20, 21, 28). Throws Error
/// (numerical) naming MUMPS's INFOG(1), INFOG(2) when it cannot factor.
class MumpsCholesky {
public:
    MumpsCholesky(Mat A, double sigma, bool positive_definite);
    ~MumpsCholesky();
    MumpsCholesky(const MumpsCholesky&) = delete;
    MumpsCholesky& operator=(const MumpsCholesky&) = delete;

    /// y = (A − σI)⁻¹ x for \p cols columns of this rank's rows (column-major, leading
    /// dimension the local rows); collective.
    void solve(const double* x, double* y, std::size_t cols) const;
    /// Eigenvalues of A below σ: the negative pivots (INFOG(12)).
    [[nodiscard]] std::int64_t negative_count() const { return negative_; }
    /// Entries of the factor (INFOG(29), MUMPS's count after factorization).
    [[nodiscard]] std::int64_t factor_entries() const { return factor_entries_; }
    /// Whether the pivoted SYM = 2 factorization was needed (or asked for).
    [[nodiscard]] bool pivoted() const { return pivoted_; }

private:
    struct Mumps;
    std::unique_ptr<Mumps> m_;
    std::int64_t negative_ = 0, factor_entries_ = 0;
    bool pivoted_ = false;
};

}  // namespace jamvib::detail
