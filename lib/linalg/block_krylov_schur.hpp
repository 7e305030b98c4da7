#pragma once
// Internal: block Krylov–Schur for the eigenvalues of largest magnitude of a symmetric
// operator, here the shift-and-invert operator (K − σI)⁻¹ applied to blocks of vectors.
//
// Why a block method beside SLEPc's Krylov–Schur: SLEPc's time for the lowest modes of a
// large K goes mostly to Gram–Schmidt one vector at a time (dgemv over the basis, memory
// bound) and to single-vector triangular solves; on blocks the same Gram–Schmidt is dgemm
// and the supernodal solves read the factor once per block (docs/design.md, "Block
// Krylov–Schur"; jamvib-bench-spectrum --lowest 100 against the same with -jamvib_block 0).
#include <mpi.h>

#include <Eigen/Dense>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace jamvib::detail {

/// A symmetric linear operator applied to blocks of column vectors.
class BlockOperator {
public:
    virtual ~BlockOperator() = default;
    [[nodiscard]] virtual std::size_t rows() const = 0;
    /// y = A x for \p cols columns, column-major with leading dimension rows(); x and y do
    /// not overlap.
    virtual void apply(const double* x, double* y, std::size_t cols) = 0;
};

struct BlockKrylovSchurOptions {
    std::size_t want = 1;  ///< eigenpairs of largest |θ| to return
    /// Of those, how many (the largest |θ|) must converge; 0: all `want`. The rest are kept in
    /// the basis as a margin (a slice's neighbours) and returned unconverged.
    std::size_t converge = 0;
    std::size_t block = 16;    ///< columns per application of the operator
    std::size_t basis = 0;     ///< largest basis (0: max(2·want, want + 6·block))
    double tolerance = 1e-12;  ///< converged when ‖A y − θ y‖ ≤ tolerance · |θ|
    std::size_t max_restarts = 500;
    std::uint64_t seed = 1;  ///< of the random start block
    /// The ranks that each hold a contiguous block of the basis's rows, in rank order (the
    /// operator's rows() and the deflation's rows are this rank's share; every projection is
    /// summed over comm, the small projected problem is solved identically on every rank).
    /// MPI_COMM_SELF: all rows here.
    MPI_Comm comm = MPI_COMM_SELF;
};

struct BlockKrylovSchurResult {
    Eigen::VectorXd values;              ///< [want] θ, by descending |θ|
    Eigen::MatrixXd vectors;             ///< rows × want, orthonormal, orthogonal to the deflation
    Eigen::VectorXd residual_estimates;  ///< [want] ‖A y − θ y‖ from the Krylov relation
    std::size_t applications = 0;        ///< columns the operator was applied to
    std::size_t restarts = 0;
};

/// An operator that one rank can apply whole (\p whole, on every rank of \p comm: a
/// replicated sparse factor) presented row-split for a basis distributed over \p comm: rank
/// r holds rows [first_row(), first_row() + rows()), as even as possible. In an application
/// each rank receives the full rows of its share of the block's columns, applies \p whole
/// to them and sends every rank its rows of the results: two all-to-alls of rows × cols
/// values in all, 2 rows × cols / P of workspace per rank.
class RowSplitOperator final : public BlockOperator {
public:
    /// \p granule: rows that stay together on one rank (2: a disk's two coordinates).
    RowSplitOperator(BlockOperator& whole, MPI_Comm comm, std::size_t granule = 1);
    [[nodiscard]] std::size_t rows() const override { return offsets_[rank_ + 1] - offsets_[rank_]; }
    [[nodiscard]] std::size_t first_row() const { return offsets_[rank_]; }
    void apply(const double* x, double* y, std::size_t cols) override;

private:
    BlockOperator& whole_;
    MPI_Comm comm_;
    std::size_t rank_ = 0, ranks_ = 1;
    std::vector<std::size_t> offsets_;  ///< [ranks + 1] first row of each rank
    std::vector<double> x_, y_;         ///< this rank's full columns (and the exchange buffers)
};

/// The basis (columns) block_krylov_schur uses for \p options; it needs rows − d ≥ basis +
/// block, so callers with smaller problems use another solver.
[[nodiscard]] std::size_t block_krylov_schur_basis(const BlockKrylovSchurOptions& options);

/// A smaller basis, max(want + 4 block, ⌈1.5 want⌉), for a caller that runs where memory is
/// short (the distributed layout): more restarts for about a fifth fewer columns at the wanted
/// counts users ask for (docs/design.md, "Memory per rank and the layout").
[[nodiscard]] std::size_t lean_block_krylov_schur_basis(std::size_t want, std::size_t block);

/// The options.want eigenpairs of \p op of largest |θ|, with the orthonormal columns of
/// \p deflation (rows × d, may be empty) kept out of the basis. Thick-restart block Lanczos
/// with full reorthogonalization (a local and a full classical Gram–Schmidt pass on blocks, Householder
/// QR within a block): T V = V S + V_b E with S the projected matrix, restarted on the
/// Ritz vectors of largest |θ|. Needs rows − d ≥ basis + block (rows summed over
/// options.comm). Collective over options.comm; the vectors returned are this rank's rows.
/// Throws jamvib::Error (numerical) on every rank when max_restarts pass without convergence.
BlockKrylovSchurResult block_krylov_schur(BlockOperator& op, const Eigen::MatrixXd& deflation,
                                          const BlockKrylovSchurOptions& options);

}  // namespace jamvib::detail
