#pragma once
/// \file linear_response.hpp
/// Does a packing respond as its harmonic modes predict? The criteria behind
/// `jamvib validate`: at each E/N of a grid, one NVE run (md.hpp) is compared with the
/// prediction of the dense eigenmodes, and linear response breaks down at the lowest energy
/// that fails any criterion.
///
/// The harmonic prediction holds at an energy when all of:
///  1. D(ω^v) holds ≥ min_weight of its weight within ±window_halfwidth_bins native bins of
///     the predicted frequencies (ω_l for a mode perturbation, every ω_k for all modes);
///  2. its peak lies within max_peak_offset_bins native bins of each predicted frequency that
///     is isolated by ≥ isolation_bins from its neighbours (mode l: the global peak);
///  3. ω^c matches ω^d to max_omega_c_error (mode l: the dominant covariance eigenvalue
///     against ω_l; all modes: every k);
///  4. the overlap ∫ min(D_v, D_d) dω ≥ min_overlap, where D_d is the harmonic prediction seen
///     through the same Hann-windowed estimator (each ω_k spread by the window's power
///     response, hann_power) on the VACF grid, both normalized to ∫ D dω = 1;
///  5. no contact of the MS network opened during the run.
/// A native bin is the VACF resolution 2π/(L Δs) of one segment (MdResult::vacf_resolution).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "jamvib/md.hpp"
#include "jamvib/packing.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

/// The thresholds of the five criteria (above); the defaults are those of `jamvib validate`.
struct HarmonicTolerances {
    double min_weight = 0.95;            ///< (1) fraction of D(ω^v) near the predicted frequencies
    double window_halfwidth_bins = 3.0;  ///< (1, 2) ±3 native bins hold > 99.9 % of a Hann peak
    double max_peak_offset_bins = 1.0;   ///< (2) peak offset, native bins
    double isolation_bins = 8.0;         ///< (2) only frequencies this far from their neighbours
    double max_omega_c_error = 0.01;     ///< (3) |ω^c/ω^d − 1|
    double min_overlap = 0.90;           ///< (4) ∫ min(D_v, D_d) dω
};

/// One run compared with the harmonic prediction. A quantity that cannot be measured (no
/// VACF bin near a predicted frequency, no covariance frequency, a non-finite ratio) is +∞,
/// so that it fails its criterion.
struct HarmonicComparison {
    double energy_per_particle = 0;    ///< E/N per mobile disk of the run, ε
    double kinetic_temperature = 0;    ///< 2⟨K⟩/(2N′ − 2) of the run, ε
    double harmonic_weight = 0;        ///< (1) in [0, 1]
    double peak_offset_bins = 0;       ///< (2) worst offset over the isolated frequencies, native bins
    double omega_c_error = 0;          ///< (3) worst |ω^c_k/ω^d_k − 1|
    double overlap = 0;                ///< (4) in [0, 1]
    double contacts_mean = 0;          ///< time-averaged contacts between non-rattlers
    double contacts_missing_mean = 0;  ///< time-averaged MS contacts open
    bool contact_broken = false;       ///< (5) some MS contact was open at some sample
    double energy_drift = 0;           ///< EnergyStatistics::drift of the run (reported, not a criterion)

    /// Whether all five criteria hold under \p tolerances.
    [[nodiscard]] bool holds(const HarmonicTolerances& tolerances = {}) const;
    /// The failed criteria, comma separated, in the order weight, peak, omega_c, overlap,
    /// contacts ("" when the prediction holds).
    [[nodiscard]] std::string failures(const HarmonicTolerances& tolerances = {}) const;
};

/// Power response of the Hann window to a sinusoid detuned by \p detuning_bins native bins
/// (1 at 0, 1/4 at ±1, [sin(πx)/(πx(1 − x²))]² elsewhere).
double hann_power(double detuning_bins);

/// The frequencies a run with \p perturbation should show: {ω_l} for a mode perturbation,
/// every ω_k otherwise (ascending). Input error if the mode is not in 1..spectrum.size().
std::vector<double> predicted_frequencies(const Spectrum& spectrum, const Perturbation& perturbation);

/// The observation window (in periods of ω₁) an all-modes comparison needs: cross terms
/// ⟨q_k q_l⟩ of modes started in phase average out only over times long compared with
/// 2π/|ω_k − ω_l|, so 8/(Δω_min/ω₁) periods, clamped to [64, 2000].
double all_modes_periods(const Spectrum& spectrum);

/// Compares \p run (observers vacf, covariance and contacts) with the harmonic prediction
/// \p predicted (ascending frequencies, predicted_frequencies) by criteria 1–5.
HarmonicComparison compare_with_harmonic(const MdResult& run, const std::vector<double>& predicted,
                                         const HarmonicTolerances& tolerances = {});

/// A validation over an energy grid.
struct LinearResponseOptions {
    Perturbation perturbation;     ///< energy_per_particle is replaced by each grid energy
    MdOptions md;                  ///< observers vacf, covariance and contacts are switched on
    std::vector<double> energies;  ///< E/N per mobile disk, ascending, > 0
    HarmonicTolerances tolerances;
    /// true: energy k runs on rank k mod P of MPI_COMM_WORLD (collective; every rank gets
    /// every row; a failure on one rank is thrown on all). false: this rank runs them all.
    bool distribute = true;
    /// Called on each rank after each of its energies with (grid index + 1, grid size).
    std::function<void(std::size_t, std::size_t)> progress;
};

struct LinearResponseResult {
    std::vector<HarmonicComparison> rows;  ///< one per energy, in grid order
    /// Index of the lowest energy that fails (rows.size() if every energy holds): linear
    /// response breaks down between rows[breakdown − 1] and rows[breakdown].
    std::size_t breakdown = 0;
    bool holds_at_lowest_energy = false;
    std::size_t steps = 0;            ///< velocity-Verlet steps per energy (the same for every energy)
    double timestep = 0;              ///< in √(m σ_s²/ε)
    double periods = 0;               ///< observation window in periods of ω₁ (MdOptions::periods)
    double seconds = 0;               ///< integration wall time summed over energies and ranks
    double ns_per_particle_step = 0;  ///< of the last run on rank 0
};

/// Runs options.perturbation at every energy of the grid about the MS packing and compares
/// each run with the harmonic prediction of \p spectrum (all modes with eigenvectors,
/// vibration_spectrum). Results do not depend on the number of ranks.
LinearResponseResult validate_linear_response(const Packing& packing, const Spectrum& spectrum,
                                              const LinearResponseOptions& options);

}  // namespace jamvib
