#pragma once
/// \file md.hpp
/// Constant-energy (NVE) molecular dynamics about a mechanically stable packing: the
/// paper's direct measurement of the vibrational response.
///
/// The state is the displacement u = ξ − ξ⁰ from the MS packing ξ⁰ and the velocity v.
/// Pair separations are formed as d_ij = d⁰_ij + (u_i − u_j) with d⁰_ij taken once from
/// the (double-double) packing positions, so perturbations of E/N = 1e-16 on packings at
/// Δφ = 1e-5 (displacements ~1e-9 on coordinates ~10) keep all their digits.
///
/// Integrator: velocity Verlet, with the kick of one step fused with the drift of the
/// next. The force kernel is specialised at compile time on the exponent (α = 1 without
/// pow, α = 3/2 with one sqrt, general α), the sidedness (double-sided: the fixed
/// reference network, never a neighbour search; single-sided: a Verlet list with a skin,
/// rebuilt only when a disk has moved half the skin) and on whether any disk is fixed
/// or masses differ from 1.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/observers.hpp"
#include "jamvib/packing.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

/// How the MS packing is kicked (paper Sec. II).
enum class PerturbationKind {
    mode,       ///< v_i = δ e_li / √m_i along one eigenmode l
    all_modes,  ///< v_i = δ Σ_k e_ki / √(K m_i) over all K = 2N′ − 2 non-trivial modes
    random,     ///< Gaussian velocities on mobile non-rattlers, zero total momentum, rescaled
};
std::string to_string(PerturbationKind kind);

/// A perturbation of total kinetic energy E = N·energy_per_particle, δ = √(2E), where N is
/// the number of mobile disks (Packing::mobile_count(): fixed disks carry no energy).
struct Perturbation {
    PerturbationKind kind = PerturbationKind::mode;
    std::size_t mode = 1;                ///< 1-based: 1 = lowest non-trivial mode (spectrum index mode − 1)
    double energy_per_particle = 1e-16;  ///< E/N per mobile disk, in ε
    std::uint64_t seed = 1;              ///< for `random`: stream keyed by (seed, particle)
};

/// Initial velocities [2N] for \p perturbation; \p spectrum must hold eigenvectors for
/// `mode` / `all_modes`. Fixed disks and (for mode perturbations) rattlers get zero.
std::vector<double> perturbation_velocities(const Packing& packing, const Spectrum& spectrum,
                                            const Perturbation& perturbation);

/// The velocity-Verlet integrator with the law-specialised force kernel. Keeps a
/// reference to the packing, which must outlive it.
class NveIntegrator {
public:
    /// \p timestep > 0; \p skin ≥ 0 is the Verlet skin (single-sided only; 0 picks 0.1 σ_min).
    /// For α = 1 and α = 3/2 on a CPU with AVX-512 the pair loop is hand-vectorized (pairs
    /// grouped by an owner disk, correctly rounded square roots and divisions);
    /// \p portable_kernel forces the compiler-vectorized kernel everywhere (the tests
    /// compare the two). \p threads: the thread count of the steps and of the observers below
    /// (0 = the library-wide thread_count(), jamvib/threads.hpp); one thread below 1e4
    /// disks, and at most one more per further 5000. A run is bit-reproducible for a given
    /// count; counts differ in the order of the force and observer sums only.
    NveIntegrator(const Packing& packing, const PairLaw& law, double timestep, double skin = 0.0,
                  bool portable_kernel = false, unsigned threads = 0);
    ~NveIntegrator();
    NveIntegrator(NveIntegrator&&) noexcept;
    NveIntegrator& operator=(NveIntegrator&&) noexcept;
    NveIntegrator(const NveIntegrator&) = delete;
    NveIntegrator& operator=(const NveIntegrator&) = delete;

    /// Sets u = 0 (the MS packing) and v = \p velocity ([2N]; fixed disks forced to 0).
    void reset(const std::vector<double>& velocity);
    /// Advances \p steps velocity-Verlet steps; afterwards v and the forces belong to
    /// the same time (synchronous state).
    void advance(std::size_t steps);

    [[nodiscard]] const std::vector<double>& displacement() const noexcept;  ///< u [2N]
    [[nodiscard]] const std::vector<double>& velocity() const noexcept;      ///< v [2N]
    [[nodiscard]] double time() const noexcept;
    [[nodiscard]] std::size_t steps_done() const noexcept;
    [[nodiscard]] double timestep() const noexcept;
    [[nodiscard]] double kinetic_energy() const;
    /// V(u) − V(0), computed pair by pair from the displacements without cancellation.
    [[nodiscard]] double excess_potential_energy() const;
    /// Σ |F_i|²/m_i over mobile disks at the current (synchronous) state.
    [[nodiscard]] double force_norm2() const;
    /// vᵀ ∇²V(u) v, the Hessian's quadratic form in the current velocities. With
    /// force_norm2 it gives velocity Verlet's modified (shadow) Hamiltonian
    /// H̃ = K + V + (dt²/24) vᵀ∇²V v − (dt²/12) Σ|F_i|²/m_i, conserved to O(dt⁴) for any
    /// smooth force (backward error analysis), which separates the bounded O(dt²)
    /// oscillation of K + V from secular drift.
    [[nodiscard]] double hessian_velocity_form() const;
    /// Pairs with r < σ_ij between non-rattlers: all of them, and those of the MS network.
    struct ContactCount {
        std::size_t total = 0, of_reference = 0;
    };
    [[nodiscard]] ContactCount count_contacts() const;
    /// Contacts between non-rattlers in the MS network (the reference for missing contacts).
    [[nodiscard]] std::size_t reference_contacts() const noexcept;
    [[nodiscard]] std::size_t rebuild_count() const noexcept;
    /// Pairs currently evaluated per step (Verlet list or network).
    [[nodiscard]] std::size_t pair_count() const noexcept;
    /// True if the AVX-512 pair kernel runs.
    [[nodiscard]] bool vector_kernel() const noexcept;
    /// Threads the steps and observers run on (1: the calling thread only).
    [[nodiscard]] unsigned threads() const noexcept;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// One frame of a run's trajectory, handed to MdOptions::trajectory. The references are
/// valid during the call only.
struct TrajectoryFrame {
    std::size_t step = 0;  ///< steps done (0: the perturbed MS packing)
    double time = 0;       ///< step · dt, in τ = σ_s √(m_s/ε)
    /// [2N] x⁰ + u: the packing's positions plus the displacement, never wrapped back into
    /// the box (continuous in time; a disk near an edge may sit slightly outside [0, L)).
    const std::vector<double>& position;
    const std::vector<double>& velocity;  ///< [2N], in σ_s/τ
};

/// Options of one vibration run.
struct MdOptions {
    PairLaw law;
    /// dt = dt_fraction · 2π/ω_max (shortest harmonic period). The default 1/60 sits on the
    /// drift/cost front of `jamvib-bench-accuracy --knob md_timestep`.
    double dt_fraction = 1.0 / 60.0;
    double timestep = 0;  ///< > 0 overrides dt_fraction
    /// Observation window after t₁ = 2π/ω₁, in units of t₁; the run is t₁ + periods·t₁.
    double periods = 64;
    std::size_t steps = 0;  ///< > 0: total steps (overrides periods)
    double skin = 0;        ///< Verlet skin, 0 = automatic
    ObserverSelection observe;
    /// VACF segment length in units of t₁ (resolution ω₁/segment_periods); shortened to
    /// the observation window if that is shorter.
    double segment_periods = 16;
    /// Sample often enough that the Nyquist frequency is nyquist_factor · ω_max.
    double nyquist_factor = 4;
    /// Threads of the integrator and the observers: 0 = the library-wide thread_count()
    /// (jamvib/threads.hpp); see NveIntegrator for the sizes that run on one thread.
    unsigned threads = 0;
    std::function<void(double)> progress;  ///< fraction done, called every few percent
    /// Trajectory output: when > 0, `trajectory` receives the state at step 0, at every
    /// multiple of trajectory_every and at the last step (also when that is no multiple).
    /// Frames between the observers' samples split velocity Verlet's fused kick, which
    /// changes the run by rounding only.
    std::size_t trajectory_every = 0;
    std::function<void(const TrajectoryFrame&)> trajectory;
};

/// What one run measured.
struct MdResult {
    Perturbation perturbation;
    PairLaw law;
    std::size_t mobile_disks = 0;  ///< the N of E/N: disks that are not fixed
    double timestep = 0, omega_1 = 0, omega_max = 0, t1 = 0;
    std::size_t steps = 0, sample_interval_steps = 0, observed_from_step = 0;
    std::size_t rebuilds = 0, pairs = 0;
    double seconds = 0, ns_per_particle_step = 0;
    EnergyStatistics energy;
    double kinetic_temperature = 0;  ///< 2⟨K⟩/(2N′ − 2)
    ObserverSelection observed;
    // (a) D(ω^v)
    std::vector<double> vacf_omega, vacf_density;
    std::size_t vacf_segments = 0;
    double vacf_resolution = 0;
    // (b) covariance: c_k descending, ω^c_k = √(T_mode/c_k) ascending (NaN where c_k ≤ 0),
    // T_mode = 2⟨K⟩/n_excited with n_excited = 1 for a mode perturbation, 2N′−2 otherwise.
    std::vector<double> covariance_eigenvalues, covariance_frequencies;
    // (c) contacts between non-rattlers
    std::size_t contacts_initial = 0;
    double contacts_mean = 0, contacts_missing_mean = 0;
    std::size_t contacts_min_reference = 0;  ///< fewest MS contacts present at any sample (whole run)
    bool contact_broken = false;             ///< some MS contact was open at some sample
    /// The spectrum the run used: every mode (dense) or the lowest `spectrum_modes` only (then
    /// ω_max is the Lanczos k_max estimate, the all-modes kick superposes those modes and the
    /// covariance is projected on them).
    bool spectrum_complete = true;
    std::size_t spectrum_modes = 0;
};

/// Perturbs the MS packing and integrates at constant energy. \p spectrum must hold
/// eigenvectors for mode/all-modes perturbations; ω₁ = frequencies[0] and ω_max the largest.
MdResult run_vibration(const Packing& packing, const Spectrum& spectrum, const Perturbation& perturbation,
                       const MdOptions& options);

/// The eigen-solve an MD run needs: all modes with vectors (dense LAPACK).
Spectrum vibration_spectrum(const Packing& packing, const PairLaw& law);

/// What an MD run asks of the eigensolver: only what its perturbation and observers use.
/// t₁ needs ω₁, the time step ω_max (the Lanczos estimate of k_max when not every mode is
/// computed), a mode kick that mode's vector, the all-modes kick and the covariance every
/// vector — affordable up to `dense_rows`; above it the run uses the lowest `lowest` modes.
struct VibrationSpectrumRequest {
    PerturbationKind kind = PerturbationKind::mode;
    std::size_t mode = 1;     ///< for kind = mode (1-based)
    bool covariance = false;  ///< the run observes the covariance
    /// Up to this many rows of the reduced K (2 × mobile non-rattlers) every mode is computed
    /// densely, with vectors: the paper's all-modes superposition and the full 2N′ × 2N′
    /// covariance. Above it, the lowest `lowest` modes by shift-invert, and
    ///  - a mode kick needs mode ≤ lowest;
    ///  - the all-modes kick is the equal superposition of those modes (equal energy per mode);
    ///  - the covariance is that of the displacements projected on those modes (ω^c_k for
    ///    k ≤ lowest), never a 2N′ × 2N′ matrix;
    ///  - a random kick needs no vector (ω₁ only, unless the covariance asks for them).
    std::size_t dense_rows = 6000;
    /// Above dense_rows: how many of the lowest modes (0 picks: the mode kick's L, at least
    /// 64 with the covariance; 128 for all-modes; 1 for a random kick, 128 with the
    /// covariance).
    std::size_t lowest = 0;
};

/// The spectrum \p request needs (dense below request.dense_rows, else the lowest modes by
/// the sparse shift-invert route on the calling rank alone). Spectrum::complete() tells
/// run_vibration which case it is.
Spectrum vibration_spectrum(const Packing& packing, const PairLaw& law, const VibrationSpectrumRequest& request);

/// Fraction of Σ D Δω within ±halfwidth of \p omega.
double spectral_weight(const std::vector<double>& omega, const std::vector<double>& density, double center,
                       double halfwidth);

}  // namespace jamvib
