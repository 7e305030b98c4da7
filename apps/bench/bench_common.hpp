#pragma once
// Shared by the benchmark executables in apps/bench.
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"

namespace jamvib::bench {

/// A mechanically stable packing of any size, quickly: random bidisperse disks at φ quenched
/// to a relative force residual of 1e-10 (Δφ is not controlled; used where it does not matter,
/// e.g. solver timings).
inline Packing quenched(std::size_t n, std::uint64_t seed, double phi) {
    JammingOptions jo;
    jo.n = n;
    jo.seed = seed;
    MinimizeOptions o;
    o.relative_force_tolerance = 1e-10;
    return quenched_packing(jo, phi, o);
}

}  // namespace jamvib::bench
