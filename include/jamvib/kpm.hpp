#pragma once
/// \file kpm.hpp
/// The density of states from matrix-vector products only (kernel polynomial method): no
/// eigendecomposition, memory O(N), cost O(moments · probes · nonzeros), so D(ω) is
/// available at sizes where a dense or all-modes spectrum is not.
///
/// The eigenvalues λ = ω² of the dynamical matrix K (rattlers and fixed disks removed, the two
/// rigid translations of a periodic box projected out of every probe) are mapped onto
/// x = λ/a − 1 ∈ [−1, 1), a = (1 + margin)·k_bound/2 with k_bound ≥ k_max (the Gershgorin
/// bound), and the spectral density ρ(x) = Σ_k δ(x − x_k)/D' is expanded in Chebyshev
/// polynomials with Jackson damping. The moments μ_n = tr T_n(x(K)) / D' are estimated with
/// Rademacher probes r: μ_n ≈ Σ_r rᵀT_n r / Σ_r rᵀr, so μ_0 = 1 and ∫ D(ω) dω = 1 exactly.
/// Near ω = 0 the kernel's resolution is uniform in ω (x = cos θ, ω ≈ √(a/2)(π − θ)):
/// Δω ≈ π √(a/2) / moments, the quantity that limits the low-frequency counts.
///
/// Stochastic Lanczos quadrature (SLQ) is the second estimator of the same measure, on the same
/// probes: moments/2 Lanczos steps per probe (the matrix-vector products of KPM's moments/2)
/// give the Gauss quadrature of the probe's spectral measure, nodes θ_j (Ritz values) with
/// weights τ_j (squared first components of the tridiagonal's eigenvectors), exact for
/// polynomials of degree < moments. D(ω) is then the weight of the nodes √θ_j in each bin: no
/// kernel, no smoothing, and the nodes never leave the spectrum's range.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"
#include "jamvib/packing_slab.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

/// The stochastic estimator of the spectral measure: kernel polynomial method (Jackson-damped
/// Chebyshev moments) or stochastic Lanczos quadrature (Gauss nodes and weights).
enum class StochasticDosMethod { kpm, slq };
/// "kpm" or "slq".
std::string to_string(StochasticDosMethod method);

struct KpmOptions {
    StochasticDosMethod method = StochasticDosMethod::kpm;
    /// Chebyshev moments (even): the resolution near ω = 0 is π√(a/2)/moments. The cumulative
    /// D(ω) and the low-frequency count are limited by the probes, not the moments, from 256 on
    /// (`jamvib-bench-accuracy --knob kpm`); more moments resolve the shape of D near ω = 0.
    /// slq: moments/2 Lanczos steps per probe, the same matrix-vector products as kpm.
    std::size_t moments = 256;
    std::size_t probes = 16;  ///< Rademacher probe vectors (stochastic error ∝ 1/√(probes · 2N))
    std::uint64_t seed = 1;   ///< probe streams keyed by (seed, probe, disk, component): rank independent
    double margin = 0.01;     ///< relative room above the Gershgorin bound, so no λ maps onto x = 1
    HessianOptions hessian;   ///< stressed/unstressed, mass weighting
    /// true: K distributed over every rank of the Session (collective); false: the calling
    /// rank alone (a scene deals packings to ranks).
    bool distributed = true;
};

/// The Chebyshev moments of one packing's K, per probe, and the map λ = a (x + 1). For slq also
/// the Gauss quadrature each probe's moments come from (the moments are those of the quadrature
/// measure, so every consumer of moments reads an slq estimate as well).
struct KpmMoments {
    StochasticDosMethod method = StochasticDosMethod::kpm;
    std::vector<double> moments;        ///< [M] μ_n averaged over probes (μ_0 = 1)
    std::vector<double> probe_moments;  ///< [probes × M] each probe's rᵀT_n r / rᵀr
    std::vector<double> probe_weights;  ///< [probes] rᵀr (the weights of the average)
    double scale = 0;                   ///< a: λ = a (x + 1)
    double k_bound = 0;                 ///< the Gershgorin bound on k_max used for a
    std::size_t dimension = 0;          ///< D': non-trivial degrees of freedom (2·kept disks − translations)
    std::size_t matvecs = 0;            ///< products with K (moments/2 per probe)
    double seconds = 0;
    /// slq: [probes × moments/2] Gauss nodes θ_j = Ritz values of the Lanczos tridiagonal (λ
    /// units, ε/(m σ_s²)), and their weights τ_j (each probe's sum to 1; a probe whose Krylov
    /// space closed early pads with weight 0).
    std::vector<double> nodes, node_weights;
    /// slq: max over probes of θ_max + β_k |s_k,max| (the top Ritz value plus its residual
    /// norm), the Lanczos estimate of k_max; 0 for kpm.
    double lanczos_bound = 0;
};

/// Moments of K for \p packing under \p law, with K a distributed PETSc matrix over the ranks
/// of the Session (collective; one rank works as well). Needs a jamvib::Session. Input
/// errors: moments < 2 or odd, probes = 0, a packing without non-trivial degrees of freedom.
KpmMoments kpm_moments(const Packing& packing, const PairLaw& law, const KpmOptions& options = {});

/// The stochastic Lanczos quadrature of K on the probes of kpm_moments (same seed, same
/// translations projected out, options.method ignored): moments/2 Lanczos steps per probe,
/// without reorthogonalization (rounding makes ghost copies of converged Ritz values, which
/// share the weight of the one they copy, so the quadrature stays right). Collective like
/// kpm_moments, same input errors.
KpmMoments slq_quadrature(const Packing& packing, const PairLaw& law, const KpmOptions& options = {});

/// kpm_moments or slq_quadrature, as options.method says.
KpmMoments stochastic_dos(const Packing& packing, const PairLaw& law, const KpmOptions& options = {});

/// stochastic_dos of a packing held in parts over the ranks (PackingSlab; options.distributed),
/// collective over MPI_COMM_WORLD: placed and checked as compute_spectrum(PackingSlab, …) does
/// (\p source names it in messages), K by rows with nothing of size N on any rank. The probes
/// are keyed by disk, so the moments equal those of the whole packing to rounding.
KpmMoments stochastic_dos(const PackingSlab& slab, const PairLaw& law, const KpmOptions& options,
                          const std::string& source = "packing");

/// The Jackson-damped KPM density of ω = √λ, integrated exactly over each bin [e_b, e_{b+1}]
/// of \p omega_edges (ascending, ≥ 0) and divided by its width, so that Σ_b D_b Δ_b is the
/// weight inside the edges (1 when they cover [0, √(2a)]). For slq: the quadrature weight of
/// the nodes √θ_j in each bin [e_b, e_{b+1}) (the last bin closed) over its width.
struct KpmDensity {
    std::vector<double> edges;    ///< [B + 1] the edges asked for
    std::vector<double> density;  ///< [B] D(ω) from the probe-averaged moments
    std::vector<double> error;    ///< [B] standard error of D_b over the probes (their spread / √probes)
    /// Δω of the kernel at ω = 0: π √(a/2) / moments (slq: the same figure, the spacing of
    /// the lowest Gauss node of a measure spread over [0, 2a] with moments/2 nodes).
    double resolution = 0;
    /// ∫ D over [0, resolution]: the weight the kernel cannot tell from zero modes (true zero
    /// modes besides the removed translations, or modes softer than the resolution).
    double zero_weight = 0;
};

/// D(ω) on \p omega_edges from \p moments (one packing), or from several packings' moments
/// averaged with equal weight per packing (each on its own scale).
KpmDensity kpm_density(const std::vector<const KpmMoments*>& packings, const std::vector<double>& omega_edges);

/// ⟨ω⟩ = ∫ ω D(ω) dω of the damped expansion (quadrature on 8·moments points in θ); slq:
/// Σ_j τ_j √θ_j over the probes' nodes.
double kpm_mean_frequency(const std::vector<const KpmMoments*>& packings);

/// The largest √(2a) (the upper end of the ω range the expansions cover) over \p packings; for
/// slq √lanczos_bound, at or above every node.
double kpm_omega_limit(const std::vector<const KpmMoments*>& packings);

/// Writes \p moments to an HDF5 file (`/kpm/moments`, `probe_moments` [probes, M],
/// `probe_weights`, attributes method, scale, k_bound, dimension, matvecs, seconds; slq adds
/// `/kpm/nodes`, `/kpm/node_weights` [probes, moments/2] and lanczos_bound), atomically.
void write_kpm_moments(const std::string& path, const KpmMoments& moments);
/// Reads a file written by write_kpm_moments; input error naming the file if it is not one.
KpmMoments read_kpm_moments(const std::string& path);

}  // namespace jamvib
