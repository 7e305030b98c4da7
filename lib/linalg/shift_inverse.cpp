#include "linalg/shift_inverse.hpp"

#include <Eigen/Sparse>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "core/logging.hpp"
#include "jamvib/error.hpp"
#include "linalg/index_range.hpp"
#include "linalg/sparse_cholesky.hpp"

namespace jamvib::detail {

struct ShiftInverse::Cholmod {
    SparseCholesky factor;
    /// K − σI whole (both triangles), for the refinement step of an unpivoted factor.
    Eigen::SparseMatrix<double> shifted;
    bool refine = false;
    Eigen::MatrixXd residual, correction;
};

namespace {

/// The lower triangle of A − σI (A on one rank, every row local), compressed by columns:
/// the layout SparseCholesky factors.
Eigen::SparseMatrix<double> shifted_lower_triangle(Mat A, double sigma) {
    PetscInt rows = 0, cols = 0;
    JAMVIB_PETSC(MatGetSize(A, &rows, &cols));
    std::vector<Eigen::Triplet<double>> entries;
    for (PetscInt r = 0; r < rows; ++r) {
        PetscInt count = 0;
        const PetscInt* col = nullptr;
        const PetscScalar* value = nullptr;
        JAMVIB_PETSC(MatGetRow(A, r, &count, &col, &value));
        bool diagonal = false;
        for (PetscInt e = 0; e < count; ++e) {
            if (col[e] > r) continue;
            diagonal = diagonal || col[e] == r;
            entries.emplace_back(int(r), int(col[e]), double(value[e]) - (col[e] == r ? sigma : 0.0));
        }
        if (!diagonal) entries.emplace_back(int(r), int(r), -sigma);
        JAMVIB_PETSC(MatRestoreRow(A, r, &count, &col, &value));
    }
    // Eigen's and CHOLMOD's int indices address the triangle's entries.
    check_cholmod_index_range(double(entries.size()), "the lower triangle of K - sigma I");
    Eigen::SparseMatrix<double> lower{Eigen::Index(rows), Eigen::Index(cols)};
    lower.setFromTriplets(entries.begin(), entries.end());
    lower.makeCompressed();
    return lower;
}

/// ‖A‖∞ of A given whole (both triangles): the largest row sum of |a_ij|.
double infinity_norm(const Eigen::SparseMatrix<double>& full) {
    Eigen::VectorXd row_sums = Eigen::VectorXd::Zero(full.rows());
    for (Eigen::Index c = 0; c < full.outerSize(); ++c)
        for (Eigen::SparseMatrix<double>::InnerIterator it(full, c); it; ++it)
            row_sums[it.row()] += std::abs(it.value());
    return row_sums.maxCoeff();
}

/// ‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞) for x = solve(b), b of random signs: the backward error
/// of a factor of A (whole, both triangles; \p norm its ‖A‖∞), a few ulps for a stable one.
template <class Solve>
double backward_error(const Eigen::SparseMatrix<double>& full, double norm, Solve&& solve) {
    const Eigen::Index n = full.rows();
    Eigen::VectorXd b(n), x(n);
    std::uint64_t state = 0x9e3779b97f4a7c15ULL;
    for (Eigen::Index i = 0; i < n; ++i) {
        state ^= state << 13, state ^= state >> 7, state ^= state << 17;
        b[i] = (state & 1) ? 1.0 : -1.0;
    }
    solve(b.data(), x.data());
    const double residual = (full * x - b).lpNorm<Eigen::Infinity>();
    return residual / (norm * x.lpNorm<Eigen::Infinity>() + 1.0);
}

}  // namespace

ShiftInverse::ShiftInverse(Mat A, double sigma, bool positive_definite) : A_(A) {
    PetscInt rows = 0, cols = 0;
    JAMVIB_PETSC(MatGetSize(A, &rows, &cols));
    rows_ = std::size_t(rows);
    shift_to(sigma, positive_definite);
}

void ShiftInverse::shift_to(double sigma, bool positive_definite) {
    const auto start = std::chrono::steady_clock::now();
    const auto lower = shifted_lower_triangle(A_, sigma);
    // K − σI keeps K's pattern for every σ: one symbolic analysis serves all shifts.
    if (!cholmod_) {
        cholmod_ = std::make_unique<Cholmod>();
        cholmod_->factor.analyze(lower);
    }
    const auto analyzed = std::chrono::steady_clock::now();
    Cholmod& c = *cholmod_;
    c.refine = false;
    if (positive_definite && c.factor.factorize(lower)) {
        factor_ = ShiftFactor::cholmod;
        negative_ = 0;
        return;
    }
    // σ inside the spectrum: the LDLᵀ with pivoting within supernodes. Without that pivoting
    // the pivots cancel, the backward error stays far above rounding and block Krylov–Schur
    // stalls near its tolerance (docs/design.md, "Signed supernodal LDLᵀ"). Where the backward
    // error still exceeds 1e-15, one step of iterative refinement against K − σI itself
    // brings it to rounding (the error contracts by ~backward error × condition per step).
    if (c.factor.factorize_indefinite(lower)) {
        const auto factored = std::chrono::steady_clock::now();
        c.shifted = lower.selfadjointView<Eigen::Lower>();
        const double norm = infinity_norm(c.shifted);
        const double plain =
            backward_error(c.shifted, norm, [&](const double* b, double* x) { c.factor.solve(b, x, 1); });
        c.refine = plain > 1e-15;
        factor_ = ShiftFactor::signed_ldlt;
        const double refined =
            c.refine ? backward_error(c.shifted, norm, [&](const double* b, double* x) { apply(b, x, 1); }) : plain;
        JAMVIB_LOG_DEBUG("block",
                         "shift-invert: sigma %.6g LDLT %.2f s (analysis %.2f, factor %.2f), backward error %.3g, "
                         "refined %.3g, negative pivots %lld",
                         sigma, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                         std::chrono::duration<double>(analyzed - start).count(),
                         std::chrono::duration<double>(factored - analyzed).count(), plain, refined,
                         (long long)c.factor.negative_pivots());
        if (refined <= 1e-14) {
            negative_ = c.factor.negative_pivots();
            return;
        }
    }
    factor_ = ShiftFactor::mumps;
    negative_ = -1;
    if (!mumps_) mumps_ = std::make_unique<MumpsShiftedFactor>(A_);
    mumps_->factor(sigma);
    if (const MatFactorError error = mumps_->error(); error != MAT_FACTOR_NOERROR)
        numerical_error("modes: MUMPS could not factor K - sigma I at sigma = " + format_number(sigma)
                        + " (PETSc MatFactorError " + std::to_string(int(error)) + ")");
}

ShiftInverse::~ShiftInverse() = default;

void ShiftInverse::apply(const double* x, double* y, std::size_t cols) {
    if (factor_ != ShiftFactor::mumps) {
        Cholmod& c = *cholmod_;
        c.factor.solve(x, y, cols);
        if (!c.refine) return;
        const auto n = Eigen::Index(rows_), k = Eigen::Index(cols);
        const Eigen::Map<const Eigen::MatrixXd> X(x, n, k);
        Eigen::Map<Eigen::MatrixXd> Y(y, n, k);
        c.residual.noalias() = X - c.shifted * Y;
        c.correction.resize(n, k);
        c.factor.solve(c.residual.data(), c.correction.data(), cols);
        Y += c.correction;
        return;
    }
    mumps_->solve(x, y, cols);
}

void MumpsShiftedFactor::factor(double sigma) {
    if (!shifted_) {
        JAMVIB_PETSC(MatDuplicate(A_, MAT_COPY_VALUES, shifted_.out()));
    } else {
        JAMVIB_PETSC(MatCopy(A_, shifted_.get(), SAME_NONZERO_PATTERN));
    }
    JAMVIB_PETSC(MatShift(shifted_.get(), -sigma));
    MatFactorInfo info;
    JAMVIB_PETSC(MatFactorInfoInitialize(&info));
    if (!factor_) {
        JAMVIB_PETSC(MatGetFactor(shifted_.get(), MATSOLVERMUMPS, MAT_FACTOR_CHOLESKY, factor_.out()));
        // The global inertia needs the root node factored by MUMPS itself, not ScaLAPACK (on
        // one rank there is no ScaLAPACK root either way).
        JAMVIB_PETSC(MatMumpsSetIcntl(factor_.get(), 13, 1));
        petsc::IsHandle row, col;
        JAMVIB_PETSC(MatGetOrdering(shifted_.get(), MATORDERINGNATURAL, row.out(), col.out()));
        JAMVIB_PETSC(MatCholeskyFactorSymbolic(factor_.get(), shifted_.get(), row.get(), &info));
    }
    JAMVIB_PETSC(MatCholeskyFactorNumeric(factor_.get(), shifted_.get(), &info));
}

MatFactorError MumpsShiftedFactor::error() const {
    MatFactorError error = MAT_FACTOR_NOERROR;
    JAMVIB_PETSC(MatFactorGetError(factor_.get(), &error));
    return error;
}

std::int64_t MumpsShiftedFactor::negative_count() const {
    // Only the negative count: σ = ±threshold is never an eigenvalue to working precision
    // (asking MUMPS for exact zero pivots would need ICNTL(24) null-pivot detection).
    PetscInt neg = 0;
    JAMVIB_PETSC(MatGetInertia(factor_.get(), &neg, nullptr, nullptr));
    return std::int64_t(neg);
}

void MumpsShiftedFactor::solve(const double* x, double* y, std::size_t cols) const {
    // MUMPS solves all columns in one call (its own blocking of the right-hand sides); on
    // several ranks the right-hand sides and solutions stay distributed by A's rows.
    PetscInt rows = 0, local = 0, unused = 0;
    JAMVIB_PETSC(MatGetSize(A_, &rows, &unused));
    JAMVIB_PETSC(MatGetLocalSize(A_, &local, &unused));
    MPI_Comm comm = MPI_COMM_NULL;
    JAMVIB_PETSC(PetscObjectGetComm(reinterpret_cast<PetscObject>(A_), &comm));
    petsc::MatHandle b, out;
    const auto c = PetscInt(cols);
    JAMVIB_PETSC(MatCreateDense(comm, local, PETSC_DECIDE, rows, c, const_cast<double*>(x), b.out()));
    JAMVIB_PETSC(MatCreateDense(comm, local, PETSC_DECIDE, rows, c, y, out.out()));
    JAMVIB_PETSC(MatMatSolve(factor_.get(), b.get(), out.get()));
}

void MumpsShiftedFactor::release() {
    factor_.reset();
    shifted_.reset();
}

}  // namespace jamvib::detail
