#pragma once
/// \file spectral_analysis.hpp
/// What users compute from spectra and contact forces over ensembles of packings: the
/// binned density of states D(ω) (the paper's definition, ∫D dω = 1), the distribution of
/// normalized pair forces P(F/⟨F⟩), the law ratios γ_ω = ⟨ω⟩_α/⟨ω⟩_ref and
/// γ_F = ⟨F⟩_α/⟨F⟩_ref, and the scaled frequency ω̄ = ω/γ_ω (paper Fig. 1).
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "jamvib/kpm.hpp"
#include "jamvib/law.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

/// A binned probability density on uniform bins: D_b = [𝒩(x_b + Δ) − 𝒩(x_b)] / (𝒩(∞) Δ),
/// so Σ_b D_b Δ = 1 when every value lies inside [edges.front(), edges.back()].
struct BinnedDensity {
    std::vector<double> edges;    ///< [B + 1] ascending, uniform
    std::vector<double> density;  ///< [B]
    std::size_t sets = 0;         ///< number of sets (packings) averaged
    std::size_t samples = 0;      ///< number of values binned over all sets

    [[nodiscard]] std::size_t bins() const noexcept { return density.size(); }
    /// Bin centres [B].
    [[nodiscard]] std::vector<double> centers() const;
    /// Σ_b D_b Δ_b (1 up to rounding when nothing fell outside).
    [[nodiscard]] double integral() const;
};

/// The binned density of one set of values on \p bins uniform bins over [lo, hi] (hi is
/// included in the last bin). Values outside are counted in 𝒩(∞) but in no bin.
/// Input errors: bins = 0, hi ≤ lo, non-finite values.
BinnedDensity binned_density(const std::vector<double>& values, std::size_t bins, double lo, double hi);

/// Ensemble average: the binned density of each set, averaged with equal weight per set
/// (empty sets are skipped). ∫D = 1 holds for the average as for each set.
BinnedDensity ensemble_density(const std::vector<std::vector<double>>& sets, std::size_t bins, double lo, double hi);

/// Mean of all values of all sets pooled (⟨ω⟩ over modes and packings, ⟨F⟩ over contacts).
double ensemble_mean(const std::vector<std::vector<double>>& sets);

/// Each set divided by its own mean (F_ij/⟨F_ij⟩ per packing); empty sets stay empty.
std::vector<std::vector<double>> normalized_by_set_mean(const std::vector<std::vector<double>>& sets);

/// γ = ⟨x⟩_test / ⟨x⟩_reference over pooled ensembles (the paper's γ_ω with ω, γ_F with F).
double law_ratio(const std::vector<std::vector<double>>& test, const std::vector<std::vector<double>>& reference);

/// ω̄ = ω / γ_ω for every value.
std::vector<std::vector<double>> scaled(const std::vector<std::vector<double>>& sets, double gamma);

/// How `jamvib dos` obtains D(ω): every mode of every packing (dense or sparse eigensolver),
/// or from matrix-vector products: the kernel polynomial method or stochastic Lanczos
/// quadrature (kpm.hpp).
enum class DosMethod { exact, kpm, slq };

/// Options of the ensemble analysis behind `jamvib dos`.
struct EnsembleOptions {
    std::size_t bins = 100;  ///< bins of every density
    DosMethod method = DosMethod::exact;
    /// For DosMethod::kpm and slq: moments, probes, seed (the method is taken from `method`). Each packing is then one
    /// collective computation over all ranks (distributed K), not one packing per rank.
    KpmOptions kpm;
    HessianOptions hessian;                     ///< stressed/unstressed, mass weighting
    SolverKind solver = SolverKind::automatic;  ///< per packing, run on its rank alone
    /// Called on rank 0 with (packings done on rank 0, packings of rank 0).
    std::function<void(std::size_t, std::size_t)> progress;
};

/// Relative distance within which two packings' Δφ count as the same nominal Δφ.
inline constexpr double delta_phi_match = 0.1;

/// One system of an ensemble: all packings whose /parameters name the same law (α,
/// sidedness), the same N and the same nominal Δφ (within delta_phi_match), so that a
/// density never mixes packings of different physics.
struct EnsembleGroup {
    double alpha = 1.0;
    Sides sides = Sides::single;
    std::size_t n = 0;     ///< disks per packing
    double delta_phi = 0;  ///< mean Δφ of its packings
    double delta_phi_min = 0, delta_phi_max = 0;
    std::size_t reference = 0;            ///< group γ is taken against (α = 1, same sidedness, N and Δφ if present)
    std::vector<std::string> files;       ///< in the order given
    std::size_t modes = 0;                ///< non-trivial modes over all packings
    std::size_t contacts = 0;             ///< pair forces over all packings
    std::size_t n_zero_unexpected = 0;    ///< summed over packings (reported, kept in D)
    std::size_t n_negative = 0;           ///< summed over packings
    double mean_frequency = 0;            ///< ⟨ω⟩ pooled
    double mean_force = 0;                ///< ⟨F⟩ pooled
    double gamma_omega = 1, gamma_f = 1;  ///< relative to this group's reference group
    BinnedDensity dos;                    ///< D(ω), bins over [min(0, ω_min), ω_max of all groups]
    BinnedDensity scaled_dos;             ///< D(ω̄), ω̄ = ω/γ_ω, common bins for all groups
    BinnedDensity force_distribution;     ///< P(F/⟨F⟩), per-packing mean, common bins
    std::vector<std::vector<double>> frequencies;  ///< [packing][mode] ω (empty for DosMethod::kpm)
    /// DosMethod::kpm: the probes' standard error of each `dos` bin, the weight within the
    /// kernel's resolution of ω = 0, and that resolution; ⟨ω⟩ is then the mean of the
    /// packings' ⟨ω⟩ (equal weight per packing).
    std::vector<double> dos_error;
    double zero_weight = 0, resolution = 0;
    std::vector<std::vector<double>> forces;  ///< [packing][contact] |F_ij|
};

struct EnsembleAnalysis {
    std::vector<EnsembleGroup> groups;  ///< sorted by (α, sidedness, N, Δφ)
    DosMethod method = DosMethod::exact;
    KpmOptions kpm;             ///< the settings used, for DosMethod::kpm
    std::size_t reference = 0;  ///< the first α = 1 group, else 0 (each group has its own reference)
    std::size_t packings = 0;
    double seconds = 0;
};

/// Reads every packing, computes all its modes (each packing on one rank; packings are dealt
/// out round-robin over MPI_COMM_WORLD) and its contact forces, gathers everything on every
/// rank and bins. Results do not depend on the number of ranks. Collective.
EnsembleAnalysis analyze_ensemble(const std::vector<std::string>& files, const EnsembleOptions& options = {});

/// Writes the analysis (layout in data/README.md, "DOS files") atomically. Call on one rank.
void write_ensemble(const std::string& path, const EnsembleAnalysis& analysis);

}  // namespace jamvib
