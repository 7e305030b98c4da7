// The lowest K on a team of P ranks as P inertia-bounded slices, one per rank, each on its
// own copy of K: [0, σ_top) is cut into P slices of about want/P modes, found from MUMPS
// inertias around a first guess, and each rank solves its slice (the lowest one by
// shift-invert at 0 with the translations deflated). The route where the block route does not
// apply (SolverTuning::block = 0, or a block basis beyond half the space).
#include <cmath>
#include <limits>
#include <numeric>

#include "jamvib/error.hpp"
#include "spectrum/routes.hpp"

namespace jamvib::route {

namespace {

/// The P slices of [−∞, σ_top) holding the lowest \p want modes (in 2D the mode count grows
/// ~linearly in k at low k): from first_guess_k, corrected by linear extrapolation from the
/// counts until ν(σ_top) holds all wanted modes and every slice holds between a quarter and
/// twice its share of \p weight.
std::vector<Slice> bracket_rank_slices(Problem& p, std::size_t want, const std::vector<double>& weight) {
    const Team& team = p.team;
    Spectrum& s = p.s;
    const std::size_t nontrivial = p.nontrivial;
    const auto P = std::size_t(team.size);
    const auto removed = std::int64_t(s.n_zero_removed);
    double top = first_guess_k(want, s);  // guess for k_want
    std::vector<double> ends(P, 0.0);
    const double total_weight = std::accumulate(weight.begin(), weight.end(), 0.0);
    std::partial_sum(weight.begin(), weight.end(), ends.begin());
    for (double& e : ends) e /= total_weight;
    std::vector<double> sigmas;
    std::vector<std::int64_t> counts;
    InertiaCounter counter(p.A());
    for (int round = 0;; ++round) {
        // P points: the slice ends at top times the cumulative shares (linear mode count).
        sigmas.clear();
        for (std::size_t j = 0; j < P; ++j) sigmas.push_back(top * ends[j]);
        counts = counts_below(counter, sigmas, team);
        for (auto& c : counts) c -= removed;  // non-trivial modes below each σ
        bool even = counts.back() >= std::int64_t(want);
        const bool bracketed = even;
        for (std::size_t j = 0; j < P && even; ++j) {
            const double share = double(want) * weight[j] / total_weight;
            const double in_slice = double(counts[j] - (j == 0 ? 0 : counts[j - 1]));
            even = in_slice >= 0.25 * share && in_slice <= 2.0 * share;
        }
        // Evenness only balances the work; after two re-aims any bracket of all wanted modes does.
        if (even || (round >= 2 && bracketed)) break;
        if (round >= 8)
            numerical_error("modes: could not bracket the lowest " + std::to_string(want) + " modes by inertia (last: "
                            + std::to_string(counts.back()) + " below " + format_number(top) + ")");
        // Re-aim at k_want by the measured slope, 4 % above it (modes found above the wanted
        // ones are wasted work); if nothing is below yet, ×4.
        const std::int64_t c = counts.back();
        top = c > 0 ? 1.04 * top * double(want) / double(c) : 4.0 * top;
        if (counts.back() >= std::int64_t(nontrivial)) top = std::min(top, sigmas.back());
    }
    counter.release();
    p.clock.mark("inertia");
    std::vector<Slice> slices;
    for (std::size_t j = 0; j < P; ++j) {
        const double a = j == 0 ? -std::numeric_limits<double>::infinity() : sigmas[j - 1];
        slices.push_back({a, sigmas[j], j == 0 ? removed : counts[j - 1] + removed, counts[j] + removed});
    }
    return slices;
}

}  // namespace

void lowest_by_rank_slices(Problem& p, std::size_t want) {
    Mat A = p.A();
    const DistributedHessian& H = p.H;
    const SpectrumRequest& request = p.request;
    const MPI_Comm comm = p.comm;
    const Team& team = p.team;
    Spectrum& s = p.s;
    StageClock& clock = p.clock;
    const double tol = p.tol;
    const std::size_t nontrivial = p.nontrivial;
    const std::vector<Vec>& deflation = p.deflation;
    const auto P = std::size_t(team.size);
    // Shares of the modes per rank. The lowest slice is positive definite and factored by
    // CHOLMOD, whose solves are cheaper than the interior slices' MUMPS LDLᵀ. With SLEPc's
    // single-vector Krylov–Schur the per-mode costs of the slices vary more between packings
    // than they differ: equal shares. With the block route, whose solves are blocks, the
    // MUMPS slice costs more per mode: the lowest slice takes 1.4 shares there
    // (docs/design.md, "Block Krylov–Schur"; jamvib-bench-spectrum with --slice-modes 0).
    std::vector<double> weight(P, 1.0);
    if (request.tuning.block > 0) weight[0] = 1.4;
    const std::vector<Slice> slices = bracket_rank_slices(p, want, weight);
    std::string failure;
    const auto t_solve = std::chrono::steady_clock::now();
    try {
        // Slice j on rank j: the weights above already balance the ranks.
        std::unique_ptr<detail::ShiftInverse> op;
        for (std::size_t j = 0; j < slices.size(); ++j)
            if (int(j) == team.rank)
                solve_slice(A, H, request, comm, slices[j], tol, nontrivial, deflation, s, op, p.shift);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    std::vector<double> own(P, 0.0);
    own[std::size_t(team.rank)] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_solve).count();
    agree_on_failure(failure, team);
    clock.mark("solve");
    MPI_Allreduce(MPI_IN_PLACE, own.data(), int(P), MPI_DOUBLE, MPI_SUM, team.comm);
    for (std::size_t r = 0; r < P; ++r)
        s.stage_seconds.emplace_back(
            "solve_rank_" + std::to_string(r) + "_" + std::to_string(slices[r].count()) + "_modes", own[r]);
    merge_over_team(s, team, request.vectors);
    // The slices hold every mode below σ_top (≥ want of them): keep the lowest want.
    if (s.size() > want) keep_lowest(s, want, request.vectors);
    s.slices = slices.size();
    clock.mark("merge");
}

}  // namespace jamvib::route
