#include "spectrum/shift_inverse.hpp"

#include <Eigen/Sparse>
#include <string>
#include <vector>

#include "jamvib/error.hpp"
#include "minimize/sparse_cholesky.hpp"

namespace jamvib::detail {

struct ShiftInverse::Cholmod {
    SparseCholesky factor;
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
    Eigen::SparseMatrix<double> lower{Eigen::Index(rows), Eigen::Index(cols)};
    lower.setFromTriplets(entries.begin(), entries.end());
    lower.makeCompressed();
    return lower;
}

}  // namespace

ShiftInverse::ShiftInverse(Mat A, double sigma, bool positive_definite) {
    PetscInt rows = 0, cols = 0;
    JAMVIB_PETSC(MatGetSize(A, &rows, &cols));
    rows_ = std::size_t(rows);
    if (positive_definite) {
        const auto lower = shifted_lower_triangle(A, sigma);
        cholmod_ = std::make_unique<Cholmod>();
        cholmod_->factor.analyze(lower);
        if (cholmod_->factor.factorize(lower)) {
            factor_ = ShiftFactor::cholmod;
            return;
        }
        cholmod_.reset();  // not positive definite after all: LDLᵀ below
    }
    factor_ = ShiftFactor::mumps;
    mumps_ = std::make_unique<MumpsShiftedFactor>(A);
    mumps_->factor(sigma);
    if (const MatFactorError error = mumps_->error(); error != MAT_FACTOR_NOERROR)
        numerical_error("modes: MUMPS could not factor K - sigma I at sigma = " + std::to_string(sigma) +
                        " (PETSc MatFactorError " + std::to_string(int(error)) + ")");
}

ShiftInverse::~ShiftInverse() = default;

void ShiftInverse::apply(const double* x, double* y, std::size_t cols) {
    if (factor_ == ShiftFactor::cholmod) {
        cholmod_->factor.solve(x, y, cols);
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
    // MUMPS solves all columns in one call (its own blocking of the right-hand sides).
    PetscInt rows = 0, unused = 0;
    JAMVIB_PETSC(MatGetSize(A_, &rows, &unused));
    petsc::MatHandle b, out;
    const auto c = PetscInt(cols);
    JAMVIB_PETSC(MatCreateSeqDense(PETSC_COMM_SELF, rows, c, const_cast<double*>(x), b.out()));
    JAMVIB_PETSC(MatCreateSeqDense(PETSC_COMM_SELF, rows, c, y, out.out()));
    JAMVIB_PETSC(MatMatSolve(factor_.get(), b.get(), out.get()));
}

void MumpsShiftedFactor::release() {
    factor_.reset();
    shifted_.reset();
}

}  // namespace jamvib::detail
