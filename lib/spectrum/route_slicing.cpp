// Spectrum slicing: every mode in an interval by slices cut with MUMPS inertias, each solved
// by shift-and-invert at its centre and checked against its inertia count; and the lowest K
// beyond a slice's worth as the slices of [0, k_top). SLEPc's built-in EPS_ALL slicing runs
// where the options ask for it (route_slepc_slicing.cpp; docs/design.md, "Spectrum slicing
// driver", "SLEPc's own slicing").
#include <cmath>
#include <limits>
#include <numeric>

#include "jamvib/error.hpp"
#include "spectrum/routes.hpp"

namespace jamvib::route {

namespace {

/// Cuts [k_lo, k_hi) into slices of at most \p block modes by MUMPS inertias. First cut:
/// uniform in k with as many slices as ν(k_hi) − ν(k_lo) needs (in 2D the low-frequency mode
/// count grows ~linearly in k = ω², so the slices come out nearly even); then every slice
/// that still holds more than \p block modes is halved, all halvings of a round counted at
/// once over the team.
std::vector<Slice> make_slices(InertiaCounter& count, double k_lo, double k_hi, std::size_t block, const Team& team) {
    const auto ends = counts_below(count, {k_lo, k_hi}, team);
    const std::int64_t total = ends[1] - ends[0];
    if (total <= 0) return {};
    // Aim at 3/4 of the block so that an uneven density rarely forces a halving round.
    const std::size_t pieces = std::max<std::size_t>(1, (4 * std::size_t(total) + 3 * block - 1) / (3 * block));
    std::vector<double> cuts;
    for (std::size_t j = 1; j < pieces; ++j) cuts.push_back(k_lo + (k_hi - k_lo) * double(j) / double(pieces));
    const auto inner = counts_below(count, cuts, team);
    std::vector<Slice> todo, done;
    for (std::size_t j = 0; j < pieces; ++j) {
        const double a = j == 0 ? k_lo : cuts[j - 1], b = j + 1 == pieces ? k_hi : cuts[j];
        const std::int64_t na = j == 0 ? ends[0] : inner[j - 1], nb = j + 1 == pieces ? ends[1] : inner[j];
        todo.push_back({a, b, na, nb});
    }
    while (!todo.empty()) {
        std::vector<Slice> split;
        for (const Slice& sl : todo) {
            if (sl.count() <= 0) continue;
            if (std::size_t(sl.count()) <= block || sl.b - sl.a < 1e-12 * sl.b) done.push_back(sl);
            else split.push_back(sl);
        }
        todo.clear();
        if (split.empty()) break;
        std::vector<double> mids;
        for (const Slice& sl : split) mids.push_back(0.5 * (sl.a + sl.b));
        const auto below_mid = counts_below(count, mids, team);
        for (std::size_t j = 0; j < split.size(); ++j) {
            todo.push_back({split[j].a, mids[j], split[j].below_a, below_mid[j]});
            todo.push_back({mids[j], split[j].b, below_mid[j], split[j].below_b});
        }
    }
    std::sort(done.begin(), done.end(), [](const Slice& x, const Slice& y) { return x.a < y.a; });
    return done;
}

/// Which team rank solves each slice: largest first onto the least loaded rank (the cost of a
/// slice grows with its mode count), deterministic so every rank computes the same table.
std::vector<int> assign_slices(const std::vector<Slice>& slices, int ranks) {
    std::vector<std::size_t> order(slices.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return slices[x].count() > slices[y].count(); });
    std::vector<std::int64_t> load(std::size_t(ranks), 0);
    std::vector<int> owner(slices.size(), 0);
    for (std::size_t j : order) {
        const auto r = std::size_t(std::min_element(load.begin(), load.end()) - load.begin());
        owner[j] = int(r);
        load[r] += slices[j].count() + 8;  // + a factorization's worth of fixed cost
    }
    return owner;
}

}  // namespace

/// A lower end at the zero threshold: zero modes just below it would stall the slice solves
/// (they are the dominant modes of the inverted operator at a shift next to 0). So the lowest
/// modes up to the first nonzero one are computed by shift-invert (translations deflated) and
/// the slicing interval starts halfway to that mode, which this returns; unexpected zero modes
/// are returned from that run, negative ones counted.
double start_above_zero_modes(Problem& p) {
    Mat A = p.A();
    const DistributedHessian& H = p.H;
    const SpectrumRequest& request = p.request;
    const MPI_Comm comm = p.comm;
    const Team& team = p.team;
    Spectrum& s = p.s;
    const std::vector<Vec>& deflation = p.deflation;
    const double zero = p.zero, tol = p.tol;
    const std::size_t soft = s.n_negative + s.n_zero_unexpected;
    // Every team rank runs this small solve on its own copy (the slices need k_lo on
    // all of them); rank 0's values are the ones used and returned.
    double first = 0;
    std::string failure;
    try {
        petsc::EpsHandle low;
        run_shift_invert(low, A, comm, "jamvib_soft_", p.shift, soft + 1, tol, deflation, false);
        PetscInt nconv = 0;
        JAMVIB_PETSC(EPSGetConverged(low.get(), &nconv));
        std::vector<double> lowest;
        for (PetscInt i = 0; i < nconv; ++i) {
            PetscScalar k = 0;
            JAMVIB_PETSC(EPSGetEigenvalue(low.get(), i, &k, nullptr));
            lowest.push_back(double(k));
        }
        std::sort(lowest.begin(), lowest.end());
        first = lowest[soft];
        if (first <= zero)
            numerical_error("modes: shift-invert found more zero modes than the inertia count (" + std::to_string(soft)
                            + ")");
        if (s.n_zero_unexpected > 0 && team.rank == 0)
            collect(
                low.get(), H, request, comm, s, [&](double k) { return std::abs(k) < zero; }, soft);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    agree_on_failure(failure, team);
    MPI_Bcast(&first, 1, MPI_DOUBLE, 0, team.comm);
    return 0.5 * first;
}

namespace {

/// Cuts [k_lo, k_hi) into slices of at most p.slice_block modes (releasing \p counter), deals
/// them over the team and solves each rank's share, then merges the pairs on every rank.
void solve_slices(Problem& p, InertiaCounter& counter, double k_lo, double k_hi) {
    Mat A = p.A();
    const DistributedHessian& H = p.H;
    const SpectrumRequest& request = p.request;
    const MPI_Comm comm = p.comm;
    const Team& team = p.team;
    Spectrum& s = p.s;
    StageClock& clock = p.clock;
    const double tol = p.tol;
    const std::size_t nontrivial = p.nontrivial, slice_block = p.slice_block;
    const std::vector<Vec>& deflation = p.deflation;
    const std::vector<Slice> slices = make_slices(counter, k_lo, k_hi, slice_block, team);
    counter.release();
    clock.mark("inertia");
    std::string failure;
    try {
        const std::vector<int> owner = assign_slices(slices, team.size);
        std::unique_ptr<detail::ShiftInverse> op;
        for (std::size_t j = 0; j < slices.size(); ++j)
            if (owner[j] == team.rank)
                solve_slice(A, H, request, comm, slices[j], tol, nontrivial, deflation, s, op, p.shift);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    agree_on_failure(failure, team);
    clock.mark("slices");
    if (team.size > 1) merge_over_team(s, team, request.vectors);
    clock.mark("merge");
    s.slices = slices.size();
}

/// The converged eigenvalues of \p eps, in SLEPc's order.
std::vector<double> converged_eigenvalues(EPS eps) {
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps, &nconv));
    std::vector<double> found;
    for (PetscInt i = 0; i < nconv; ++i) {
        PetscScalar k = 0;
        JAMVIB_PETSC(EPSGetEigenvalue(eps, i, &k, nullptr));
        found.push_back(double(k));
    }
    return found;
}

/// How many of \p found lie in [a, b), and how many within \p edge of either end: a mode
/// within rounding of a slice end may be counted on either side by the inertia; [a, b)
/// membership decides, so no mode is lost or returned twice between neighbouring slices.
std::pair<std::size_t, std::size_t> count_in_slice(const std::vector<double>& found, const Slice& sl, double edge) {
    std::size_t inside = 0, at_edge = 0;
    for (const double k : found) {
        inside += k >= sl.a && k < sl.b ? 1 : 0;
        at_edge += (std::abs(k - sl.a) < edge || std::abs(k - sl.b) < edge) ? 1 : 0;
    }
    return {inside, at_edge};
}

}  // namespace

/// Solves one slice by shift-invert at its centre, translations deflated: the count =
/// ν(b) − ν(a) modes of [a, b) are exactly the `count` eigenvalues nearest the centre, so
/// `count` plus a margin is asked for (more if some are missed), and the slice must return
/// exactly its inertia count. Block Krylov–Schur on this rank's factor where block_route
/// allows (the factor then serves every attempt), SLEPc's Krylov–Schur otherwise. \p op is
/// this rank's shift-invert operator from an earlier slice (null at first): it is refactored
/// at this slice's centre, keeping its symbolic analysis (about half the cost of a
/// fresh factorization). Appends the pairs to \p s.
void solve_slice(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, const Slice& sl,
                 double tol, std::size_t nontrivial, const std::vector<Vec>& deflation, Spectrum& s,
                 std::unique_ptr<detail::ShiftInverse>& op, double lowest_shift) {
    const auto count = std::size_t(sl.count());
    // The lowest slice (a = −∞, from 0 up) is solved at a target just below 0, where K − σI
    // is positive definite even with the translations (which are deflated).
    const bool lowest = std::isinf(sl.a);
    const double centre = lowest ? lowest_shift : 0.5 * (sl.a + sl.b);
    const auto inside_slice = [&](double k) { return k >= sl.a && k < sl.b; };
    // A margin of neighbours in the basis (only the slice's own modes must converge); count/8
    // is no slower than larger margins (jamvib-bench-spectrum --slice-modes).
    std::size_t want = count + std::max<std::size_t>(4, count / 8);
    bool factored = false;
    Eigen::MatrixXd deflation_columns;
    for (int attempt = 0;; ++attempt) {
        const std::size_t ask = std::min(want, nontrivial);
        const bool block = block_route(request, comm, s.n_dof, deflation.size(), ask);
        petsc::EpsHandle slice;
        BlockPairs pairs;
        std::vector<double> found;
        if (block) {
            if (!factored) {
                if (op) op->shift_to(centre, lowest);
                else op = std::make_unique<detail::ShiftInverse>(A, centre, lowest);
                deflation_columns = deflation_matrix(deflation, s.n_dof);
                factored = true;
            }
            // Only the slice's own modes must converge; the extra ones asked for are its
            // neighbours' and serve as a margin in the basis.
            detail::BlockKrylovSchurOptions o = block_options(request, ask, tol);
            o.converge = std::min(count, ask);
            pairs = block_pairs(*op, deflation_columns, centre, o);
            found = pairs.k;
        } else {
            slice = setup_sinvert(A, comm, nullptr, centre, ask, tol, deflation, lowest, true);
            JAMVIB_PETSC(EPSSolve(slice.get()));
            found = converged_eigenvalues(slice.get());
        }
        const auto [inside, at_edge] = count_in_slice(found, sl, s.zero_threshold);
        const auto diff = inside > count ? inside - count : count - inside;
        if (diff <= at_edge && (inside >= count || attempt > 0)) {
            if (block) record_block_pairs(pairs, H, request, comm, s, inside_slice);
            else collect(slice.get(), H, request, comm, s, inside_slice, inside);
            return;
        }
        if (inside > count || attempt >= 4 || want >= nontrivial)
            numerical_error("modes: slice [" + format_number(sl.a) + ", " + format_number(sl.b) + ") holds "
                            + std::to_string(count) + " modes by inertia, shift-invert found "
                            + std::to_string(inside));
        want *= 2;
    }
}

void slice_range(Problem& p, InertiaCounter& counter, double k_lo, double k_hi) {
    const std::size_t soft = p.s.n_negative + p.s.n_zero_unexpected;
    if (k_lo <= p.zero && p.nontrivial > soft) k_lo = start_above_zero_modes(p);
    p.clock.mark("zero_count");
    if (k_hi > k_lo) solve_slices(p, counter, k_lo, k_hi);
}

/// k_top: the first guess of first_guess_k, re-aimed by the measured counts until
/// ν(k_top) − ν(0) is between want and 1.1 want + 8 (modes above the wanted ones are wasted
/// work; after three re-aims any bracket does). The pairs above the lowest `want` are dropped.
bool lowest_by_slices(Problem& p, std::size_t want) {
    Mat A = p.A();
    const SpectrumRequest& request = p.request;
    const Team& team = p.team;
    Spectrum& s = p.s;
    const double zero = p.zero;
    InertiaCounter counter(A);
    const auto c = counts_below(counter, {-zero, zero}, team);
    if (c[0] != 0 || c[1] - c[0] != std::int64_t(s.n_zero_removed)) {
        counter.release();
        return false;
    }
    const std::int64_t below_zero = c[1];
    double top = first_guess_k(want, s);
    for (int round = 0;; ++round) {
        const std::int64_t found = counts_below(counter, {top}, team)[0] - below_zero;
        const auto w = std::int64_t(want);
        if (found >= w && (found <= w + w / 10 + 8 || round >= 3)) break;
        if (round >= 8)
            numerical_error("modes: could not bracket the lowest " + std::to_string(want) + " modes by inertia (last: "
                            + std::to_string(found) + " below " + format_number(top) + ")");
        top = found > 0 ? top * double(want) / double(found) * 1.04 : 4.0 * top;
    }
    slice_range(p, counter, zero, top);
    if (s.size() < want)
        numerical_error("modes: slicing returned " + std::to_string(s.size()) + " of the lowest " + std::to_string(want)
                        + " modes");
    keep_lowest(s, want, request.vectors);
    s.solver = to_string(SolverKind::slicing);  // what ran (the request was shift-invert)
    return true;
}

}  // namespace jamvib::route
