#include "linalg/block_krylov_schur.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "core/logging.hpp"
#include "jamvib/error.hpp"
#include "linalg/blas_lapack.hpp"

namespace jamvib::detail {

namespace {

/// C = α op(A) op(B) + β C (column-major) through BLAS, whose dgemm is faster than Eigen's
/// own product on the tall basis shapes here (many rows against a block of columns).
void gemm(bool trans_a, bool trans_b, std::size_t m, std::size_t n, std::size_t k, double alpha, const double* a,
          std::size_t lda, const double* b, std::size_t ldb, double beta, double* c, std::size_t ldc) {
    if (m == 0 || n == 0) return;
    if (k == 0) {
        for (std::size_t j = 0; j < n; ++j)
            for (std::size_t i = 0; i < m; ++i) c[i + j * ldc] = beta == 0.0 ? 0.0 : beta * c[i + j * ldc];
        return;
    }
    const char ta = trans_a ? 'T' : 'N', tb = trans_b ? 'T' : 'N';
    const int im = int(m), in = int(n), ik = int(k), ia = int(lda), ib = int(ldb), ic = int(ldc);
    dgemm_(&ta, &tb, &im, &in, &ik, &alpha, a, &ia, b, &ib, &beta, c, &ic);
}

class Solver {
public:
    Solver(BlockOperator& op, const Eigen::MatrixXd& deflation, const BlockKrylovSchurOptions& o)
        : op_(op), d_(deflation), o_(o), n_(op.rows()), b_(o.block), m_(block_krylov_schur_basis(o)) {
        JAMVIB_VERIFY(o.want >= 1 && o.block >= 1, "block Krylov–Schur: want and block must be >= 1");
        int rank = 0, ranks = 1;
        MPI_Comm_rank(o.comm, &rank);
        MPI_Comm_size(o.comm, &ranks);
        rank_ = std::size_t(rank);
        row_offsets_.assign(std::size_t(ranks) + 1, 0);
        unsigned long local = n_;
        std::vector<unsigned long> all(std::size_t(ranks), 0);
        MPI_Allgather(&local, 1, MPI_UNSIGNED_LONG, all.data(), 1, MPI_UNSIGNED_LONG, o.comm);
        for (std::size_t r = 0; r < all.size(); ++r) row_offsets_[r + 1] = row_offsets_[r] + all[r];
        global_n_ = row_offsets_.back();
        JAMVIB_VERIFY(o.basis == 0 || o.basis >= o.want + 2 * o.block,
                      "block Krylov–Schur: the basis (" + std::to_string(o.basis) + ") must hold want + 2 blocks ("
                          + std::to_string(o.want + 2 * o.block) + ")");
        JAMVIB_VERIFY(std::size_t(d_.rows()) == n_ || d_.cols() == 0,
                      "block Krylov–Schur: deflation vectors have " + std::to_string(d_.rows()) + " rows, the operator "
                          + std::to_string(n_));
        JAMVIB_VERIFY(global_n_ >= std::size_t(d_.cols()) + m_ + b_,
                      "block Krylov–Schur: " + std::to_string(global_n_) + " rows are too few for a basis of "
                          + std::to_string(m_) + " columns and a block of " + std::to_string(b_));
        V_.resize(Eigen::Index(n_), Eigen::Index(m_));
        W_.resize(Eigen::Index(n_), Eigen::Index(b_));
        H_ = Eigen::MatrixXd::Zero(Eigen::Index(m_), Eigen::Index(m_));
    }

    BlockKrylovSchurResult run() {
        BlockKrylovSchurResult out;
        start_block();
        std::size_t j = 0;  // processed columns; the current block is [j, j + b)
        for (;;) {
            while (j + 2 * b_ <= m_) {
                const auto t0 = std::chrono::steady_clock::now();
                op_.apply(V_.col(Eigen::Index(j)).data(), W_.data(), b_);
                const auto t1 = std::chrono::steady_clock::now();
                out.applications += b_;
                orthonormalize_into(j + b_, j);
                apply_s_ += std::chrono::duration<double>(t1 - t0).count();
                orth_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
                j += b_;
            }
            const auto J = Eigen::Index(j), B = Eigen::Index(b_);
            // S = Vᵀ T V on the processed columns: every entry on or above the diagonal was set
            // by a column's orthogonalization (or by the restart); symmetric by construction.
            const Eigen::MatrixXd S = H_.topLeftCorner(J, J).selfadjointView<Eigen::Upper>();
            const Eigen::MatrixXd E = H_.block(J, 0, B, J);  // T V = V S + V_current E
            Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(S);
            if (eig.info() != Eigen::Success) numerical_error("block Krylov–Schur: the projected eigenproblem failed");
            std::vector<Eigen::Index> order{};
            order.resize(std::size_t(J));
            std::iota(order.begin(), order.end(), Eigen::Index(0));
            const Eigen::VectorXd& theta = eig.eigenvalues();
            std::stable_sort(order.begin(), order.end(),
                             [&](Eigen::Index x, Eigen::Index y) { return std::abs(theta[x]) > std::abs(theta[y]); });
            Eigen::MatrixXd Y(J, J);
            Eigen::VectorXd values(J), residual(J);
            for (Eigen::Index c = 0; c < J; ++c) {
                Y.col(c) = eig.eigenvectors().col(order[std::size_t(c)]);
                values[c] = theta[order[std::size_t(c)]];
            }
            residual = (E * Y).colwise().norm().transpose();
            std::size_t converged = 0;
            const std::size_t needed = o_.converge > 0 ? std::min(o_.converge, o_.want) : o_.want;
            while (converged < o_.want
                   && residual[Eigen::Index(converged)] <= o_.tolerance * std::abs(values[Eigen::Index(converged)]))
                ++converged;
            const auto want = Eigen::Index(o_.want);
            if (rank_ == 0)
                JAMVIB_LOG_DEBUG(
                    "block",
                    "block KS: restart %zu basis %zu converged %zu/%zu applications %zu apply %.2f s orth %.2f s "
                    "(%zu third passes)",
                    out.restarts, j, converged, o_.want, out.applications, apply_s_, orth_s_, extra_passes_);
            if (converged >= needed) {
                out.values = values.head(want);
                out.residual_estimates = residual.head(want);
                // The Ritz vectors overwrite the basis's first columns and the rest is cut
                // off (realloc in place), so no second n × want block is held at the end.
                rotate_basis(Y, j, o_.want);
                V_.conservativeResize(Eigen::Index(n_), want);
                out.vectors = std::move(V_);
                return out;
            }
            if (out.restarts++ >= o_.max_restarts)
                numerical_error("block Krylov–Schur: " + std::to_string(converged) + " of " + std::to_string(o_.want)
                                + " eigenpairs converged after " + std::to_string(o_.max_restarts)
                                + " restarts (tolerance " + format_number(o_.tolerance) + ")");
            // Thick restart on the k Ritz vectors nearest the wanted end: half of the unwanted
            // ones are kept, as SLEPc's Krylov–Schur keeps half of its basis.
            const std::size_t k = std::min(o_.want + (j - o_.want) / 2, m_ - 2 * b_);
            rotate_basis(Y, j, k);
            const Eigen::MatrixXd coupling = E * Y.leftCols(Eigen::Index(k));
            H_.setZero();
            for (std::size_t c = 0; c < k; ++c) H_(Eigen::Index(c), Eigen::Index(c)) = values[Eigen::Index(c)];
            H_.block(Eigen::Index(k), 0, B, Eigen::Index(k)) = coupling;
            j = k;
            restart_col_ = k;
        }
    }

private:
    /// Sums \p count values over the ranks holding the basis's rows (in place).
    void sum(double* data, std::size_t count) const {
        if (row_offsets_.size() > 2 && count > 0)
            MPI_Allreduce(MPI_IN_PLACE, data, int(count), MPI_DOUBLE, MPI_SUM, o_.comm);
    }

    /// The 2-norms of w's columns over all rows.
    Eigen::VectorXd column_norms(const Eigen::MatrixXd& w) const {
        Eigen::VectorXd squares = w.colwise().squaredNorm().transpose();
        sum(squares.data(), std::size_t(squares.size()));
        return squares.cwiseSqrt();
    }

    /// All rows of w (this rank's rows × cols) on every rank, in global row order.
    Eigen::MatrixXd gather_rows(const Eigen::MatrixXd& w) const {
        const std::size_t ranks = row_offsets_.size() - 1, cols = std::size_t(w.cols());
        if (ranks == 1) return w;
        std::vector<int> counts(ranks), displs(ranks);
        for (std::size_t r = 0; r < ranks; ++r) {
            counts[r] = int((row_offsets_[r + 1] - row_offsets_[r]) * cols);
            displs[r] = int(row_offsets_[r] * cols);
        }
        std::vector<double> buffer(global_n_ * cols);
        MPI_Allgatherv(w.data(), counts[rank_], MPI_DOUBLE, buffer.data(), counts.data(), displs.data(), MPI_DOUBLE,
                       o_.comm);
        Eigen::MatrixXd whole{Eigen::Index(global_n_), Eigen::Index(cols)};
        for (std::size_t r = 0; r < ranks; ++r) {
            const std::size_t rows = row_offsets_[r + 1] - row_offsets_[r];
            for (std::size_t c = 0; c < cols; ++c)
                std::copy_n(buffer.data() + displs[r] + c * rows, rows,
                            whole.col(Eigen::Index(c)).data() + row_offsets_[r]);
        }
        return whole;
    }

    /// w (n × cols) −= D Dᵀ w.
    void deflate(double* w, std::size_t cols) {
        const auto d = std::size_t(d_.cols());
        if (d == 0) return;
        Eigen::MatrixXd g{Eigen::Index(d), Eigen::Index(cols)};
        gemm(true, false, d, cols, n_, 1.0, d_.data(), n_, w, n_, 0.0, g.data(), d);
        sum(g.data(), d * cols);
        gemm(false, false, n_, cols, d, -1.0, d_.data(), n_, g.data(), d, 1.0, w, n_);
    }

    /// One classical Gram–Schmidt pass of w (n × cols) against basis columns [lo, p) and the
    /// deflation; adds the coefficients to rows [lo, p) of c (p × cols).
    void gram_schmidt_pass(double* w, std::size_t cols, std::size_t p, Eigen::MatrixXd& c, std::size_t lo = 0) {
        deflate(w, cols);
        if (p == lo) return;
        const std::size_t q = p - lo;
        Eigen::MatrixXd g{Eigen::Index(q), Eigen::Index(cols)};
        const double* v = V_.data() + lo * n_;
        gemm(true, false, q, cols, n_, 1.0, v, n_, w, n_, 0.0, g.data(), q);
        sum(g.data(), q * cols);
        gemm(false, false, n_, cols, q, -1.0, v, n_, g.data(), q, 1.0, w, n_);
        c.middleRows(Eigen::Index(lo), Eigen::Index(q)) += g;
    }

    /// Orthonormalizes W = T V[:, col : col + b) against basis columns [0, p) (and the
    /// deflation) into columns [p, p + b); stores the coefficients in H's columns
    /// [col, col + b): rows [0, p) from Gram–Schmidt, rows [p, p + b) the triangular factor R.
    ///
    /// Two passes, as classical Gram–Schmidt needs ("twice is enough"), but the first is
    /// local when the Lanczos recurrence allows it: T is symmetric, so T V_col is orthogonal
    /// in exact arithmetic to every basis block but the current and the previous one, except
    /// for the first block after a (re)start, which couples to all kept Ritz vectors (the
    /// arrow of a thick restart). What the local pass leaves along the older blocks is the
    /// rounding of the basis and of the operator's application, which the full second pass
    /// removes as CGS2's second pass does; a third, full pass follows when the full pass
    /// cancelled more than half a column (that column is numerically in the span). The full
    /// passes read the n × p basis twice each, the local pass 2 blocks, so for a large basis
    /// this nearly halves the Gram–Schmidt (docs/design.md, "Block Krylov–Schur").
    void orthonormalize_into(std::size_t p, std::size_t col) {
        const auto P = Eigen::Index(p), B = Eigen::Index(b_);
        Eigen::MatrixXd c = Eigen::MatrixXd::Zero(P, B);
        const Eigen::VectorXd norm0 = column_norms(W_);
        const bool arrow = col == restart_col_;
        gram_schmidt_pass(W_.data(), b_, p, c, arrow ? 0 : col - b_);
        const Eigen::VectorXd norm1 = column_norms(W_);
        gram_schmidt_pass(W_.data(), b_, p, c);
        const Eigen::VectorXd norm2 = column_norms(W_);
        if ((norm2.array() < 0.5 * norm1.array()).any()) {
            gram_schmidt_pass(W_.data(), b_, p, c);
            ++extra_passes_;
        }
        Eigen::MatrixXd R;
        qr_into(W_, p, R, norm0);
        H_.block(0, Eigen::Index(col), P, B) = c;
        H_.block(P, Eigen::Index(col), B, B) = R;
    }

    /// QR of w (already orthogonal to columns [0, p)) into basis columns [p, p + b).
    /// Cholesky QR twice (Gram matrix, Cholesky, triangular solve: BLAS-3, a few ms here)
    /// when the block is well conditioned, which is the rule after Gram–Schmidt; Householder
    /// QR when the Gram matrix is not numerically positive definite. A column that was
    /// numerically dependent (|R_ii| ≤ 1e-12 of its norm before orthogonalization: the
    /// Krylov space holds an invariant subspace) is replaced by a random vector orthogonal to
    /// everything, with a zero row in R (no coupling).
    void qr_into(const Eigen::MatrixXd& w, std::size_t p, Eigen::MatrixXd& R, const Eigen::VectorXd& norm0) {
        const auto B = Eigen::Index(b_), P = Eigen::Index(p);
        auto q = V_.middleCols(P, B);
        q = w;
        if (!cholesky_qr(q.data(), R) || !cholesky_qr(q.data(), R, true)) {
            // Rare (an ill-conditioned block): every rank factors the whole block alike.
            const Eigen::MatrixXd whole = gather_rows(w);
            Eigen::HouseholderQR<Eigen::MatrixXd> qr(whole);
            R = qr.matrixQR().topRows(B).triangularView<Eigen::Upper>();
            const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(Eigen::Index(global_n_), B);
            q = Q.middleRows(Eigen::Index(row_offsets_[rank_]), Eigen::Index(n_));
        }
        for (Eigen::Index i = 0; i < B; ++i) {
            if (std::abs(R(i, i)) > 1e-12 * std::max(norm0[i], std::numeric_limits<double>::min())) continue;
            R.row(i).setZero();
            Eigen::VectorXd z = random_block(1);
            Eigen::MatrixXd unused = Eigen::MatrixXd::Zero(P + B, 1);
            for (int pass = 0; pass < 2; ++pass) {
                // Against the basis and the other new columns (column i itself is replaced).
                V_.col(P + i).setZero();
                unused.setZero();
                gram_schmidt_pass(z.data(), 1, p + b_, unused);
            }
            V_.col(P + i) = z / column_norms(z)[0];
        }
    }

    /// One Cholesky QR step in place on the n × b block at q: G = qᵀq = RᵀR, q ← q R⁻¹.
    /// \p again: the second step, whose R multiplies the first (R ← R₂ R₁). False if G is
    /// not safely positive definite (condition of the block beyond ~1e6, where one step
    /// loses more than half the digits): the caller falls back to Householder.
    bool cholesky_qr(double* q, Eigen::MatrixXd& R, bool again = false) {
        const auto B = Eigen::Index(b_);
        Eigen::MatrixXd g(B, B);
        gemm(true, false, b_, b_, n_, 1.0, q, n_, q, n_, 0.0, g.data(), b_);
        sum(g.data(), b_ * b_);
        Eigen::LLT<Eigen::MatrixXd> llt(g);
        if (llt.info() != Eigen::Success) return false;
        const Eigen::MatrixXd r = llt.matrixU();
        const Eigen::VectorXd diag = r.diagonal().cwiseAbs();
        if (diag.minCoeff() <= 1e-6 * diag.maxCoeff()) return false;
        Eigen::Map<Eigen::MatrixXd> Q(q, Eigen::Index(n_), B);
        Q = r.triangularView<Eigen::Upper>().solve<Eigen::OnTheRight>(Q);
        R = again ? Eigen::MatrixXd(r * R) : r;
        return true;
    }

    /// This rank's rows of cols columns of independent standard normal entries from the
    /// seeded stream, drawn in global row order: the same vectors on any number of ranks.
    Eigen::MatrixXd random_block(std::size_t cols) {
        std::normal_distribution<double> normal;
        Eigen::MatrixXd z{Eigen::Index(n_), Eigen::Index(cols)};
        const std::size_t first = row_offsets_[rank_];
        for (Eigen::Index c = 0; c < z.cols(); ++c)
            for (std::size_t r = 0; r < global_n_; ++r) {
                const double x = normal(rng_);
                if (r >= first && r < first + n_) z(Eigen::Index(r - first), c) = x;
            }
        return z;
    }

    void start_block() {
        W_ = random_block(b_);
        Eigen::MatrixXd unused(0, Eigen::Index(b_));
        gram_schmidt_pass(W_.data(), b_, 0, unused);
        gram_schmidt_pass(W_.data(), b_, 0, unused);
        Eigen::MatrixXd R;
        qr_into(W_, 0, R, column_norms(W_));
    }

    /// Basis columns [0, k) ← V[:, 0:j] Y[:, 0:k] (row chunks, so no second basis is held),
    /// and the current block [j, j + b) moved to [k, k + b).
    void rotate_basis(const Eigen::MatrixXd& Y, std::size_t j, std::size_t k) {
        constexpr std::size_t chunk = 4096;
        Eigen::MatrixXd tmp{Eigen::Index(chunk), Eigen::Index(k)};
        for (std::size_t r0 = 0; r0 < n_; r0 += chunk) {
            const std::size_t rows = std::min(chunk, n_ - r0);
            gemm(false, false, rows, k, j, 1.0, V_.data() + r0, n_, Y.data(), std::size_t(Y.rows()), 0.0, tmp.data(),
                 chunk);
            for (std::size_t c = 0; c < k; ++c)
                std::memcpy(V_.data() + r0 + c * n_, tmp.data() + c * chunk, rows * sizeof(double));
        }
        // k ≤ j, so copying in increasing column order never overwrites a column still to be read.
        for (std::size_t c = 0; c < b_; ++c)
            if (k != j)
                std::memmove(V_.col(Eigen::Index(k + c)).data(), V_.col(Eigen::Index(j + c)).data(),
                             n_ * sizeof(double));
    }

    BlockOperator& op_;
    const Eigen::MatrixXd& d_;
    BlockKrylovSchurOptions o_;
    std::size_t n_, b_, m_;  ///< this rank's rows, block, basis
    std::size_t rank_ = 0, global_n_ = 0;
    std::vector<std::size_t> row_offsets_;  ///< [ranks + 1] first basis row of each rank
    Eigen::MatrixXd V_, W_, H_;
    std::mt19937_64 rng_{o_.seed};
    std::size_t restart_col_ = 0;   ///< the block applied first after the last (re)start
    std::size_t extra_passes_ = 0;  ///< third Gram–Schmidt passes (debug output)
    double apply_s_ = 0, orth_s_ = 0;
};

}  // namespace

RowSplitOperator::RowSplitOperator(BlockOperator& whole, MPI_Comm comm, std::size_t granule)
    : whole_(whole), comm_(comm) {
    int rank = 0, ranks = 1;
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &ranks);
    rank_ = std::size_t(rank);
    ranks_ = std::size_t(ranks);
    const std::size_t n = whole.rows();
    offsets_.resize(ranks_ + 1);
    const std::size_t g = std::max<std::size_t>(granule, 1);
    for (std::size_t r = 0; r < ranks_; ++r) offsets_[r] = g * ((n / g) * r / ranks_);
    offsets_[ranks_] = n;
}

void RowSplitOperator::apply(const double* x, double* y, std::size_t cols) {
    if (ranks_ == 1) {
        whole_.apply(x, y, cols);
        return;
    }
    const std::size_t n = whole_.rows();
    JAMVIB_VERIFY(n * cols <= std::size_t(std::numeric_limits<int>::max()),
                  "block Krylov–Schur: a block of " + std::to_string(cols) + " columns of " + std::to_string(n)
                      + " rows exceeds MPI's int counts; use a smaller block");
    // Columns [cols r / P, cols (r + 1) / P) are rank r's to apply; each rank receives only
    // the rows of its own columns (all-to-all), not the whole block.
    auto first_col = [&](std::size_t r) { return cols * r / ranks_; };
    auto rows_of = [&](std::size_t r) { return offsets_[r + 1] - offsets_[r]; };
    const std::size_t c0 = first_col(rank_), mine = first_col(rank_ + 1) - c0, local = rows();
    x_.resize(n * mine);
    y_.resize(n * mine);
    std::vector<int> send(ranks_), send_at(ranks_), receive(ranks_), receive_at(ranks_);
    for (std::size_t r = 0; r < ranks_; ++r) {
        send[r] = int(local * (first_col(r + 1) - first_col(r)));  // my rows of r's columns
        send_at[r] = int(local * first_col(r));
        receive[r] = int(rows_of(r) * mine);  // r's rows of my columns
        receive_at[r] = int(offsets_[r] * mine);
    }
    // y_ is the rank-ordered receive buffer before the application, x_ the send buffer after
    // it (two n × mine buffers rather than three: the buffers grow with N).
    MPI_Alltoallv(x, send.data(), send_at.data(), MPI_DOUBLE, y_.data(), receive.data(), receive_at.data(), MPI_DOUBLE,
                  comm_);
    for (std::size_t r = 0; r < ranks_; ++r)
        for (std::size_t c = 0; c < mine; ++c)
            std::copy_n(y_.data() + receive_at[r] + c * rows_of(r), rows_of(r), x_.data() + c * n + offsets_[r]);
    if (mine > 0) whole_.apply(x_.data(), y_.data(), mine);
    // Back: r's rows of my columns to r, my rows of every column from its owner.
    for (std::size_t r = 0; r < ranks_; ++r)
        for (std::size_t c = 0; c < mine; ++c)
            std::copy_n(y_.data() + c * n + offsets_[r], rows_of(r), x_.data() + receive_at[r] + c * rows_of(r));
    MPI_Alltoallv(x_.data(), receive.data(), receive_at.data(), MPI_DOUBLE, y, send.data(), send_at.data(), MPI_DOUBLE,
                  comm_);
}

std::size_t block_krylov_schur_basis(const BlockKrylovSchurOptions& options) {
    // SLEPc's ncv = max(2 nev, nev + 15) in blocks. For few wanted pairs the floor of six
    // blocks beyond them keeps the restarts few (a basis of little more than the wanted
    // pairs restarts many times, each restart costing applications); for many, 2 want is
    // as fast as a larger basis and smaller (jamvib-bench-spectrum --lowest).
    return options.basis ? options.basis : std::max(2 * options.want, options.want + 6 * options.block);
}

std::size_t lean_block_krylov_schur_basis(std::size_t want, std::size_t block) {
    return std::max(want + 4 * block, (3 * want + 1) / 2);
}

BlockKrylovSchurResult block_krylov_schur(BlockOperator& op, const Eigen::MatrixXd& deflation,
                                          const BlockKrylovSchurOptions& options) {
    Solver solver(op, deflation, options);
    return solver.run();
}

}  // namespace jamvib::detail
