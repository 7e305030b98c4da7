// The lowest K by jamvib's block Krylov–Schur with the basis split by rows over the ranks.
// On a team of P ≥ 1 ranks that each hold K (on one rank the split is the whole and every
// exchange a copy): each rank factors K − σI at σ just below 0 (CHOLMOD) and each block's
// solves are split by columns (detail::RowSplitOperator). The Krylov process is the one-rank
// one (the same applications, the same eigenpairs to rounding), its Gram–Schmidt and solves
// shared; no inertia counts and no indefinite factorization are needed, which makes it faster
// than rank slices whose interior slice needs an LDLᵀ (docs/design.md, "The row-split basis",
// jamvib-bench-spectrum). Where K is distributed (Layout::distributed), one MUMPS factor over
// the ranks solves each block in one call, the basis by K's own rows. Residuals and
// participation are summed from each rank's rows, so no vector is gathered unless the vectors
// are wanted, and then not with VectorsLayout::distributed: each rank keeps one interval of
// disks (DiskIntervalExchange).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numeric>
#include <optional>
#include <vector>

#include "core/packing_checks.hpp"
#include "jamvib/error.hpp"
#include "linalg/mumps_cholesky.hpp"
#include "spectrum/routes.hpp"

namespace jamvib::route {

namespace {

/// Every team rank's CHOLMOD factor of K − σI into \p whole (an error on any rank is thrown
/// on all).
void factor_on_team(Mat A, double sigma, const Team& team, std::optional<detail::ShiftInverse>& whole) {
    std::string failure;
    try {
        whole.emplace(A, sigma, true);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    agree_on_failure(failure, team);
    release_free_heap();
}

/// The move of eigenvector entries from K's rows to disk intervals (VectorsLayout::distributed):
/// a rank's rows are blocks in K's spatial order (detail::DofLayout), scattered over the disk
/// order, and go to the ranks whose intervals hold their disks, one all-to-all a vector. The
/// intervals split [0, N) evenly in disk order (rattlers included: each holds two entries a
/// disk), as a slab read splits the packing file (read_packing_slab).
class DiskIntervalExchange {
public:
    /// This rank's rows are \p blocks blocks, of the disks \p disks, of a packing of \p n
    /// disks (collective).
    DiskIntervalExchange(std::size_t n, const std::uint32_t* disks, std::int64_t blocks, MPI_Comm comm) : comm_(comm) {
        int rank = 0, ranks = 1;
        MPI_Comm_rank(comm, &rank);
        MPI_Comm_size(comm, &ranks);
        const auto P = std::size_t(ranks);
        auto start = [&](std::size_t q) { return detail::even_split_first(n, q, P); };
        first_disk_ = start(std::size_t(rank));
        end_disk_ = start(std::size_t(rank) + 1);
        // Counting sort of this rank's blocks by the rank that holds their disk.
        std::vector<int> owner(static_cast<std::size_t>(blocks));
        send_counts_.assign(P, 0);
        for (std::int64_t j = 0; j < blocks; ++j) {
            const std::size_t to = detail::even_split_rank(disks[j], n, P);
            owner[std::size_t(j)] = int(to);
            ++send_counts_[to];
        }
        send_displs_.assign(P, 0);
        std::partial_sum(send_counts_.begin(), send_counts_.end() - 1, send_displs_.begin() + 1);
        send_order_.resize(std::size_t(blocks));
        std::vector<int> fill = send_displs_;
        std::vector<std::uint32_t> send_disk(static_cast<std::size_t>(blocks));
        for (std::int64_t j = 0; j < blocks; ++j) {
            const int at = fill[std::size_t(owner[std::size_t(j)])]++;
            send_order_[std::size_t(at)] = j;
            send_disk[std::size_t(at)] = disks[j];
        }
        recv_counts_.assign(P, 0);
        MPI_Alltoall(send_counts_.data(), 1, MPI_INT, recv_counts_.data(), 1, MPI_INT, comm);
        recv_displs_.assign(P, 0);
        std::partial_sum(recv_counts_.begin(), recv_counts_.end() - 1, recv_displs_.begin() + 1);
        recv_disk_.resize(std::size_t(recv_displs_.back() + recv_counts_.back()));
        MPI_Alltoallv(send_disk.data(), send_counts_.data(), send_displs_.data(), MPI_UINT32_T, recv_disk_.data(),
                      recv_counts_.data(), recv_displs_.data(), MPI_UINT32_T, comm);
        // From here on the counts are of doubles: two a block.
        for (auto* v : {&send_counts_, &send_displs_, &recv_counts_, &recv_displs_})
            for (int& c : *v) c *= 2;
        send_.resize(2 * send_order_.size());
        recv_.resize(2 * recv_disk_.size());
    }
    [[nodiscard]] std::size_t first_disk() const noexcept { return first_disk_; }
    [[nodiscard]] std::size_t end_disk() const noexcept { return end_disk_; }

    /// This rank's rows \p rows of one vector, times \p scale, into \p out: this rank's
    /// interval ([2 (end − first)], disk d at 2 (d − first); rattler entries untouched).
    /// Collective.
    void move(const double* rows, double scale, double* out) {
        for (std::size_t i = 0; i < send_order_.size(); ++i) {
            const std::size_t j = std::size_t(send_order_[i]);
            send_[2 * i] = scale * rows[2 * j];
            send_[2 * i + 1] = scale * rows[2 * j + 1];
        }
        MPI_Alltoallv(send_.data(), send_counts_.data(), send_displs_.data(), MPI_DOUBLE, recv_.data(),
                      recv_counts_.data(), recv_displs_.data(), MPI_DOUBLE, comm_);
        for (std::size_t i = 0; i < recv_disk_.size(); ++i) {
            const std::size_t at = 2 * (recv_disk_[i] - first_disk_);
            out[at] = recv_[2 * i];
            out[at + 1] = recv_[2 * i + 1];
        }
    }

private:
    MPI_Comm comm_;
    std::size_t first_disk_ = 0, end_disk_ = 0;
    std::vector<int> send_counts_, send_displs_, recv_counts_, recv_displs_;
    std::vector<std::int64_t> send_order_;  ///< this rank's blocks (local index) in send order
    std::vector<std::uint32_t> recv_disk_;  ///< the disk of each block received, in receive order
    std::vector<double> send_, recv_;
};

/// Records the pairs from each rank's rows of \p V (rows [first_row, first_row +
/// product.rows()) of K, in rank order over \p comm): residuals ‖Kv − kv‖ and participation
/// (K applied by \p product, whose rows never cut a disk), summed over \p comm; the vectors,
/// when wanted, gathered on every rank or (VectorsLayout::distributed on several ranks) moved
/// to the ranks' disk intervals (DiskIntervalExchange).
void record_split_pairs(Problem& p, const BlockPairs& pairs, detail::BlockOperator& product, std::size_t first_row,
                        MPI_Comm comm, std::size_t block_size) {
    const DistributedHessian& H = p.H;
    const SpectrumRequest& request = p.request;
    Spectrum& s = p.s;
    const Eigen::MatrixXd& V = pairs.result.vectors;
    const auto local = Eigen::Index(product.rows()), count = Eigen::Index(pairs.k.size());
    const auto block = Eigen::Index(std::max<std::size_t>(block_size, 1));
    std::vector<double> sums(4 * std::size_t(count), 0.0);  // ‖v‖², ‖Kv − kv‖², Σ e², Σ e⁴
    for (Eigen::Index c0 = 0; c0 < count; c0 += block) {
        const Eigen::Index cols = std::min(block, count - c0);
        Eigen::MatrixXd X(local, cols), KX(local, cols);
        for (Eigen::Index j = 0; j < cols; ++j) X.col(j) = V.col(pairs.column[std::size_t(c0 + j)]);
        product.apply(X.data(), KX.data(), std::size_t(cols));
        for (Eigen::Index j = 0; j < cols; ++j) {
            double* out = sums.data() + 4 * (c0 + j);
            out[0] = X.col(j).squaredNorm();
            out[1] = (KX.col(j) - pairs.k[std::size_t(c0 + j)] * X.col(j)).squaredNorm();
            add_block_sums(X.col(j).data(), local / 2, out + 2);
        }
    }
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, comm);
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    const auto P = std::size_t(ranks);
    const detail::DofLayout& L = H.layout;
    const bool distribute = request.vectors && request.vectors_layout == VectorsLayout::distributed && P > 1;
    // The disks of this rank's rows: every block's disk is known where the whole packing is;
    // from slabs only this rank's own, which are then its rows.
    const auto first_block = std::int64_t(first_row / 2);
    const std::uint32_t* disks = L.disk_of_block.empty() ? L.owned_disks.data() + (first_block - L.first_block)
                                                         : L.disk_of_block.data() + first_block;
    std::optional<DiskIntervalExchange> exchange;
    std::vector<int> counts, displs;  // rows per rank, for gathering vectors
    std::vector<double> rows;
    std::vector<std::uint32_t> all_disks;  // every block's disk, for gathered vectors
    if (distribute) {
        exchange.emplace(L.n, disks, std::int64_t(local / 2), comm);
        s.vectors_layout = VectorsLayout::distributed;
        s.vectors_first_disk = exchange->first_disk();
        s.vectors_end_disk = exchange->end_disk();
        s.eigenvectors.reserve(s.eigenvectors.size() + std::size_t(count) * s.vector_length());
    } else if (request.vectors) {
        counts.resize(P);
        displs.resize(P);
        const int mine = int(local), first = int(first_row);
        MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
        MPI_Allgather(&first, 1, MPI_INT, displs.data(), 1, MPI_INT, comm);
        rows.resize(s.n_dof);
        all_disks = detail::gathered_disks_of_blocks(L, comm);
    }
    for (Eigen::Index i = 0; i < count; ++i) {
        const double* v = sums.data() + 4 * i;
        const double k = pairs.k[std::size_t(i)], norm2 = v[0];
        s.eigenvalues.push_back(k);
        s.frequencies.push_back(signed_frequency(k));
        s.residuals.push_back(std::sqrt(v[1] / norm2));
        s.participation.push_back(participation_ratio(v[2], v[3], L.n));
        if (!request.vectors) continue;
        const double scale = 1.0 / std::sqrt(norm2);
        const double* mine = V.col(pairs.column[std::size_t(i)]).data();
        if (distribute) {
            const std::size_t at = s.eigenvectors.size();
            s.eigenvectors.resize(at + s.vector_length(), 0.0);
            exchange->move(mine, scale, s.eigenvectors.data() + at);
            continue;
        }
        MPI_Allgatherv(mine, int(local), MPI_DOUBLE, rows.data(), counts.data(), displs.data(), MPI_DOUBLE, comm);
        std::vector<double> full(2 * L.n, 0.0);
        // Every block's rows are in `rows` now.
        scatter_to_disks(all_disks.data(), L.n_blocks, rows.data(), scale, full);
        s.eigenvectors.insert(s.eigenvectors.end(), full.begin(), full.end());
    }
}

/// (K − σI)⁻¹ on this rank's rows of a K distributed over the ranks: one MUMPS factor, each
/// block of columns solved in one call (collective).
class DistributedInverse final : public detail::BlockOperator {
public:
    DistributedInverse(const detail::MumpsCholesky& factor, std::size_t local_rows)
        : factor_(factor), rows_(local_rows) {}
    [[nodiscard]] std::size_t rows() const override { return rows_; }
    void apply(const double* x, double* y, std::size_t cols) override { factor_.solve(x, y, cols); }

private:
    const detail::MumpsCholesky& factor_;
    std::size_t rows_;
};

}  // namespace

void lowest_by_row_split(Problem& p, std::size_t want) {
    const Team& team = p.team;
    Spectrum& s = p.s;
    StageClock& clock = p.clock;
    const double sigma = p.shift;
    std::optional<detail::ShiftInverse> whole;
    factor_on_team(p.A(), sigma, team, whole);
    clock.mark("factor");
    detail::RowSplitOperator op(*whole, team.comm, 2);
    const Eigen::MatrixXd d =
        deflation_matrix(p.deflation, s.n_dof).middleRows(Eigen::Index(op.first_row()), Eigen::Index(op.rows()));
    auto options = block_options(p.request, want, p.tol);
    options.comm = team.comm;
    const BlockPairs pairs = block_pairs(op, d, sigma, options);
    // The factor and the solves' buffers are done with; the residual products below would
    // otherwise add to the solve's peak memory (op is not applied again).
    whole.reset();
    release_free_heap();
    clock.mark("solve");
    MatrixOperator K(p.A());
    detail::RowSplitOperator product(K, team.comm, 2);
    record_split_pairs(p, pairs, product, op.first_row(), team.comm, options.block);
    clock.mark("residuals");
}

void lowest_by_distributed_block(Problem& p, std::size_t want) {
    Mat A = p.A();
    PetscInt first = 0, end = 0;
    JAMVIB_PETSC(MatGetOwnershipRange(A, &first, &end));
    const auto local = std::size_t(end - first);
    // What the assembly and k_max freed goes back to the system before the factor is the
    // largest allocation of the solve. σ < 0 lies below a stable packing's spectrum, so the
    // unpivoted factorization is asked for (MumpsCholesky pivots where that is not so).
    release_free_heap();
    auto factor = std::make_unique<detail::MumpsCholesky>(A, p.shift, true);
    release_free_heap();
    p.clock.mark("factor");
    DistributedInverse op(*factor, local);
    auto options = block_options(p.request, want, p.tol);
    options.comm = p.comm;
    options.basis = detail::lean_block_krylov_schur_basis(want, options.block);
    const BlockPairs pairs = block_pairs(op, deflation_matrix(p.deflation, local), p.shift, options);
    factor.reset();  // before the residual products, as in lowest_by_row_split
    release_free_heap();
    p.clock.mark("solve");
    MatrixOperator K(A);
    record_split_pairs(p, pairs, K, std::size_t(first), p.comm, options.block);
    p.clock.mark("residuals");
}

}  // namespace jamvib::route
