#pragma once
/// \file spectrum.hpp
/// Eigenmodes of the dynamical matrix: the harmonic prediction ω_l = √k_l.
///
/// The request (what the user wants) is separate from the solver that computes it
/// (dense LAPACK, SLEPc shift-and-invert Krylov–Schur, SLEPc spectrum slicing), as in
/// OpenMM's split between API objects and kernels.
///
/// Numbering: modes are numbered from 1 = the lowest non-trivial mode after removing
/// rattlers (their rows are dropped) and the two rigid translations of a periodic box
/// (deflated exactly). Eigenvalues are of the mass-weighted Hessian, k = ω².
#include <cstddef>
#include <string>
#include <vector>

#include "jamvib/hessian.hpp"
#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// Which eigensolver to use.
enum class SolverKind {
    automatic,       ///< dense for small systems or all modes, SLEPc otherwise
    dense,           ///< LAPACK dsyevd on the full matrix (all modes)
    shift_invert,    ///< SLEPc Krylov–Schur with shift-and-invert (MUMPS Cholesky): lowest K
    slicing,         ///< SLEPc spectrum slicing (MUMPS inertia): every mode in [ω₁, ω₂]
};
SolverKind parse_solver(const std::string& text, const std::string& what = "--solver");
std::string to_string(SolverKind kind);

/// What the user asks for.
struct SpectrumRequest {
    enum class Which { all, lowest, range };
    Which which = Which::all;
    std::size_t count = 0;             ///< for `lowest`: how many non-trivial modes
    double omega_min = 0, omega_max = 0;  ///< for `range`: frequency interval
    bool vectors = false;              ///< also return eigenvectors
    SolverKind solver = SolverKind::automatic;
    HessianOptions hessian;            ///< stressed/unstressed, mass weighting
    double tolerance = 1e-12;          ///< relative tolerance for iterative solvers
    std::vector<std::string> solver_options;  ///< passed through to PETSc/SLEPc (e.g. "-eps_ncv", "64")
};

/// The computed spectrum.
struct Spectrum {
    std::size_t n = 0;                  ///< particles in the packing
    std::size_t n_rattlers = 0;
    std::size_t n_zero_removed = 0;     ///< rigid translations deflated (2 for a periodic box)
    std::size_t n_zero_unexpected = 0;  ///< further modes with |k| < zero_threshold, kept and reported
    double zero_threshold = 0;          ///< |k| below this counts as zero (relative to k_max)
    double k_max = 0;                   ///< largest eigenvalue (or an upper bound) of K
    std::string solver;                 ///< which solver ran
    std::vector<double> eigenvalues;    ///< [K] ascending, k = ω²
    std::vector<double> frequencies;    ///< [K] ω = √k (negative k gives −√|k|)
    std::vector<double> residuals;      ///< [K] ‖K v − k v‖₂ for unit v
    std::vector<double> participation;  ///< [K] (Σ_i |e_i|²)² / (N Σ_i |e_i|⁴)
    std::vector<double> eigenvectors;   ///< [K × 2N] row-major if requested; rattler entries 0

    [[nodiscard]] std::size_t size() const noexcept { return eigenvalues.size(); }
    /// Eigenvector of mode index k (0-based into the arrays), 2N entries.
    [[nodiscard]] const double* vector(std::size_t k) const { return eigenvectors.data() + k * 2 * n; }
};

/// Computes the spectrum of the packing's dynamical matrix under \p law.
Spectrum compute_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request = {});

/// Dense route (LAPACK dsyevd through OpenBLAS): all non-trivial modes.
Spectrum dense_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request = {});

}  // namespace jamvib
