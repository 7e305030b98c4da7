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
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "jamvib/hessian.hpp"
#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"
#include "jamvib/packing_slab.hpp"

namespace jamvib {

/// Which eigensolver to use.
enum class SolverKind {
    automatic,     ///< dense for small systems or all modes, SLEPc otherwise
    dense,         ///< LAPACK on the full matrix (dsytrd, dstedc, blocked back-transform; all modes)
    shift_invert,  ///< Krylov–Schur with shift-and-invert (SLEPc's, or jamvib's block one): lowest K
    /// Every mode in [ω₁, ω₂]: slices of at most SolverTuning::slice_block modes cut by
    /// MUMPS inertias, each solved by shift-and-invert; a range from ω₁ = 0 without soft modes
    /// and with at most a slice's worth is counted by one inertia and solved as the lowest K
    /// on one positive-definite shift (no slice) where the block route serves it.
    slicing,
};
SolverKind parse_solver(const std::string& text, const std::string& what = "--solver");
std::string to_string(SolverKind kind);

/// Where the SLEPc routes keep K and its factorization on several ranks (one rank: the same).
enum class Layout {
    /// The fastest layout whose predicted per-rank peak memory (plan_spectrum) fits
    /// SolverTuning::memory_per_rank; replicated is faster where both fit.
    automatic,
    /// Every rank holds K whole and factors its own copy (P × one factor's memory): the lowest
    /// K by one block Krylov–Schur whose basis is split by rows over the ranks (or with
    /// block = 0 one inertia-bounded slice per rank), slicing with each rank's share of slices.
    replicated,
    /// K assembled by rows over the ranks and one MUMPS factorization shared by them (its
    /// entries split over the ranks), SLEPc's Krylov–Schur with the basis split by rows:
    /// slower solves, about 1/P of the large objects per rank.
    distributed,
};
Layout parse_layout(const std::string& text, const std::string& what = "--layout");
std::string to_string(Layout layout);

/// How the ranks of a solve on several ranks hold the eigenvectors (SpectrumRequest::vectors).
enum class VectorsLayout {
    gathered,  ///< every rank holds every vector whole: Spectrum::eigenvectors is [K][2N]
    /// Each rank holds the entries of one interval of disks, [Spectrum::vectors_first_disk,
    /// Spectrum::vectors_end_disk): Spectrum::eigenvectors is [K][2 (end − first)], 1/P of the
    /// gathered size. The intervals of the ranks tile [0, N) in rank order of the solve's
    /// communicator (MPI_COMM_WORLD), so a rank's slice of the [K][2N] mode file is one column
    /// range. The intervals split [0, N) evenly (rank q of P from q·⌊N/P⌋ + min(q, N mod P)),
    /// rattlers included, as read_packing_slab splits the packing.
    distributed,
};

/// How the SLEPc routes cut and block their work. Tuning only: the modes returned are the
/// same to the solver tolerance whatever these are; the defaults are the fastest measured by
/// jamvib-bench-spectrum (docs/design.md, "Block Krylov–Schur", "Spectrum slicing driver").
struct SolverTuning {
    static constexpr std::size_t automatic_block = std::size_t(-1);
    /// Shift-invert solves where each rank holds K whole (a one-rank run; in the replicated layout
    /// the lowest K and each rank's slices): vectors per block of jamvib's block
    /// Krylov–Schur, whose orthogonalization and triangular solves work on blocks (BLAS-3);
    /// 0 — SLEPc's Krylov–Schur, one vector at a time, as on distributed factors.
    /// automatic_block takes 8, or 16 from 500 wanted pairs on (the Gram–Schmidt over a large
    /// basis reads it once per block; jamvib-bench-spectrum --lowest). PETSc's `-jamvib_block B`
    /// sets it only where it is left automatic (an explicit value wins); `-eps_*` / `-st_*`
    /// options apply to SLEPc's route only.
    std::size_t block = automatic_block;
    /// Spectrum slicing: at most this many modes per slice (each its own shift and
    /// factorization), ≥ 10 (jamvib-bench-spectrum --slice-block).
    std::size_t slice_block = 100;
    /// SLEPc routes on several ranks (SpectrumRequest::distributed): which layout (Layout).
    Layout layout = Layout::automatic;
    /// Bytes of memory each rank may use, for Layout::automatic; 0: the node's memory
    /// (MemTotal, or the cgroup's limit where lower) divided by the ranks on the node.
    double memory_per_rank = 0;
};

/// What the user asks for.
struct SpectrumRequest {
    enum class Which { all, lowest, range };
    Which which = Which::all;
    std::size_t count = 0;                ///< for `lowest`: how many non-trivial modes
    double omega_min = 0, omega_max = 0;  ///< for `range`: frequency interval
    bool vectors = false;                 ///< also return eigenvectors
    /// With vectors on several ranks: gathered on every rank (the default), or distributed by
    /// disk intervals where the route computes them by rows (jamvib's block Krylov–Schur:
    /// the row-split and distributed-block routes). The other routes (SLEPc's Krylov–Schur,
    /// slices, dense) gather them, and Spectrum::vectors_layout says which was done. On one
    /// rank, or a request that is not distributed, they are gathered.
    VectorsLayout vectors_layout = VectorsLayout::gathered;
    SolverKind solver = SolverKind::automatic;
    HessianOptions hessian;    ///< stressed/unstressed, mass weighting
    double tolerance = 1e-12;  ///< relative tolerance for iterative solvers
    /// PETSc/SLEPc options for this solve only, as on a command line (e.g. {"-eps_ncv", "64"};
    /// a word is a value unless it starts with '-' and a letter). They are set in PETSc's
    /// options database for the call and the previous values restored after it, so they
    /// override the Session's options of the same name and never leak into another call.
    /// Errors (input): an entry that is not an option, any option with the dense solver (which
    /// reads none), and options no solver of this call read (misspelled, or not for the route
    /// taken: the block route reads no -eps_* option).
    std::vector<std::string> solver_options;
    /// true: SLEPc solvers run on all ranks of MPI_COMM_WORLD (collective call, every rank
    /// gets the whole result); false: this rank alone (MPI_COMM_SELF), for ensembles of
    /// packings spread over ranks. The dense solver always runs on the calling rank.
    bool distributed = true;
    SolverTuning tuning;  ///< block sizes and the split over ranks of the SLEPc routes
    /// Certify a lowest-K solve of a route not bounded by inertia counts (the block route on one
    /// shift, SLEPc's Krylov–Schur): one MUMPS LDLᵀ of K − σI at σ just above the K-th eigenvalue
    /// must count exactly K modes (plus the translations) below σ; a count above that means a
    /// missed mode, and the solve is redone with every counted mode wanted. false skips the
    /// count and its indefinite factorization (Spectrum::certified is then false).
    bool certify = true;
};

/// The computed spectrum.
struct Spectrum {
    std::size_t n = 0;  ///< particles in the packing
    std::size_t n_rattlers = 0;
    std::size_t n_zero_removed = 0;     ///< rigid translations deflated (2 for a periodic box)
    std::size_t n_zero_unexpected = 0;  ///< further modes with |k| < zero_threshold, reported (kept in the
                                        ///< arrays whenever they fall in the requested set)
    std::size_t n_negative = 0;         ///< modes with k < −zero_threshold (not a minimum), reported
    std::size_t n_dof = 0;              ///< size of the reduced matrix: 2 × (N − rattlers − fixed)
    /// |k| below this counts as zero: 64 ε √nnz(K) k_max, the rounding scale of K's
    /// translations (docs/design.md, "Zero threshold"); absolute, in units of k.
    double zero_threshold = 0;
    double k_max = 0;                    ///< largest eigenvalue (or an upper bound) of K
    std::string solver;                  ///< which solver ran: "dense", "shift-invert" or "slicing"
    double seconds = 0;                  ///< wall time of the solve (assembly included)
    std::size_t slices = 0;              ///< slicing: number of inertia-bounded slices solved
    Layout layout = Layout::replicated;  ///< SLEPc routes: where K and its factor lived (one rank: replicated)
    /// True if the arrays are known to hold every mode of the requested set, none missed: the
    /// dense route (all modes), slices that each returned their inertia count, or (lowest K)
    /// the count inertia_below at inertia_shift. False where SpectrumRequest::certify was off.
    bool certified = false;
    /// ν(inertia_shift), eigenvalues of K below inertia_shift (the deflated translations
    /// included where inertia_shift > 0), from the certification count of a lowest-K solve;
    /// −1 if none ran.
    std::int64_t inertia_below = -1;
    double inertia_shift = 0;  ///< σ of that count, just above the K-th eigenvalue (units of k)
    /// The tolerance the residuals were held to: SpectrumRequest::tolerance (at least 1e-14 on
    /// the iterative routes), or SLEPc's -eps_tol where that is looser.
    double tolerance = 0;
    /// Every residual in `residuals` is at most this, enforced (a larger one is an error):
    /// 10 k_max max(tolerance, ε √n_dof) (docs/design.md, "Residuals").
    double residual_bound = 0;
    /// Wall seconds of the solver's stages in the order they ran (SLEPc routes: "assembly",
    /// "k_max", "solve", "residuals", ...); rank-local clocks.
    std::vector<std::pair<std::string, double>> stage_seconds;
    std::vector<double> eigenvalues;    ///< [K] ascending, k = ω²
    std::vector<double> frequencies;    ///< [K] ω = √k (negative k gives −√|k|)
    std::vector<double> residuals;      ///< [K] ‖K v − k v‖₂ for unit v
    std::vector<double> participation;  ///< [K] (Σ_i |e_i|²)² / (N Σ_i |e_i|⁴)
    /// [K × vector_length()] row-major if requested, unit vectors over all 2N entries; disk d's
    /// (x, y) at 2 (d − first disk); rattler entries 0.
    std::vector<double> eigenvectors;
    /// How this rank holds eigenvectors: gathered ([K][2N] on every rank) or distributed (this
    /// rank's disks [vectors_first_disk, vectors_end_disk) only; VectorsLayout).
    VectorsLayout vectors_layout = VectorsLayout::gathered;
    /// VectorsLayout::distributed: this rank's disks, first and one past the last (unused when
    /// gathered, where every vector spans [0, n)).
    std::size_t vectors_first_disk = 0, vectors_end_disk = 0;

    [[nodiscard]] std::size_t size() const noexcept { return eigenvalues.size(); }
    /// Entries of one vector on this rank: 2N gathered, 2 (end − first) distributed.
    [[nodiscard]] std::size_t vector_length() const noexcept {
        return vectors_layout == VectorsLayout::distributed ? 2 * (vectors_end_disk - vectors_first_disk) : 2 * n;
    }
    /// True if the arrays hold every non-trivial mode (all rows of the reduced K but the
    /// deflated translations).
    [[nodiscard]] bool complete() const noexcept { return size() + n_zero_removed == n_dof; }
    /// Eigenvector of mode index k (0-based into the arrays): vector_length() entries (2N
    /// gathered; this rank's disks distributed).
    [[nodiscard]] const double* vector(std::size_t k) const { return eigenvectors.data() + k * vector_length(); }
};

/// One way to run a request: a layout and route with its predicted peak memory per rank.
struct RoutePlan {
    Layout layout = Layout::replicated;  ///< replicated or distributed (one rank: replicated)
    std::string route;                   ///< e.g. "row-split", "one-factor", "slicing", "dense"
    double peak_bytes_per_rank = 0;      ///< the memory model's prediction (docs/design.md)
    bool fits = false;                   ///< peak_bytes_per_rank <= SpectrumPlan::memory_per_rank
};

/// What compute_spectrum would run for a request, without solving: the solver, the routes it
/// considered (fastest first) with their predicted per-rank peaks, the one it takes and why.
struct SpectrumPlan {
    SolverKind solver = SolverKind::automatic;  ///< as resolved (never automatic)
    int ranks = 1;                              ///< ranks that share the solve
    double memory_per_rank = 0;                 ///< bytes, the budget the choice used
    std::size_t rows = 0;                       ///< rows of the reduced K: 2 × mobile disks
    double nonzeros = 0;                        ///< entries of K (scalars)
    double factor_entries = 0;                  ///< entries of one sparse factor (fill law)
    std::size_t modes = 0;                      ///< modes wanted (lowest K; a slice's worth for ranges)
    std::vector<RoutePlan> candidates;          ///< fastest first
    RoutePlan chosen;
    std::string reason;  ///< one sentence: why this route
};

/// The plan for \p request (collective over MPI_COMM_WORLD where request.distributed, like
/// compute_spectrum; the packing is scanned for its pairs, nothing is factored). Errors (input):
/// a memory_per_rank that is not a positive finite number of bytes.
SpectrumPlan plan_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request = {});

/// The default SolverTuning::memory_per_rank: MemTotal of /proc/meminfo (or the cgroup's memory
/// limit where lower), divided by the ranks of MPI_COMM_WORLD on this node (collective).
double node_memory_per_rank();

/// Computes the spectrum of the packing's dynamical matrix under \p law.
///
/// `automatic` picks: dense when all modes are asked for (up to 40000 rows), for the lowest K
/// when the reduced matrix has at most 400 rows, K ≥ rows/4 or no Session is active, and for a
/// frequency range up to 4000 rows; SLEPc shift-and-invert for the lowest K otherwise; SLEPc
/// slicing for a range above 4000 rows. `shift_invert` with a range or all modes runs slicing (the only SLEPc route
/// for an interval). SLEPc calls are collective over MPI_COMM_WORLD unless
/// request.distributed is false. Zero modes beyond the deflated translations are counted in
/// n_zero_unexpected, never silently dropped.
Spectrum compute_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request = {});

/// compute_spectrum of a packing held in parts over the ranks (PackingSlab), collective over
/// MPI_COMM_WORLD: the disks are placed in space first (each rank receives the strips its rows
/// of K lie in, with a halo), the file's claims about neighbours are checked there (\p source
/// names it in messages: coincident disks, the network against the geometry, the rattler
/// flags), and K is assembled by rows with nothing of size N on any rank. The solver as for a
/// whole packing; Layout::automatic plans as plan_spectrum does. Where the dense solver or
/// the replicated layout runs, the whole packing is gathered on every rank, as they hold it
/// anyway.
Spectrum compute_spectrum(const PackingSlab& slab, const PairLaw& law, const SpectrumRequest& request,
                          const std::string& source = "packing");

/// plan_spectrum for a packing held in parts (collective: the disks are placed and their
/// pairs counted, as compute_spectrum would).
SpectrumPlan plan_spectrum(const PackingSlab& slab, const PairLaw& law, const SpectrumRequest& request,
                           const std::string& source = "packing");

/// Dense route (LAPACK through OpenBLAS: dsytrd, dstedc and a blocked back-transform): all
/// non-trivial modes, filtered by the request (lowest K or frequency range). Runs on the calling rank only.
Spectrum dense_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request = {});

/// SLEPc route (PETSc MATAIJ with block size 2 assembled by rows over the ranks, MUMPS
/// Cholesky): `shift_invert` for the lowest request.count modes, `slicing` for every mode in
/// [omega_min, omega_max] (or all modes for Which::all). Each shift-and-invert solve where
/// one rank holds K whole runs jamvib's block Krylov–Schur (request.tuning.block > 0) on a CHOLMOD
/// LLᵀ (positive definite K − σI), an LDLᵀ on CHOLMOD's supernodes (interior σ) or, where that
/// is not accurate, MUMPS's pivoted LDLᵀ; SLEPc's Krylov–Schur otherwise.
Spectrum slepc_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request, SolverKind kind);

/// What a mode file records besides the spectrum (attributes of /modes).
struct ModeFileMetadata {
    std::string packing;          ///< path of the packing file the modes belong to
    double alpha = 1.0;           ///< law exponent used for K
    Sides sides = Sides::single;  ///< sidedness used for K
    bool stressed = true;         ///< false: --unstressed (tension term dropped)
    bool mass_weighted = true;
};

/// Writes /modes/{eigenvalues, frequencies, residuals, participation[, eigenvectors]} with
/// attributes (layout in data/README.md, "Mode files") atomically through AtomicOutput.
void write_modes(const std::string& path, const Spectrum& spectrum, const ModeFileMetadata& metadata);

/// The same file as write_modes, written by every rank of MPI_COMM_WORLD together (collective:
/// every rank calls it with its Spectrum of the same solve). Rank 0 writes the metadata and the
/// 1-D arrays; every rank writes its own column range of /modes/eigenvectors by parallel HDF5
/// (MPI-IO, one collective write): a distributed Spectrum its disk interval, a gathered one an
/// equal share of the disks from its whole copy. Nothing is gathered. Atomic as write_modes
/// (one temporary named by rank 0, renamed once every rank has closed it); a failure on any
/// rank is thrown on every rank and leaves no file. Input error (on every rank) for a
/// distributed Spectrum whose intervals do not tile [0, n) in rank order or whose arrays do not
/// match them.
void write_modes_collective(const std::string& path, const Spectrum& spectrum, const ModeFileMetadata& metadata);

/// Reads a mode file written by write_modes (or any file with that layout); every array is
/// checked (shapes, finiteness, ascending eigenvalues); errors are input errors naming
/// the file and dataset.
Spectrum read_modes(const std::string& path, ModeFileMetadata* metadata = nullptr);

}  // namespace jamvib
