// The lowest K by jamvib's block Krylov–Schur on a team of P ≥ 1 ranks that each hold K (on
// one rank the split is the whole and every exchange a copy): each rank factors K − σI at σ
// just below 0 (CHOLMOD), the basis is split by rows over the team and each block's solves by
// columns (detail::RowSplitOperator). The Krylov process is the one-rank one (the same
// applications, the same eigenpairs to rounding), its Gram–Schmidt and solves shared; no
// inertia counts and no indefinite factorization are needed, which makes it faster than rank
// slices whose interior slice needs an LDLᵀ (docs/design.md, "The row-split basis",
// jamvib-bench-spectrum). Residuals and participation are summed from each rank's rows, so no
// vector is gathered unless the vectors are wanted.
#include <cmath>
#include <optional>

#include "jamvib/error.hpp"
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

/// Records the pairs from each rank's rows of \p V: residuals ‖Kv − kv‖ and participation
/// (K applied through the same split as the solve, whose disks are never cut: granule 2),
/// summed over the team; a vector is gathered only when the vectors are wanted.
void record_row_split_pairs(Problem& p, const BlockPairs& pairs, const detail::RowSplitOperator& op,
                            std::size_t block_size) {
    Mat A = p.A();
    const DistributedHessian& H = p.H;
    const SpectrumRequest& request = p.request;
    const Team& team = p.team;
    Spectrum& s = p.s;
    MatrixOperator K(A);
    detail::RowSplitOperator product(K, team.comm, 2);
    const Eigen::MatrixXd& V = pairs.result.vectors;
    const auto local = Eigen::Index(op.rows()), count = Eigen::Index(pairs.k.size());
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
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, team.comm);
    const auto P = std::size_t(team.size);
    std::vector<int> counts(P), displs(P);  // the split's rows per rank, for gathering vectors
    const int mine = int(local), first = int(op.first_row());
    MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, team.comm);
    MPI_Allgather(&first, 1, MPI_INT, displs.data(), 1, MPI_INT, team.comm);
    const detail::DofLayout& L = H.layout;
    std::vector<double> rows(request.vectors ? s.n_dof : 0);
    for (Eigen::Index i = 0; i < count; ++i) {
        const double* v = sums.data() + 4 * i;
        const double k = pairs.k[std::size_t(i)], norm2 = v[0];
        s.eigenvalues.push_back(k);
        s.frequencies.push_back(signed_frequency(k));
        s.residuals.push_back(std::sqrt(v[1] / norm2));
        s.participation.push_back(participation_ratio(v[2], v[3], L.n));
        if (!request.vectors) continue;
        MPI_Allgatherv(V.col(pairs.column[std::size_t(i)]).data(), int(local), MPI_DOUBLE, rows.data(), counts.data(),
                       displs.data(), MPI_DOUBLE, team.comm);
        std::vector<double> full(2 * L.n, 0.0);
        scatter_to_disks(L, rows.data(), 1.0 / std::sqrt(norm2), full);  // (every block is on this rank)
        s.eigenvectors.insert(s.eigenvectors.end(), full.begin(), full.end());
    }
}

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
    record_row_split_pairs(p, pairs, op, options.block);
    clock.mark("residuals");
}

}  // namespace jamvib::route
