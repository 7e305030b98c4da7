#pragma once
// Operators with known spectra for the block Krylov–Schur tests (unit and MPI): the periodic
// ring Laplacian and its shifted inverse, a diagonal operator.
#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "linalg/block_krylov_schur.hpp"
#include "linalg/sparse_cholesky.hpp"

namespace block_test {

using jamvib::detail::BlockOperator;

/// The ring Laplacian L (2 on the diagonal, −1 to both neighbours, periodic): eigenvalues
/// 2 − 2 cos(2πq/n), q = 0 … n − 1.
inline Eigen::SparseMatrix<double> ring(int n, double shift) {
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < n; ++i) {
        t.emplace_back(i, i, 2.0 - shift);
        t.emplace_back(std::max(i, (i + 1) % n), std::min(i, (i + 1) % n), -1.0);
    }
    Eigen::SparseMatrix<double> lower(n, n);
    lower.setFromTriplets(t.begin(), t.end());
    lower.makeCompressed();
    return lower;
}

inline std::vector<double> ring_eigenvalues(int n) {
    std::vector<double> k;
    for (int q = 0; q < n; ++q) k.push_back(2.0 - 2.0 * std::cos(2.0 * std::numbers::pi * q / n));
    std::sort(k.begin(), k.end());
    return k;
}

/// (L − σI)⁻¹ by SparseCholesky (LDLᵀ, so an indefinite L − σI is fine below 2e4 rows).
class RingInverse : public BlockOperator {
public:
    RingInverse(int n, double sigma) : n_(n) {
        const auto lower = ring(n, sigma);
        chol_.analyze(lower);
        chol_.factorize(lower);
    }
    [[nodiscard]] std::size_t rows() const override { return std::size_t(n_); }
    void apply(const double* x, double* y, std::size_t cols) override { chol_.solve(x, y, cols); }

private:
    int n_;
    jamvib::detail::SparseCholesky chol_;
};

/// A diagonal operator with the given entries.
class Diagonal : public BlockOperator {
public:
    explicit Diagonal(Eigen::VectorXd d) : d_(std::move(d)) {}
    [[nodiscard]] std::size_t rows() const override { return std::size_t(d_.size()); }
    void apply(const double* x, double* y, std::size_t cols) override {
        const Eigen::Map<const Eigen::MatrixXd> X(x, d_.size(), Eigen::Index(cols));
        Eigen::Map<Eigen::MatrixXd>(y, d_.size(), Eigen::Index(cols)) = d_.asDiagonal() * X;
    }

private:
    Eigen::VectorXd d_;
};

inline Eigen::MatrixXd constant_vector(int n) { return Eigen::MatrixXd::Constant(n, 1, 1.0 / std::sqrt(double(n))); }

/// The eigenvalues k = σ + 1/θ of L behind the solver's θ, ascending.
inline std::vector<double> shifted_back(const Eigen::VectorXd& theta, double sigma) {
    std::vector<double> k;
    for (Eigen::Index i = 0; i < theta.size(); ++i) k.push_back(sigma + 1.0 / theta[i]);
    std::sort(k.begin(), k.end());
    return k;
}

}  // namespace block_test
