#include "linalg/sparse_cholesky.hpp"

#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "jamvib/error.hpp"
#include "linalg/block_ordering.hpp"
#include "linalg/index_range.hpp"
#include "linalg/signed_supernodal.hpp"
#include "linalg/supernodal_solve.hpp"

namespace jamvib::detail {

namespace {

// A CHOLMOD header (no copy) over a compressed lower triangle: column starts, row indices
// and values (null: the pattern only).
cholmod_sparse lower_triangle(std::size_t n, std::size_t entries, int* starts, int* rows, double* values) {
    cholmod_sparse a{};
    a.nrow = a.ncol = n;
    a.nzmax = entries;
    a.p = starts;
    a.i = rows;
    a.x = values;
    a.stype = -1;
    a.itype = CHOLMOD_INT;
    a.xtype = values ? CHOLMOD_REAL : CHOLMOD_PATTERN;
    a.dtype = CHOLMOD_DOUBLE;
    a.sorted = 1;
    a.packed = 1;
    return a;
}

// The lower triangle held by an Eigen compressed matrix.
cholmod_sparse view(const SparseCholesky::Matrix& lower) {
    return lower_triangle(std::size_t(lower.rows()), std::size_t(lower.nonZeros()),
                          const_cast<int*>(lower.outerIndexPtr()), const_cast<int*>(lower.innerIndexPtr()),
                          const_cast<double*>(lower.valuePtr()));
}

}  // namespace

struct SparseCholesky::Cholmod {
    cholmod_common common;
    cholmod_factor* factor = nullptr;
    /// keys of the unknowns in the elimination order of the current factor
    std::vector<std::int64_t> order_keys;
    /// nonzeros of L that the last fresh ordering gave
    double fresh_lnz = 0.0;

    Cholmod() {
        cholmod_start(&common);
        common.print = 0;  // failures are expected (rigidity test): no warnings
        common.supernodal = CHOLMOD_SUPERNODAL;
        common.nmethods = 1;
        common.method[0].ordering = CHOLMOD_GIVEN;
        common.postorder = 1;
    }
    ~Cholmod() {
        free_factor();
        cholmod_finish(&common);
    }
    Cholmod(const Cholmod&) = delete;
    Cholmod& operator=(const Cholmod&) = delete;
    void free_factor() {
        if (factor) cholmod_free_factor(&factor, &common);
        factor = nullptr;
    }
    /// The interleaved right-hand sides of supernodal_solve, kept between solves (fresh
    /// ones cost page faults on n × 8 values every solve).
    std::vector<double> solve_workspace;
    /// The values and signs of factorize_indefinite's L S Lᵀ (on `factor`'s symbolic
    /// analysis), used by solves while `signed_used`.
    SignedFactor signed_factor;
    bool signed_used = false;

    // Symbolic analysis with the given permutation of the unknowns (null: CHOLMOD's own
    // choice of AMD and METIS). Returns whether it succeeded.
    bool analyze_with(cholmod_sparse& a, int* permutation) {
        free_factor();
        if (permutation) {
            factor = cholmod_analyze_p(&a, permutation, nullptr, 0, &common);
        } else {
            common.nmethods = 0;
            factor = cholmod_analyze(&a, &common);
            common.nmethods = 1;
        }
        return factor != nullptr;
    }

    // METIS nested dissection of the disk graph (block b = unknowns 2b, 2b + 1), expanded
    // to the unknowns; empty if METIS fails.
    static std::vector<int> block_ordering(const SparseCholesky::Matrix& lower) {
        const int blocks = int(lower.rows() / 2);
        std::vector<int> start(std::size_t(blocks) + 1, 0), rows;
        rows.reserve(std::size_t(lower.nonZeros() / 3));
        std::vector<int> seen(std::size_t(blocks), -1);
        for (int b = 0; b < blocks; ++b) {
            for (int column = 2 * b; column < 2 * b + 2; ++column)
                for (int k = lower.outerIndexPtr()[column]; k < lower.outerIndexPtr()[column + 1]; ++k) {
                    const int row_block = lower.innerIndexPtr()[k] / 2;
                    if (row_block == b || seen[std::size_t(row_block)] == b) continue;
                    seen[std::size_t(row_block)] = b;
                    rows.push_back(row_block);
                }
            std::sort(rows.begin() + start[std::size_t(b)], rows.end());
            start[std::size_t(b) + 1] = int(rows.size());
        }
        const std::vector<int> block_order = nested_dissection_order(blocks, start, rows);
        return block_order.empty() ? std::vector<int>{} : unknowns_of_blocks(block_order);
    }
};

SparseCholesky::SparseCholesky() = default;
SparseCholesky::~SparseCholesky() = default;

void SparseCholesky::analyze(const Matrix& lower, const std::vector<std::int64_t>& keys) {
    JAMVIB_ASSERT(lower.isCompressed());
    JAMVIB_ASSERT(keys.empty() || keys.size() == std::size_t(lower.rows()));
    const std::size_t n = std::size_t(lower.rows());
    rows_ = lower.rows();
    supernodal_used_ = lower.rows() >= supernodal_from && n % 2 == 0;
    reused_ = false;
    if (!supernodal_used_) {
        simplicial_.analyzePattern(lower);
        return;
    }
    if (!cholmod_) cholmod_ = std::make_unique<Cholmod>();
    Cholmod& c = *cholmod_;
    cholmod_sparse a = view(lower);
    if (!keys.empty() && !c.order_keys.empty()) {
        // The previous elimination order, restricted to the unknowns still present; the new
        // ones last. Worth it only while few are new.
        const std::int64_t largest = std::max(*std::max_element(keys.begin(), keys.end()),
                                              *std::max_element(c.order_keys.begin(), c.order_keys.end()));
        std::vector<std::int64_t> position(std::size_t(largest) + 1, -1);
        for (std::size_t k = 0; k < c.order_keys.size(); ++k) position[std::size_t(c.order_keys[k])] = std::int64_t(k);
        std::vector<std::int64_t> rank(n);
        std::size_t fresh = 0;
        for (std::size_t k = 0; k < n; ++k) {
            const std::int64_t p = position[std::size_t(keys[k])];
            rank[k] = p >= 0 ? p : std::int64_t(c.order_keys.size() + k);
            fresh += p < 0 ? 1 : 0;
        }
        if (fresh <= n / 100) {
            std::vector<int> order(n);
            std::iota(order.begin(), order.end(), 0);
            std::sort(order.begin(), order.end(),
                      [&](int x, int y) { return rank[std::size_t(x)] < rank[std::size_t(y)]; });
            reused_ = c.analyze_with(a, order.data()) && c.common.lnz <= 1.1 * c.fresh_lnz;
        }
    }
    if (!reused_) {
        std::vector<int> order = c.block_ordering(lower);
        const bool ok = c.analyze_with(a, order.empty() ? nullptr : order.data()) || c.analyze_with(a, nullptr);
        // CHOLMOD's int interface refuses a factor its indices cannot address: say so, with
        // the factor's size, rather than as a failed analysis.
        if (!ok && c.common.status == CHOLMOD_TOO_LARGE)
            detail::check_cholmod_index_range(std::max(c.common.lnz, 2147483648.0), "the CHOLMOD factor");
        if (!ok)
            numerical_error("sparse Cholesky: CHOLMOD could not analyze the matrix's pattern (status "
                            + std::to_string(c.common.status) + ")");
        c.fresh_lnz = c.common.lnz;
    }
    const int* perm = static_cast<const int*>(c.factor->Perm);
    c.order_keys.resize(n);
    for (std::size_t k = 0; k < n; ++k)
        c.order_keys[k] = keys.empty() ? std::int64_t(perm[k]) : keys[std::size_t(perm[k])];
}

bool SparseCholesky::factorize(const Matrix& lower) {
    if (!supernodal_used_) {
        simplicial_.factorize(lower);
        return simplicial_.info() == Eigen::Success && (simplicial_.vectorD().array() > 0).all();
    }
    JAMVIB_ASSERT(cholmod_ && cholmod_->factor && lower.isCompressed());
    Cholmod& c = *cholmod_;
    c.signed_used = false;
    cholmod_sparse a = view(lower);
    c.common.status = CHOLMOD_OK;
    const int ok = cholmod_factorize(&a, c.factor, &c.common);
    return ok && c.common.status == CHOLMOD_OK && c.factor->minor == c.factor->n;
}

bool SparseCholesky::factorize_indefinite(const Matrix& lower) {
    negative_pivots_ = 0;
    if (!supernodal_used_) {
        simplicial_.factorize(lower);
        if (simplicial_.info() != Eigen::Success) return false;
        const Eigen::VectorXd& d = simplicial_.vectorD();
        const double largest = lower.diagonal().cwiseAbs().maxCoeff();
        if (!((d.array().abs() > 1e-14 * largest).all())) return false;
        negative_pivots_ = (d.array() < 0).count();
        return true;
    }
    JAMVIB_ASSERT(cholmod_ && cholmod_->factor && lower.isCompressed());
    Cholmod& c = *cholmod_;
    c.signed_used = false;
    const PermutedLower permuted =
        permuted_lower(std::size_t(lower.rows()), lower.outerIndexPtr(), lower.innerIndexPtr(), lower.valuePtr(),
                       static_cast<const int*>(c.factor->Perm));
    // The factor analyzed by cholmod_analyze is symbolic until cholmod_factorize; a numeric
    // one from an earlier factorize() has the same supernodes.
    const SignedFactorization result = signed_supernodal_factorize(*c.factor, permuted, c.signed_factor);
    if (!result.ok) return false;
    c.signed_used = true;
    negative_pivots_ = result.negative;
    return true;
}

Eigen::VectorXd SparseCholesky::solve(const Eigen::VectorXd& rhs) {
    JAMVIB_ASSERT(rhs.size() == rows_);
    Eigen::VectorXd out(rhs.size());
    solve(rhs.data(), out.data(), 1);
    return out;
}

void SparseCholesky::solve(const double* rhs, double* out, std::size_t cols) {
    if (!supernodal_used_) {
        const Eigen::Map<const Eigen::MatrixXd> b(rhs, rows_, Eigen::Index(cols));
        Eigen::Map<Eigen::MatrixXd>(out, rows_, Eigen::Index(cols)) = simplicial_.solve(b);
        return;
    }
    Cholmod& c = *cholmod_;
    if (c.signed_used) {
        // The symbolic analysis's supernodes with the signed factor's values, order and rows.
        cholmod_factor values = *c.factor;
        values.x = c.signed_factor.values.data();
        values.Perm = c.signed_factor.perm.data();
        values.s = c.signed_factor.rows.data();
        values.xtype = CHOLMOD_REAL;
        values.is_ll = 1;
        supernodal_solve(values, rhs, out, cols, c.solve_workspace, c.signed_factor.signs.data());
        return;
    }
    supernodal_solve(*c.factor, rhs, out, cols, c.solve_workspace);
}

}  // namespace jamvib::detail
