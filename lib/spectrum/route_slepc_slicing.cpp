// Every mode of an interval by SLEPc's own spectrum slicing (EPS_ALL with Krylov–Schur and
// MUMPS inertias), for users who ask for it with `-eps_all` or SLEPc's slicing options.
// SLEPc's slicing accepts no deflation space, so the translations are kept out of it by the
// interval instead: its lower end lies above the zero threshold — halfway to the first
// non-zero mode when the range starts at ω = 0 (start_above_zero_modes) — so they are never
// in a slice, and K itself is used unchanged (a factorable sparse matrix, as the inertias
// need; docs/design.md, "SLEPc's own slicing"). The pairs are checked against jamvib's own
// inertia count of the interval.
#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"
#include "spectrum/routes.hpp"

namespace jamvib::route {

namespace {

/// Options that configure SLEPc's spectrum slicing (and nothing else).
constexpr const char* slicing_options[] = {"-eps_all",
                                           "-eps_krylovschur_partitions",
                                           "-eps_krylovschur_detect_zeros",
                                           "-eps_krylovschur_nev",
                                           "-eps_krylovschur_ncv",
                                           "-eps_krylovschur_mpd"};

bool has_option(const char* name) {
    PetscBool set = PETSC_FALSE;
    JAMVIB_PETSC(PetscOptionsHasName(nullptr, nullptr, name, &set));
    return set == PETSC_TRUE;
}

}  // namespace

bool slepc_slicing_asked(const SpectrumRequest& request) {
    JAMVIB_VERIFY(!has_option("-eps_interval"),
                  "modes: -eps_interval: give the interval as --range W1:W2 (frequencies; jamvib passes k = omega^2 "
                  "to SLEPc), and ask for SLEPc's slicing with -eps_all");
    bool asked = false;
    for (const char* name : slicing_options) asked = asked || has_option(name);
    JAMVIB_VERIFY(!asked || request.which != SpectrumRequest::Which::lowest,
                  "modes: -eps_all and SLEPc's slicing options compute an interval: use --range W1:W2 or --all, "
                  "not --lowest");
    return asked;
}

void slice_by_slepc(Problem& p, InertiaCounter& counter, double k_lo, double k_hi) {
    const std::size_t soft = p.s.n_negative + p.s.n_zero_unexpected;
    if (k_lo <= p.zero && p.nontrivial > soft) k_lo = start_above_zero_modes(p);
    p.clock.mark("zero_count");
    const auto ends = counts_below(counter, {k_lo, k_hi}, p.team);
    counter.release();
    p.clock.mark("inertia");
    const std::int64_t expected = ends[1] - ends[0];
    if (expected <= 0 || !(k_hi > k_lo)) return;
    int ranks = 1;
    MPI_Comm_size(p.comm, &ranks);
    // A team of ranks each holding K whole solves once, on its first rank (SLEPc's own
    // partitions split the interval where K is distributed).
    std::string failure;
    if (p.team.rank == 0) {
        try {
            petsc::EpsHandle eps;
            JAMVIB_PETSC(EPSCreate(p.comm, eps.out()));
            JAMVIB_PETSC(EPSSetOperators(eps.get(), p.A(), nullptr));
            JAMVIB_PETSC(EPSSetProblemType(eps.get(), EPS_HEP));
            JAMVIB_PETSC(EPSSetType(eps.get(), EPSKRYLOVSCHUR));
            JAMVIB_PETSC(EPSSetWhichEigenpairs(eps.get(), EPS_ALL));
            JAMVIB_PETSC(EPSSetInterval(eps.get(), k_lo, k_hi));
            JAMVIB_PETSC(EPSSetTolerances(eps.get(), p.tol, 1000));
            ST st = nullptr;
            KSP ksp = nullptr;
            PC pc = nullptr;
            JAMVIB_PETSC(EPSGetST(eps.get(), &st));
            JAMVIB_PETSC(STSetType(st, STSINVERT));
            JAMVIB_PETSC(STGetKSP(st, &ksp));
            JAMVIB_PETSC(KSPSetType(ksp, KSPPREONLY));
            JAMVIB_PETSC(KSPGetPC(ksp, &pc));
            JAMVIB_PETSC(PCSetType(pc, PCCHOLESKY));
            JAMVIB_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
            // The inertia of a distributed MUMPS factor needs its root factored by MUMPS itself
            // (as in detail::MumpsShiftedFactor); SLEPc's slicing builds its factors from the
            // options, so the option is set for this solve where the user left it unset.
            const bool icntl13 = ranks > 1 && !has_option("-mat_mumps_icntl_13");
            if (icntl13) JAMVIB_PETSC(PetscOptionsSetValue(nullptr, "-mat_mumps_icntl_13", "1"));
            try {
                JAMVIB_PETSC(EPSSetFromOptions(eps.get()));
                JAMVIB_PETSC(EPSSolve(eps.get()));
            } catch (...) {
                if (icntl13) PetscOptionsClearValue(nullptr, "-mat_mumps_icntl_13");
                throw;
            }
            if (icntl13) JAMVIB_PETSC(PetscOptionsClearValue(nullptr, "-mat_mumps_icntl_13"));
            p.clock.mark("slepc_slicing");
            collect(
                eps.get(), p.H, p.request, p.comm, p.s, [&](double k) { return k >= k_lo && k < k_hi; },
                std::size_t(expected));
        } catch (const std::exception& e) {
            failure = e.what();
        }
    }
    agree_on_failure(failure, p.team);
    if (p.team.size > 1) merge_over_team(p.s, p.team, p.request.vectors);
    p.clock.mark("residuals");
    const auto found = std::int64_t(
        std::count_if(p.s.eigenvalues.begin(), p.s.eigenvalues.end(), [&](double k) { return k >= k_lo && k < k_hi; }));
    if (found != expected)
        numerical_error("modes: SLEPc's slicing returned " + std::to_string(found) + " modes in [" + format_number(k_lo)
                        + ", " + format_number(k_hi) + "), which holds " + std::to_string(expected) + " by inertia");
}

}  // namespace jamvib::route
