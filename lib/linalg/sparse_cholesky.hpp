#pragma once
// Internal: the sparse Cholesky factorization behind Newton's steps on the core and the
// pressure's linear response. factorize() fails exactly when the matrix is not positive
// definite, which is the rigidity test.
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <cstdint>
#include <memory>
#include <vector>

namespace jamvib::detail {

/// LLᵀ (or LDLᵀ) of a symmetric matrix given by its lower triangle. Small systems: Eigen's
/// simplicial LDLᵀ (no setup cost). From `supernodal_from` unknowns: CHOLMOD's supernodal
/// LLᵀ (BLAS-3) with a fill-reducing ordering that is kept from one pattern to the next.
/// (The crossover, near 2e4 unknowns, is stated in docs/design.md, "Sparse Cholesky with a
/// kept ordering".)
///
/// Newton's Hessians change pattern at almost every step near onset (a contact opens or
/// closes), and a fresh nested-dissection ordering of the whole matrix (CHOLMOD's default,
/// AMD or METIS) costs more than half of a large Newton step. Here the ordering is
/// METIS on the graph of the disks (one node per pair of unknowns, a quarter of the
/// matrix's entries), and a later pattern reuses it: unknowns keep their order by `keys`
/// (a stable name per unknown, e.g. the coordinate index 2i + d), new ones go last, and
/// only the symbolic analysis is redone. Where that ordering has drifted (the factor grew
/// by more than 10 % over the one its fresh ordering gave) it is ordered afresh.
///
/// Owns its CHOLMOD workspace and factor (not copyable, not movable: it lives in one solve).
class SparseCholesky {
public:
    using Matrix = Eigen::SparseMatrix<double>;
    static constexpr Eigen::Index supernodal_from = 20000;

    SparseCholesky();
    ~SparseCholesky();
    SparseCholesky(const SparseCholesky&) = delete;
    SparseCholesky& operator=(const SparseCholesky&) = delete;

    /// Symbolic analysis of the pattern of \p lower (lower triangle, compressed). keys[k]
    /// names unknown k; unknowns 2b and 2b + 1 form one disk's block (the layout of the
    /// core's degrees of freedom), so rows must be even. Empty keys: no reuse.
    void analyze(const Matrix& lower, const std::vector<std::int64_t>& keys = {});
    /// Numeric factorization of a matrix with the analyzed pattern; false if it is not
    /// positive definite.
    bool factorize(const Matrix& lower);
    /// Numeric LDLᵀ of a symmetric, possibly indefinite matrix with the analyzed pattern:
    /// small systems Eigen's simplicial LDLᵀ (no pivoting), from `supernodal_from` unknowns
    /// A = L S Lᵀ, S = diag(±1), on CHOLMOD's supernodes with pivoting inside each supernode
    /// (signed_supernodal.hpp says why that serves K − σI). False if a pivot cancelled to
    /// within 1e-14 of the largest diagonal entry. Callers check a solve's backward error:
    /// with so little pivoting it is not guaranteed.
    bool factorize_indefinite(const Matrix& lower);
    /// The negative pivots of the last factorize_indefinite() that succeeded: the number of
    /// eigenvalues of the matrix below 0 (Sylvester's law of inertia).
    [[nodiscard]] std::int64_t negative_pivots() const noexcept { return negative_pivots_; }
    [[nodiscard]] Eigen::VectorXd solve(const Eigen::VectorXd& rhs);
    /// Solves for \p cols right-hand sides at once (column-major, rows × cols; out must not
    /// overlap rhs). Only after a factorize() that succeeded.
    void solve(const double* rhs, double* out, std::size_t cols);
    /// Whether the last analysis reused an earlier ordering (for tests and diagnostics).
    [[nodiscard]] bool ordering_reused() const noexcept { return reused_; }

private:
    struct Cholmod;
    bool supernodal_used_ = false;
    bool reused_ = false;
    std::int64_t negative_pivots_ = 0;
    Eigen::Index rows_ = 0;
    Eigen::SimplicialLDLT<Matrix, Eigen::Lower, Eigen::AMDOrdering<int>> simplicial_;
    std::unique_ptr<Cholmod> cholmod_;
};

}  // namespace jamvib::detail
