// The one registration point of the spectrum solvers: which solver serves a request (dense
// or a SLEPc method), and inside the SLEPc methods which route (route_*.cpp, declared in
// routes.hpp) runs on which ranks.
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <string>

#include "core/logging.hpp"
#include "hessian/slab_placement.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "linalg/petsc_options.hpp"
#include "spectrum/plan.hpp"
#include "spectrum/routes.hpp"

namespace jamvib {

namespace {

/// The request as the SLEPc routes use it: PETSc's -jamvib_block B fills the block size
/// where the caller left it automatic. An explicit SolverTuning::block wins, and the option is
/// then not read (so that a command that checks for unused options reports it).
SpectrumRequest with_option_defaults(const SpectrumRequest& user_request) {
    SpectrumRequest request = user_request;
    if (request.tuning.block != SolverTuning::automatic_block) return request;
    PetscInt block = 0;
    PetscBool set = PETSC_FALSE;
    JAMVIB_PETSC(PetscOptionsGetInt(nullptr, nullptr, "-jamvib_block", &block, &set));
    if (set) {
        JAMVIB_VERIFY(block >= 0, "modes: -jamvib_block must be >= 0, got " + std::to_string(block));
        request.tuning.block = std::size_t(block);
    }
    return request;
}

/// The layout of a SLEPc solve: the request's, or with Layout::automatic on several ranks the
/// plan's choice by memory (plan_spectrum; its pair scan is O(N), nothing next to a solve).
Layout choose_layout(const Packing& packing, const PairLaw& law, const SpectrumRequest& request, SolverKind kind) {
    if (!request.distributed || world_size() == 1) return Layout::replicated;
    if (request.tuning.layout != Layout::automatic) return request.tuning.layout;
    SpectrumRequest as_run = request;
    as_run.solver = kind;
    const SpectrumPlan plan = plan_spectrum(packing, law, as_run);
    JAMVIB_LOG_DEBUG("spectrum", "layout %s (%s): %s", to_string(plan.chosen.layout).c_str(), plan.chosen.route.c_str(),
                     plan.reason.c_str());
    return plan.chosen.layout;
}

/// The team that shares independent work (inertia counts, slices, a split basis), each rank
/// with its own copy of K: every rank of a distributed request in the replicated layout; else
/// a team of one (K by rows over the ranks in the distributed layout, one factor shared).
route::Team choose_team(const SpectrumRequest& request, Layout layout) {
    route::Team team;
    if (request.distributed && layout == Layout::replicated && world_size() > 1) {
        team.comm = PETSC_COMM_WORLD;
        MPI_Comm_rank(team.comm, &team.rank);
        MPI_Comm_size(team.comm, &team.size);
    }
    return team;
}

/// Refuses MUMPS controls that are not numbers, and the order and workspace controls outside
/// MUMPS's domain (ICNTL(7) in 0..7, ICNTL(14) >= 0), for both PETSc's factors (no prefix,
/// st_) and MumpsCholesky, before any factor reads them: PETSc would stop with an error of its
/// own, and a negative relaxation gave wrong inertia counts rather than an error.
void verify_mumps_options() {
    for (const char* prefix : {"", "st_"})
        for (const char* kind : {"icntl", "cntl"})
            for (int i = 1; i <= (kind[0] == 'i' ? 60 : 15); ++i) {
                // The layout's own controls are read by nobody, so that they are reported unused.
                if (kind[0] == 'i' && (i == 5 || i == 18 || i == 20 || i == 21 || i == 28)) continue;
                const std::string name = std::string("-") + prefix + "mat_mumps_" + kind + "_" + std::to_string(i);
                char value[256] = {0};
                PetscBool set = PETSC_FALSE;
                JAMVIB_PETSC(PetscOptionsGetString(nullptr, nullptr, name.c_str(), value, sizeof value, &set));
                if (!set) continue;
                const std::string text = value;
                char* end = nullptr;
                errno = 0;
                const bool integer = kind[0] == 'i';
                const long n = integer ? std::strtol(value, &end, 10) : 0;
                const double x = integer ? 0.0 : std::strtod(value, &end);
                const bool number = !text.empty() && end && *end == '\0' && errno == 0 && (integer || std::isfinite(x));
                JAMVIB_VERIFY(number,
                              name + ": expected " + (integer ? "an integer" : "a number") + ", got '" + text + "'");
                if (!integer) continue;
                JAMVIB_VERIFY(i != 7 || (n >= 0 && n <= 7), name + ": MUMPS orderings are 0..7, got " + text);
                JAMVIB_VERIFY(i != 14 || n >= 0, name + ": a workspace relaxation in percent (>= 0), got " + text);
            }
}

/// PETSc options this solve sets where neither the caller nor the Session did: a MUMPS
/// factorization distributed over the ranks can run out of its estimated workspace at the
/// default 20 % margin (INFOG(1) = −9: how far the translations' near-zero pivots are delayed
/// depends on the order in which the ranks' contributions arrive), so the distributed layout
/// asks for 100 %, for the shift-and-invert factor (prefix st_) and the inertia counts' factor
/// (no prefix) (docs/design.md, "Memory per rank and the layout").
std::vector<petsc::OptionPair> distributed_mumps_defaults(const SpectrumRequest& request, const route::Team& team) {
    if (!request.distributed || team.size > 1 || world_size() == 1) return {};
    std::vector<petsc::OptionPair> out;
    for (const char* name : {"-st_mat_mumps_icntl_14", "-mat_mumps_icntl_14"}) {
        PetscBool set = PETSC_FALSE;
        JAMVIB_PETSC(PetscOptionsHasName(nullptr, nullptr, name, &set));
        if (!set) out.emplace_back(name, std::string("100"));
    }
    return out;
}

/// The lowest \p want modes: the block route where it serves them (up to a slice's worth on
/// one shift, the basis split by rows over the team; more by slices, each with a basis of
/// twice its own modes rather than one basis of twice all of them, which is faster for the
/// lowest ~1000: docs/design.md); else one slice per team rank; where K is distributed, the
/// block route on its one MUMPS factor; else SLEPc's Krylov–Schur on one factor.
/// Routes bounded by inertia counts (slices) return true; the others are certified by one
/// count afterwards (route::certify_lowest).
void solve_lowest(route::Problem& p, std::size_t want) {
    const auto solve = [&p](std::size_t w) {
        if (route::block_route(p.request, p.comm, p.s.n_dof, p.deflation.size(), w)) {
            if (w > p.slice_block && route::lowest_by_slices(p, w)) return true;
            route::lowest_by_row_split(p, w);
            return false;
        }
        if (p.team.size > 1) {
            route::lowest_by_rank_slices(p, w);
            return true;
        }
        int k_ranks = 1;  // ranks over which K is distributed
        MPI_Comm_size(p.comm, &k_ranks);
        if (k_ranks > 1 && route::block_basis_fits(p.request, p.s.n_dof, p.deflation.size(), w)) {
            route::lowest_by_distributed_block(p, w);
            return false;
        }
        route::lowest_on_one_factor(p, w);
        return false;
    };
    route::certify_lowest(p, want, solve(want), solve);
    for (double k : p.s.eigenvalues) {
        p.s.n_zero_unexpected += std::abs(k) < p.zero ? 1 : 0;
        p.s.n_negative += k <= -p.zero ? 1 : 0;
    }
}

/// Every mode of a range (or all modes): from ω = 0 with at most a slice's worth and no soft
/// modes, the lowest K on one positive-definite shift where the block route serves it; else
/// slices.
void solve_range(route::Problem& p) {
    route::InertiaCounter counter(p.A());
    const route::RangeCounts r = route::count_range(p, counter);
    if (route::slepc_slicing_asked(p.request)) {
        route::slice_by_slepc(p, counter, r.k_lo, r.k_hi);
    } else if (r.lowest > 0 && r.lowest <= p.slice_block
               && route::block_route(p.request, p.comm, p.s.n_dof, p.deflation.size(), r.lowest)) {
        counter.release();
        p.clock.mark("zero_count");
        route::range_as_lowest(p, r.lowest, r.k_hi);
    } else {
        route::slice_range(p, counter, r.k_lo, r.k_hi);
    }
    p.s.certified = true;  // every part matched an inertia count
}

/// The checks of a request that every route shares (compute_spectrum).
void verify_request(const PairLaw& law, const SpectrumRequest& request) {
    law.validate();
    using Which = SpectrumRequest::Which;
    if (request.which == Which::lowest) JAMVIB_VERIFY(request.count > 0, "modes: --lowest K needs K >= 1");
    if (request.which == Which::range)
        JAMVIB_VERIFY(request.omega_max > request.omega_min && request.omega_min >= 0,
                      "modes: --range W1:W2 needs 0 <= W1 < W2, got " + format_number(request.omega_min) + ":"
                          + format_number(request.omega_max));
}

}  // namespace

Spectrum compute_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    verify_request(law, request);
    const SolverKind kind = detail::resolve_solver(request, detail::reduced_rows(packing));
    if (kind == SolverKind::dense) {
        // Checked here, before the solve: the dense solver reads no PETSc option.
        const auto options = petsc::parse_options(request.solver_options, "modes: solver_options");
        JAMVIB_VERIFY(options.empty(),
                      "modes: solver_options apply to the SLEPc solvers; the dense solver reads none "
                      "(got "
                          + (options.empty() ? std::string() : options.front().first) + ")");
        return dense_spectrum(packing, law, request);
    }
    return slepc_spectrum(packing, law, request, kind);
}

namespace {

/// A SLEPc solve of \p kind in \p layout (Layout::automatic resolved by \p choose from the
/// request with its option defaults), K assembled by \p assemble on the communicator it is
/// given: the body every SLEPc entry shares.
template <typename Choose, typename Assemble>
Spectrum run_slepc(const SpectrumRequest& user_request, SolverKind kind, Choose choose, Assemble assemble) {
    JAMVIB_VERIFY(Session::active(), "modes: the SLEPc solvers need a jamvib::Session (PETSc is not initialized)");
    detail::verify_memory_per_rank(user_request.tuning.memory_per_rank);
    const petsc::ScopedOptions options(petsc::parse_options(user_request.solver_options, "modes: solver_options"),
                                       "modes: solver_options");
    const SpectrumRequest request = with_option_defaults(user_request);
    verify_mumps_options();
    JAMVIB_VERIFY(kind == SolverKind::shift_invert || kind == SolverKind::slicing,
                  "modes: slepc_spectrum runs shift-invert or slicing, not " + to_string(kind));
    const auto t0 = std::chrono::steady_clock::now();
    const Layout layout = choose(request);
    const route::Team team = choose_team(request, layout);
    const petsc::ScopedOptions mumps_defaults(distributed_mumps_defaults(request, team), "modes: MUMPS defaults");
    // K is distributed over the ranks only where no team holds it whole on each rank.
    const MPI_Comm comm = request.distributed && team.size == 1 ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
    route::Problem p(request, team, comm);
    p.s.solver = to_string(kind);
    p.s.layout = layout;
    if (!assemble(p)) return std::move(p.s);
    if (kind == SolverKind::shift_invert) {
        JAMVIB_VERIFY(request.which == SpectrumRequest::Which::lowest || request.which == SpectrumRequest::Which::all,
                      "modes: shift-invert computes the lowest K modes; use slicing for --range");
        const std::size_t want =
            request.which == SpectrumRequest::Which::all ? p.nontrivial : std::min(request.count, p.nontrivial);
        route::slepc_slicing_asked(request);  // refuses SLEPc's slicing options for the lowest K
        if (want == 0) return std::move(p.s);
        solve_lowest(p, want);
    } else {
        solve_range(p);
    }
    route::enforce_residuals(p);
    options.verify_used(request.distributed ? PETSC_COMM_WORLD : PETSC_COMM_SELF);  // collective as the solve
    p.s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return std::move(p.s);
}

}  // namespace

Spectrum slepc_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& user_request,
                        SolverKind kind) {
    return run_slepc(
        user_request, kind, [&](const SpectrumRequest& r) { return choose_layout(packing, law, r, kind); },
        [&](route::Problem& p) { return route::prepare(p, packing, law); });
}

namespace {

/// The counts of plan_spectrum from placed disks (collective).
detail::PairCounts placed_counts(const detail::PlacedDisks& placed, const PairLaw& law,
                                 const SpectrumRequest& request) {
    detail::PairCounts counts;
    const auto pairs = detail::count_pairs(placed, law, request.hessian.skip_rattlers, PETSC_COMM_WORLD);
    counts.disks = double(placed.layout.n);
    counts.rows = 2.0 * double(placed.layout.n_blocks);
    counts.pairs = pairs[0];
    counts.both_mobile = pairs[1];
    counts.strips = double(placed.strips);
    return counts;
}

/// Checks of a request for a packing held in parts, before anything is read of it.
void verify_slab_request(const PairLaw& law, const SpectrumRequest& request) {
    verify_request(law, request);
    JAMVIB_VERIFY(Session::active(),
                  "modes: a packing held in parts needs a jamvib::Session (PETSc is not initialized)");
    JAMVIB_VERIFY(request.distributed, "modes: a packing held in parts is solved over the ranks (request.distributed)");
}

}  // namespace

SpectrumPlan plan_spectrum(const PackingSlab& slab, const PairLaw& law, const SpectrumRequest& request,
                           const std::string& source) {
    verify_slab_request(law, request);
    const detail::PlacedDisks placed = detail::place_slab(slab, source, PETSC_COMM_WORLD);
    return detail::plan_from_counts(placed_counts(placed, law, request), law, request, true);
}

Spectrum compute_spectrum(const PackingSlab& slab, const PairLaw& law, const SpectrumRequest& request,
                          const std::string& source) {
    verify_slab_request(law, request);
    std::optional<detail::PlacedDisks> placed;
    placed.emplace(detail::place_slab(slab, source, PETSC_COMM_WORLD));
    const SolverKind kind = detail::resolve_solver(request, std::size_t(2 * placed->layout.n_blocks));
    Layout layout = world_size() > 1 ? request.tuning.layout : Layout::replicated;
    if (kind == SolverKind::dense) layout = Layout::replicated;  // small: the dense solver on every rank
    if (layout == Layout::automatic) {
        const SpectrumPlan plan = detail::plan_from_counts(placed_counts(*placed, law, request), law, request, true);
        JAMVIB_LOG_DEBUG("spectrum", "layout %s (%s): %s", to_string(plan.chosen.layout).c_str(),
                         plan.chosen.route.c_str(), plan.reason.c_str());
        layout = plan.chosen.layout;
    }
    if (layout == Layout::replicated && (world_size() > 1 || kind == SolverKind::dense)) {
        // The replicated layout (and the dense solver) hold the packing whole on every rank anyway.
        Packing whole = detail::gather_placed(*placed, PETSC_COMM_WORLD);
        placed.reset();
        SpectrumRequest replicated = request;
        replicated.tuning.layout = Layout::replicated;
        return compute_spectrum(whole, law, replicated);
    }
    return run_slepc(
        request, kind, [layout](const SpectrumRequest&) { return layout; },
        [&](route::Problem& p) {
            auto H = detail::assemble_placed(std::move(*placed), law, p.request.hessian, p.comm);
            placed.reset();
            return route::prepare(p, std::move(H));
        });
}

}  // namespace jamvib
