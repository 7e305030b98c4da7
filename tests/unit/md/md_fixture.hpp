#pragma once
// Shared packings for the MD tests: N = 32 bidisperse disks at Δφ = 1e-4 (the paper's
// Fig. 3 system size), made once per test executable.
#include "jamvib/jamming.hpp"
#include "jamvib/md.hpp"

namespace md_test {

inline const jamvib::Packing& packing(double alpha) {
    auto make = [](double law_alpha) {
        jamvib::JammingOptions o;
        o.n = 32;
        o.delta_phi = 1e-4;
        o.alpha = law_alpha;
        o.seed = 1;
        return jamvib::make_jammed_packing(o);
    };
    static const jamvib::Packing linear = make(1.0);
    static const jamvib::Packing hertz = make(1.5);
    return alpha == 1.0 ? linear : hertz;
}

inline const jamvib::Spectrum& spectrum(double alpha, jamvib::Sides sides = jamvib::Sides::single) {
    static const jamvib::Spectrum s1 = jamvib::vibration_spectrum(packing(1.0), {1.0, jamvib::Sides::single, 1.0});
    static const jamvib::Spectrum s15 = jamvib::vibration_spectrum(packing(1.5), {1.5, jamvib::Sides::single, 1.0});
    (void)sides;  // at the MS packing both sidednesses have the same Hessian
    return alpha == 1.0 ? s1 : s15;
}

inline jamvib::Perturbation mode(std::size_t l, double e) {
    jamvib::Perturbation p;
    p.kind = jamvib::PerturbationKind::mode;
    p.mode = l;
    p.energy_per_particle = e;
    return p;
}

}  // namespace md_test
