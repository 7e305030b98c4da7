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

#include "jamvib/kpm.hpp"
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

// ---- Large N: the whole D(ω) of an equipartition kick against a stochastic D(ω^d) --------

/// The harmonic prediction for an equipartition (random) kick when no dense spectrum exists:
/// D(ω^d) of the same packing from KPM or SLQ (kpm.hpp), binned on B uniform bins over
/// [0, ω_top], with the probes' standard error per bin. In the harmonic limit the kick's
/// D(ω^v) is D(ω^d) (the kick puts on average the same kinetic energy in every mode, and the
/// VACF summed over all degrees of freedom has no cross terms between modes, as eigenvectors
/// are orthogonal).
struct HarmonicDos {
    StochasticDosMethod method = StochasticDosMethod::kpm;
    std::vector<double> edges;    ///< [B + 1] ω, uniform from 0
    std::vector<double> density;  ///< [B] D(ω^d), ∫ D dω = 1 over the edges
    std::vector<double> error;    ///< [B] the probes' standard error of D_b
    std::size_t dimension = 0;    ///< D': non-trivial degrees of freedom (modes)
    std::size_t moments = 0, probes = 0, matvecs = 0;
    double resolution = 0;  ///< the estimator's Δω at ω = 0 (KpmDensity::resolution)
    double seconds = 0;
};

/// D(ω^d) of \p packing on \p bins bins over [0, √(estimate's ω limit)] (collective over the
/// Session's ranks when options.distributed). Input errors: bins = 0 or > 1e5, and those of
/// kpm_moments.
HarmonicDos harmonic_dos(const Packing& packing, const PairLaw& law, std::size_t bins, const KpmOptions& options);

/// When the whole-spectrum comparison holds.
struct DosTolerances {
    /// A bin differs when |D_v − D_d| > sigmas · √(σ_d² + σ_v²): 3σ, so that a correct
    /// prediction flags 0.27 % of the bins.
    double sigmas = 3.0;
    /// The prediction holds when χ²/B = Σ_b (ΔD_b/σ_b)²/B ≤ 1 + chi2_sigmas·√(2/B) (the χ²
    /// distribution of B independent normal differences lies above that with probability
    /// ~3e-5 for 4σ) and no MS contact opened.
    double chi2_sigmas = 4.0;
};

/// One equipartition-kick run against a HarmonicDos.
struct DosComparison {
    double energy_per_particle = 0;    ///< E/N per mobile disk, ε
    double kinetic_temperature = 0;    ///< 2⟨K⟩/(2N′ − 2), ε
    double energy_drift = 0;           ///< EnergyStatistics::drift (reported)
    double contacts_missing_mean = 0;  ///< time-averaged MS contacts open
    bool contact_broken = false;       ///< some MS contact was open at some sample
    /// [B] D(ω^v): the VACF density (normalized over its own grid) integrated over each bin,
    /// over the bin width.
    std::vector<double> density;
    /// [B] the kick's statistical error of D_v,b: √(2 D_b/(Δ_b D')), D_b = max(D_d,b, D_v,b)
    /// (the n_b = D_b Δ_b D' modes of a bin each carry a χ²₁-distributed share of the energy).
    std::vector<double> error;
    double wasserstein = 0;              ///< W1(D_v, D_d) over the bins, divided by ω_top
    double chi2_per_bin = 0;             ///< Σ_b (ΔD_b/σ_b)²/B over bins with σ_b > 0
    std::vector<std::size_t> exceeding;  ///< bins b with |ΔD_b| > sigmas·σ_b (0-based)
    /// χ²/B within its bound (the spectrum part of the criterion).
    [[nodiscard]] bool spectrum_holds(const DosTolerances& tolerances = {}) const;
    /// spectrum_holds and no contact opened.
    [[nodiscard]] bool holds(const DosTolerances& tolerances = {}) const;
};

/// Compares \p run (a random kick observed with the VACF and contacts) with \p harmonic. Input
/// error if the run's VACF resolution is coarser than a quarter of a bin (the run is too
/// short for these bins: the window would move weight between bins).
DosComparison compare_with_dos(const MdResult& run, const HarmonicDos& harmonic, const DosTolerances& tolerances = {});

/// The run an equipartition-kick comparison needs on \p harmonic's bins (width Δ): one VACF
/// segment of 9π/Δ (resolution 2π/segment = 0.22 Δ, under the quarter bin compare_with_dos
/// asks), observed after the first min(t₁, segment) that run_vibration leaves unobserved.
struct DosRunLength {
    std::size_t steps = 0;       ///< total steps of \p timestep
    double segment_periods = 0;  ///< MdOptions::segment_periods that makes the segment the window
};
DosRunLength dos_comparison_run(const HarmonicDos& harmonic, double omega_1, double timestep);

/// An energy grid of equipartition kicks against one HarmonicDos.
struct DosValidationOptions {
    Perturbation perturbation;  ///< kind random; energy_per_particle replaced by each grid energy
    MdOptions md;               ///< observers vacf and contacts are switched on
    std::vector<double> energies;
    DosTolerances tolerances;
    /// MdOptions::nyquist_factor of these runs: the VACF holds a segment of every degree of
    /// freedom (2N′ × segment samples), and bins up to ω_max need no more than a Nyquist
    /// frequency of 1.25 ω_max (the window's leakage reaches ±2 resolutions beyond ω_max, far
    /// below 0.25 ω_max): 3.2× fewer samples than the default 4.
    double nyquist_factor = 1.25;
    bool distribute = true;  ///< as LinearResponseOptions::distribute
    std::function<void(std::size_t, std::size_t)> progress;
};

struct DosValidationResult {
    std::vector<DosComparison> rows;  ///< one per energy, in grid order
    std::size_t breakdown = 0;        ///< first row that fails (rows.size() if none)
    bool holds_at_lowest_energy = false;
    std::size_t steps = 0;
    double timestep = 0, vacf_resolution = 0, seconds = 0, ns_per_particle_step = 0;
};

/// Runs the random kick at every energy (energy k on rank k mod P when distributed) and
/// compares each with \p harmonic. \p spectrum supplies ω₁ and ω_max (vibration_spectrum for
/// a random kick). Results do not depend on the number of ranks.
DosValidationResult validate_dos(const Packing& packing, const Spectrum& spectrum, const HarmonicDos& harmonic,
                                 const DosValidationOptions& options);

/// What a DOS validation file records besides the result (data/README.md, "DOS validation files").
struct DosValidationRecord {
    std::string packing_file;
    PairLaw law;
    std::size_t n = 0, n_mobile = 0;
    std::uint64_t seed = 1;  ///< of the random kick
    DosTolerances tolerances;
};

/// Writes \p harmonic and \p result to \p path (HDF5, `/dos_validation`) atomically.
void write_dos_validation(const std::string& path, const DosValidationRecord& record, const HarmonicDos& harmonic,
                          const DosValidationResult& result);

}  // namespace jamvib
