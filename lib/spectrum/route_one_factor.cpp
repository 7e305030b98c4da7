// The lowest K by SLEPc's Krylov–Schur with shift-and-invert on one factor of K − σI at σ just
// below 0: on one rank (CHOLMOD's LLᵀ) or, where K is distributed over all ranks, one MUMPS
// factor shared by them. The route where the block route does not apply and no team of ranks
// holds K whole (Layout::distributed on several ranks).
#include "spectrum/routes.hpp"

namespace jamvib::route {

void lowest_on_one_factor(Problem& p, std::size_t want) {
    petsc::EpsHandle eps;
    run_shift_invert(eps, p.A(), p.comm, nullptr, p.shift, want, p.tol, p.deflation, true);
    p.clock.mark("solve");
    collect(
        eps.get(), p.H, p.request, p.comm, p.s, [](double) { return true; }, want);
    p.clock.mark("residuals");
}

}  // namespace jamvib::route
