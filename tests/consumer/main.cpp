// Links against the installed library with only the umbrella header: makes a small packing,
// checks its force balance and its dense spectrum, and names one declaration of every public
// header (a header missing from jamvib/jamvib.hpp fails to compile here;
// tests/consumer/umbrella.cmake checks that no header is left out).
#include <cstdio>
#include <jamvib/jamvib.hpp>

int main() {
    jamvib::JammingOptions o;  // jamming.hpp
    o.n = 16;
    o.delta_phi = 1e-3;
    o.seed = 3;
    const jamvib::Packing p = jamvib::make_jammed_packing(o);  // packing.hpp
    const auto s = jamvib::summarize(p, jamvib::PairLaw{});    // analysis.hpp, law.hpp
    jamvib::SpectrumRequest request;                           // spectrum.hpp
    request.tuning.slice_block = 100;
    const jamvib::Spectrum modes = jamvib::dense_spectrum(p, jamvib::PairLaw{}, request);
    // All non-trivial modes (the reduced rows less the deflated translations), none negative.
    const bool spectrum_ok = modes.complete() && modes.n_negative == 0;
    const void* declarations[] = {
        reinterpret_cast<const void*>(&jamvib::accuracy_settings),  // accuracy.hpp
        reinterpret_cast<const void*>(&jamvib::format_number),      // error.hpp
        reinterpret_cast<const void*>(
            static_cast<jamvib::Packing (*)(const std::string&)>(&jamvib::read_packing)),  // io.hpp
        reinterpret_cast<const void*>(&jamvib::hessian_pair_blocks),                       // hessian.hpp
        reinterpret_cast<const void*>(&jamvib::kpm_mean_frequency),                        // kpm.hpp
        reinterpret_cast<const void*>(&jamvib::perturbation_velocities),                   // md.hpp
        reinterpret_cast<const void*>(&jamvib::minimize),                                  // minimize.hpp
        reinterpret_cast<const void*>(&jamvib::three_disk_law),                            // models.hpp
        reinterpret_cast<const void*>(&jamvib::world_size),                                // parallel.hpp
        reinterpret_cast<const void*>(&jamvib::find_peaks),                                // peaks.hpp
        reinterpret_cast<const void*>(&jamvib::read_scene),                                // scene.hpp
        reinterpret_cast<const void*>(&jamvib::binned_density),                            // spectral_analysis.hpp
        reinterpret_cast<const void*>(&jamvib::bisect_energy),                             // sweep.hpp
        reinterpret_cast<const void*>(&jamvib::version),                                   // version.hpp
    };
    const std::size_t types = sizeof(jamvib::ForceField) + sizeof(jamvib::NeighborList) +  // forces.hpp, neighbors.hpp
                              sizeof(jamvib::VacfAccumulator) + sizeof(jamvib::DoubleDouble);  // observers, precision
    bool named = types > 0;
    for (const void* d : declarations) named = named && d != nullptr;
    std::printf("jamvib %s: N = %zu, phi = %.6f, residual = %.2e, %zu modes\n", jamvib::version().c_str(), s.n, s.phi,
                s.max_force_residual, modes.size());
    return (s.n == 16 && s.max_force_residual < 1e-6 && spectrum_ok && named) ? 0 : 1;
}
