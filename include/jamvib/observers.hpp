#pragma once
/// \file observers.hpp
/// What an MD run measures, each computed only when asked: the velocity spectrum D(ω^v)
/// (paper Eq. 5), the displacement covariance spectrum ω^c (Eq. 6), contact counts and
/// energy conservation. Every observer accumulates in streaming form, so its memory does
/// not grow with the run length. Observers are sampled every few steps by the driver
/// (run_vibration in md.hpp); an observer that is not selected is never constructed, so
/// it costs nothing per step.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace jamvib {

/// Which optional observers a run computes. Energy drift is always measured (it is
/// sampled at most ~4000 times per run, well below 1% of the cost).
struct ObserverSelection {
    bool vacf = false;        ///< D(ω^v) from the velocity autocorrelation
    bool covariance = false;  ///< C_ij and ω^c_k = √(T/c_k)
    bool contacts = false;    ///< time-averaged N_c and missing contacts

    /// Parses "vacf,covariance,contacts" (any subset, comma separated) or "none";
    /// throws an input error naming \p what otherwise.
    static ObserverSelection parse(const std::string& text, const std::string& what = "--observe");
    [[nodiscard]] std::string to_string() const;
};

/// D(ω^v) estimated by Welch/Wiener–Khinchin: the observation window is cut into
/// consecutive segments of L samples; each velocity component is Hann-windowed,
/// zero-padded to 2L (so the correlation it stands for is linear, not circular) and
/// transformed with FFTW; |FFT|² summed over components and segments is the Fourier
/// transform of the velocity autocorrelation averaged over particles and time origins.
/// Memory: L × (mobile degrees of freedom) doubles for the current segment only.
class VacfAccumulator {
public:
    /// \p dofs components per sample, \p segment_samples L ≥ 8, \p sample_interval Δs
    /// (time between samples). \p threads: the thread count of a segment's transforms (0 =
    /// the library-wide thread_count(), jamvib/threads.hpp; one thread below 256
    /// components); the density is bit-reproducible for a given count.
    VacfAccumulator(std::size_t dofs, std::size_t segment_samples, double sample_interval, unsigned threads = 0);
    ~VacfAccumulator();
    VacfAccumulator(VacfAccumulator&&) noexcept;
    VacfAccumulator& operator=(VacfAccumulator&&) noexcept;
    VacfAccumulator(const VacfAccumulator&) = delete;
    VacfAccumulator& operator=(const VacfAccumulator&) = delete;

    /// Adds one sample of \p dofs velocity components; a full segment is transformed.
    void add(const double* velocity);
    /// Number of complete segments accumulated.
    [[nodiscard]] std::size_t segments() const noexcept;
    /// Frequencies ω_k = k π/(L Δs), k = 0..L (angular frequency, units of √(ε/m)/σ).
    [[nodiscard]] std::vector<double> omega() const;
    /// D(ω_k) normalized so that Σ_k D_k Δω = 1 (all zeros if no segment completed).
    [[nodiscard]] std::vector<double> density() const;
    /// Native resolution 2π/(L Δs) of one segment (the padded grid is twice as fine).
    [[nodiscard]] double resolution() const noexcept;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Streaming covariance C = ⟨x xᵀ⟩ of \p dofs mass-weighted displacement components
/// measured from the MS packing, accumulated in blocks by a BLAS-3 rank-k update.
/// Memory: dofs² doubles.
class CovarianceAccumulator {
public:
    explicit CovarianceAccumulator(std::size_t dofs);
    ~CovarianceAccumulator();
    CovarianceAccumulator(CovarianceAccumulator&&) noexcept;
    CovarianceAccumulator& operator=(CovarianceAccumulator&&) noexcept;
    CovarianceAccumulator(const CovarianceAccumulator&) = delete;
    CovarianceAccumulator& operator=(const CovarianceAccumulator&) = delete;

    /// Adds a sample with time-window weight \p weight ≥ 0. A smooth window (the driver
    /// uses Hann weights over the observation window) makes cross terms ⟨q_k q_l⟩ of
    /// modes started in phase decay like 1/(Δω T)³ instead of 1/(Δω T).
    void add(const double* displacement, double weight = 1.0);
    [[nodiscard]] std::size_t samples() const noexcept;
    /// Eigenvalues (descending) of P C P, where P projects out \p constraints (unit-norm
    /// orthogonal vectors of length dofs, e.g. the two rigid translations); the
    /// constraints' zero eigenvalues are dropped, so dofs − constraints.size() values remain.
    [[nodiscard]] std::vector<double> eigenvalues(const std::vector<std::vector<double>>& constraints) const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Least-squares energy trend over the run plus the largest excursion.
struct EnergyStatistics {
    double reference = 0;  ///< the perturbation energy E = N·(E/N) (excess over the MS packing)
    /// Secular change over the run relative to reference: least-squares slope × duration of
    /// velocity Verlet's O(dt²) shadow Hamiltonian K + V + (dt²/24) vᵀ∇²V v − (dt²/12)Σ|F|²/m
    /// (removes the bounded O(dt²) oscillation of K + V to O(dt⁴), for any force law).
    double drift = 0;
    /// The same least-squares slope × duration for the plain energy K + V (the GROMACS-style
    /// "drift"; includes what the bounded oscillation leaks into a finite-length fit).
    double plain_drift = 0;
    double fluctuation = 0;   ///< max |E(t) − E(0)| / reference (bounded oscillation of Verlet)
    double mean_kinetic = 0;  ///< time average of the kinetic energy over the observation window
    std::size_t samples = 0;
};

}  // namespace jamvib
