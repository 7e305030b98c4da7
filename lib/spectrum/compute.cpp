// The request → solver choice (issue 3, item 4): one registration point for solvers.
#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

namespace {

/// Rows of the reduced matrix: 2 × (disks that are neither rattlers nor fixed).
std::size_t reduced_rows(const Packing& packing) {
    std::size_t rows = 0;
    const std::size_t n = packing.size();
    for (std::size_t i = 0; i < n; ++i) {
        const bool fixed = packing.fixed.size() == n && packing.fixed[i];
        const bool rattler = packing.rattler.size() == n && packing.rattler[i];
        rows += (fixed || rattler) ? 0 : 2;
    }
    return rows;
}

}  // namespace

Spectrum compute_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    law.validate();
    using Which = SpectrumRequest::Which;
    if (request.which == Which::lowest) JAMVIB_VERIFY(request.count > 0, "modes: --lowest K needs K >= 1");
    if (request.which == Which::range)
        JAMVIB_VERIFY(request.omega_max > request.omega_min && request.omega_min >= 0,
                      "modes: --range W1:W2 needs 0 <= W1 < W2, got " + format_number(request.omega_min) + ":" +
                          format_number(request.omega_max));
    SolverKind kind = request.solver;
    const std::size_t rows = reduced_rows(packing);
    if (kind == SolverKind::automatic) {
        // Measured on the 2-core reference machine (apps/bench/spectrum.cpp): dense all modes
        // at 4096 rows took 22 s while shared (numpy eigh the same), while shift-invert for
        // tens of modes at that size takes ~2 s; below ~2000 rows dense is faster for anything.
        if (rows <= 2000) kind = SolverKind::dense;
        else if (request.which == Which::all) kind = SolverKind::dense;
        else if (request.which == Which::lowest) kind = request.count * 4 >= rows ? SolverKind::dense : SolverKind::shift_invert;
        else kind = rows <= 4000 ? SolverKind::dense : SolverKind::slicing;
    }
    if (kind == SolverKind::dense) return dense_spectrum(packing, law, request);
    // An interval (or everything) is only reachable by slicing among the SLEPc routes.
    if (kind == SolverKind::shift_invert && request.which == Which::range) kind = SolverKind::slicing;
    if (kind == SolverKind::shift_invert && request.which == Which::all) kind = SolverKind::slicing;
    if (kind == SolverKind::slicing && request.which == Which::lowest) kind = SolverKind::shift_invert;
    return slepc_spectrum(packing, law, request, kind);
}

}  // namespace jamvib
