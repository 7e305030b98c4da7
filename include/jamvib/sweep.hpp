#pragma once
/// \file sweep.hpp
/// Energy sweeps: one perturbation applied at every E/N of a log grid, each point one
/// NVE run (md.hpp), giving the paper's heat map log₁₀ D(ω^v) against E/N (Figs. 3–4),
/// N_c(E), E_c (first contact breaks, by bisection) and E₁ (one contact missing on average).
///
/// Points are spread over MPI ranks (point k on rank k mod P) and every finished point is
/// written to its own file in a checkpoint folder, so an interrupted sweep resumes where
/// it stopped. Each point's run depends only on its energy, never on the rank layout, so
/// results are identical on any number of ranks.
#include <array>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "jamvib/md.hpp"

namespace jamvib {

struct SweepOptions {
    Perturbation perturbation;                     ///< energy_per_particle is replaced by each grid energy
    MdOptions md;                                  ///< observers vacf and contacts are always switched on
    double energy_min = 1e-16, energy_max = 1e-6;  ///< E/N range, log-spaced
    std::size_t count = 40;
    /// Bisect E_c until E_hi/E_lo − 1 ≤ this (0 skips the bisection).
    double bisection_tolerance = 0.01;
    /// Folder for finished points ("" = no checkpoints). Each point is one HDF5 file.
    std::string checkpoint_dir;
    bool resume = false;         ///< reuse matching finished points in checkpoint_dir
    std::size_t stop_after = 0;  ///< > 0: compute at most this many new points per rank, then stop (staged runs)
    /// false: this rank computes every point itself, without any communication (a serial
    /// reference for tests; the spectrum is then used as given, not taken from rank 0).
    bool distribute = true;
    std::function<void(std::size_t done, std::size_t total)> progress;
};

struct SweepResult {
    std::vector<double> energy_per_particle;  ///< [M]
    std::vector<double> omega;                ///< [F] common frequency grid
    std::vector<double> density;              ///< [M × F] row-major D(ω^v)
    std::vector<double> contacts_mean;        ///< [M]
    std::vector<double> contacts_missing;     ///< [M]
    std::vector<double> energy_drift;         ///< [M]
    std::vector<double> kinetic_temperature;  ///< [M]
    std::vector<std::int8_t> contact_broken;  ///< [M]
    std::size_t contacts_initial = 0;
    /// Per particle; NaN if no contact broke in the range (or all broke). The geometric
    /// midpoint of E_c_bracket. Within a finite run a contact whose closest approach is
    /// marginal can break at one energy and not at a slightly higher one (measured: N = 32,
    /// Δφ = 1e-4, mode 12, 16 periods: breaks flicker over an 8 % window below E_c), so E_c
    /// is the first break that bisection between the grid points finds, not necessarily the
    /// lowest energy at which some run breaks a contact.
    double E_c = 0;
    /// {E_lo, E_hi}: runs at E_lo kept every contact, at E_hi one broke; E_hi/E_lo − 1 ≤
    /// bisection_tolerance (the grid points around the first break if the bisection is off).
    std::array<double, 2> E_c_bracket{0, 0};
    double E_1 = 0;  ///< per particle; NaN if ⟨missing⟩ never reaches 1 in the range
    double timestep = 0, omega_1 = 0, omega_max = 0, vacf_resolution = 0;
    std::size_t steps = 0;
    std::size_t bisection_runs = 0;
    std::size_t computed = 0, resumed = 0;  ///< points computed by this call / reused from disk (all ranks)
    bool complete = false;                  ///< false if stop_after cut the sweep short
    double seconds = 0, ns_per_particle_step = 0;
};

/// What a bisection in E/N found: the energy where a measured quantity of one run
/// (contacts broken, fraction of MS contacts missing) first reaches a target.
struct EnergyBisection {
    /// {E_lo, E_hi} per mobile disk: the run at E_lo stayed below the target, the run at
    /// E_hi reached it; E_hi/E_lo − 1 ≤ tolerance unless a run hit the target band first.
    std::array<double, 2> bracket{0, 0};
    std::array<double, 2> value{0, 0};  ///< the measured quantity at E_lo and E_hi
    /// The answer: the run whose value lies within value_tolerance of the target if one
    /// did (else, with value_tolerance > 0, the run closest to the target), or without a
    /// value tolerance the geometric midpoint of the bracket (value NaN: not run there).
    double energy = 0, energy_value = 0;
    std::size_t runs = 0;
    bool found = false;  ///< false: the target was not bracketed within [1e-30, 1]
};

/// Bisects in log E/N, starting from [lo, hi] (widened by decades while the run at lo
/// already reaches \p target or the one at hi does not), for the lowest energy at which
/// measure(run) ≥ target, until E_hi/E_lo − 1 ≤ \p tolerance or (value_tolerance > 0) a
/// run's measure lies within value_tolerance of target. Each run is run_vibration with
/// \p perturbation at the trial energy and \p md (contacts always observed), so the
/// sequence of energies is fixed and the result reproducible. Serial.
EnergyBisection bisect_energy(const Packing& packing, const Spectrum& spectrum, const Perturbation& perturbation,
                              const MdOptions& md, const std::function<double(const MdResult&)>& measure, double target,
                              double lo, double hi, double tolerance, double value_tolerance = 0);

/// The time-averaged fraction of the MS network's contacts that are open (0 if none).
inline double missing_fraction(const MdResult& r) {
    return r.contacts_initial ? r.contacts_missing_mean / double(r.contacts_initial) : 0.0;
}

/// The log grid lo..hi with \p count points (count = 1 gives lo).
std::vector<double> log_grid(double lo, double hi, std::size_t count);

/// Runs the sweep on all ranks of MPI_COMM_WORLD (or serially without MPI); every rank
/// returns the full result. \p spectrum must hold eigenvectors (vibration_spectrum).
SweepResult run_sweep(const Packing& packing, const Spectrum& spectrum, const SweepOptions& options);

}  // namespace jamvib
