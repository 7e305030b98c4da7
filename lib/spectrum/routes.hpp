#pragma once
// Internal: the SLEPc spectrum routes, one file each (route_*.cpp), and what they share
// (route_common.cpp). compute.cpp is the one place that chooses among them.
//
//   route_one_factor.cpp   lowest K by SLEPc's Krylov–Schur on one factor of K − σI: on one
//                          rank, or one MUMPS factor distributed over all ranks
//   route_row_split.cpp    lowest K by jamvib's block Krylov–Schur, each rank holding K and its
//                          CHOLMOD factor, the basis split by rows over the ranks
//   route_rank_slices.cpp  lowest K as one inertia-bounded slice per rank
//   route_slicing.cpp      every mode in an interval by inertia-bounded slices (and the lowest K
//                          beyond a slice's worth as the slices of [0, k_top))
//   route_range.cpp        a frequency range: the soft-mode counts at 0 and, from ω = 0 with at
//                          most a slice's worth, the range as the lowest K
//   route_slepc_slicing.cpp an interval by SLEPc's own slicing, where the options ask for it
//   certify.cpp            the inertia count that certifies a lowest K found on one shift
//
// The EPS is owned by the route that runs it; the routes differ only in how it is configured
// (the deal.II slepc_solver.h split).
#include <petscmat.h>
#include <slepceps.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hessian/hessian_petsc.hpp"
#include "jamvib/spectrum.hpp"
#include "linalg/block_krylov_schur.hpp"
#include "linalg/petsc_handles.hpp"
#include "linalg/shift_inverse.hpp"

namespace jamvib::route {

using detail::DistributedHessian;

/// Splits a solve into named stages (Spectrum::stage_seconds).
class StageClock {
public:
    explicit StageClock(std::vector<std::pair<std::string, double>>& out) : out_(out) {}
    /// Records the time since the previous mark (or construction) under \p name.
    void mark(const std::string& name) {
        const auto now = std::chrono::steady_clock::now();
        out_.emplace_back(name, std::chrono::duration<double>(now - last_).count());
        last_ = now;
    }

private:
    std::vector<std::pair<std::string, double>>& out_;
    std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// The ranks that share the independent work of spectrum slicing (inertia counts and
/// slices), each with its own sequential copy of K: MPI_COMM_WORLD when the request is
/// distributed, MPI_COMM_SELF otherwise (a team of one).
struct Team {
    MPI_Comm comm = MPI_COMM_SELF;
    int rank = 0, size = 1;
};

/// What every route works on: the request, the team, K assembled on \p comm with its
/// translations, k_max and the zero threshold, and the spectrum being filled. Built by
/// make_problem (route_common.cpp); neither copied nor moved (the clock refers into s).
struct Problem {
    Problem(const SpectrumRequest& request, const Team& team, MPI_Comm comm);
    Problem(const Problem&) = delete;
    Problem& operator=(const Problem&) = delete;

    SpectrumRequest request;  ///< the caller's, with the block size default filled
    Team team;
    MPI_Comm comm;  ///< where K lives: PETSC_COMM_WORLD (distributed) or PETSC_COMM_SELF
    DistributedHessian H;
    std::vector<petsc::VecHandle> translations;
    std::vector<Vec> deflation;  ///< the translations' handles, for every solve
    Spectrum s;
    StageClock clock;
    double zero = 0;              ///< s.zero_threshold
    double shift = 0;             ///< σ < 0 of the positive-definite factors (detail::shift_below_zero)
    double tol = 0;               ///< iterative tolerance (request.tolerance, at least 1e-14)
    std::size_t nontrivial = 0;   ///< rows minus the deflated translations
    std::size_t slice_block = 0;  ///< modes per slice (request.tuning.slice_block, at least 10)

    [[nodiscard]] Mat A() const { return H.matrix.get(); }
};

/// Assembles K on p.comm, the translations, k_max and the zero threshold into \p p (stages
/// "assembly", "k_max"); false (nothing solved) when no disk is mobile.
bool prepare(Problem& p, const Packing& packing, const PairLaw& law);
/// As prepare(p, packing, law) with K already assembled on p.comm (from slabs: place_slab).
bool prepare(Problem& p, detail::DistributedHessian assembled);

// --- shared steps (route_common.cpp) -------------------------------------------------------

/// A Krylov–Schur shift-and-invert EPS on \p A for the \p want eigenvalues nearest \p target,
/// set up (K − σI factored), \p deflation kept out of the Krylov basis (CHOLMOD where K − σI is
/// known positive definite on one rank, MUMPS otherwise).
petsc::EpsHandle setup_sinvert(Mat A, MPI_Comm comm, const char* prefix, double target, std::size_t want, double tol,
                               const std::vector<Vec>& deflation, bool positive_definite, bool from_options);

/// Shift-and-invert Krylov–Schur for the \p want modes nearest a target just below 0 into \p eps.
void run_shift_invert(petsc::EpsHandle& eps, Mat A, MPI_Comm comm, const char* prefix, double sigma, std::size_t want,
                      double tol, const std::vector<Vec>& deflation, bool from_options);

/// Largest eigenvalue of K (Lanczos on one rank; block Lanczos split over a team).
double team_largest_eigenvalue(Mat A, MPI_Comm comm, const Team& team);

/// K applied to blocks of this rank's rows (every row where K is sequential), for the block routes.
class MatrixOperator final : public detail::BlockOperator {
public:
    explicit MatrixOperator(Mat A);
    [[nodiscard]] std::size_t rows() const override { return rows_; }
    void apply(const double* x, double* y, std::size_t cols) override;

private:
    Mat A_;
    std::size_t rows_ = 0;
    petsc::VecHandle x_, y_;
};

/// Numbers of eigenvalues of K below σ, from the inertia of a MUMPS LDLᵀ of K − σI; one
/// MUMPS analysis serves every σ (detail::MumpsShiftedFactor).
class InertiaCounter {
public:
    explicit InertiaCounter(Mat A) : factor_(A) {}
    std::int64_t operator()(double sigma) {
        factor_.factor(sigma);
        return factor_.negative_count();
    }
    /// Frees the factor (before the solves need the memory).
    void release() { factor_.release(); }

private:
    detail::MumpsShiftedFactor factor_;
};

/// ν(σ) for every σ of \p sigmas, the counts spread over the team's ranks (round robin).
std::vector<std::int64_t> counts_below(InertiaCounter& count_below, const std::vector<double>& sigmas,
                                       const Team& team);

/// Collective over the team: if any rank caught an error (\p failure non-empty), every rank
/// throws, with the message of the lowest failing rank, so that no rank waits forever.
void agree_on_failure(const std::string& failure, const Team& team);

/// Gathers the pairs every team rank found into \p s on every rank, ascending in k.
void merge_over_team(Spectrum& s, const Team& team, bool vectors);

/// Keeps the lowest \p want pairs of \p s.
void keep_lowest(Spectrum& s, std::size_t want, bool vectors);

/// Returns the heap's freed memory to the system before a large allocation.
void release_free_heap();

/// A first guess for k_want, the eigenvalue below which the lowest \p want modes lie.
double first_guess_k(std::size_t want, const Spectrum& s);

/// ω = √k, negative for a negative k (an unstable mode keeps its sign).
double signed_frequency(double k);

/// Participation ratio (Σ_i e_i²)² / (N Σ_i e_i⁴) of a mode from its per-disk sums of
/// e_i² = |u_i|² and e_i⁴ over N disks (rattlers count, with e_i = 0); scale invariant.
double participation_ratio(double sum_e2, double sum_e4, std::size_t n);

/// Adds Σ e² and Σ e⁴ (e² = |u_b|² per disk block) of the \p blocks disk blocks at \p a
/// (x, y interleaved) to sums[0] and sums[1].
void add_block_sums(const double* a, std::int64_t blocks, double sums[2]);

/// Writes \p blocks blocks held at \p a, of the disks \p disks, times \p scale, into the
/// full-layout vector \p full ([2N], disk-indexed; rattlers untouched).
void scatter_to_disks(const std::uint32_t* disks, std::int64_t blocks, const double* a, double scale,
                      std::vector<double>& full);

/// Appends one eigenpair to \p s: \p v (normalized here) with eigenvalue \p k, its residual
/// ‖Kv − kv‖ (r is workspace), participation and (optionally) the full-layout vector.
void record_pair(const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, Vec v, Vec r, double k,
                 Spectrum& s);

struct Pair {
    double k;
    PetscInt index;
};

/// Reads the converged pairs of \p eps and records those accepted by \p keep, ascending,
/// at most \p max_pairs.
template <typename Keep>
void collect(EPS eps, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, Spectrum& s,
             Keep keep, std::size_t max_pairs) {
    PetscInt nconv = 0, max_it = 0;
    JAMVIB_PETSC(EPSGetConverged(eps, &nconv));
    PetscReal tol = 0;  // the EPS's own, -eps_tol included: the residuals are bounded by it
    JAMVIB_PETSC(EPSGetTolerances(eps, &tol, &max_it));
    s.tolerance = std::max(s.tolerance, double(tol));
    std::vector<Pair> pairs;
    for (PetscInt i = 0; i < nconv; ++i) {
        PetscScalar k = 0;
        JAMVIB_PETSC(EPSGetEigenvalue(eps, i, &k, nullptr));
        if (keep(double(k))) pairs.push_back({double(k), i});
    }
    std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.k < b.k; });
    if (pairs.size() > max_pairs) pairs.resize(max_pairs);
    petsc::VecHandle v, r;
    JAMVIB_PETSC(MatCreateVecs(H.matrix.get(), v.out(), r.out()));
    for (const Pair& p : pairs) {
        PetscScalar k = 0;
        JAMVIB_PETSC(EPSGetEigenpair(eps, p.index, &k, nullptr, v.get(), nullptr));
        record_pair(H, request, comm, v.get(), r.get(), double(k), s);
    }
}

/// Eigenpairs of K from the block route: k ascending, and for each the column of the
/// solver's vectors (kept in place: the vectors are the largest allocation of a solve).
struct BlockPairs {
    std::vector<double> k;
    std::vector<Eigen::Index> column;
    detail::BlockKrylovSchurResult result;
};

/// The block size for \p want pairs: the request's, or with SolverTuning::automatic_block
/// 8, and 16 from 500 pairs on (SolverTuning::block).
std::size_t block_size(const SpectrumRequest& request, std::size_t want);

/// Options of the block route for \p want pairs (block size from the request).
detail::BlockKrylovSchurOptions block_options(const SpectrumRequest& request, std::size_t want, double tol);

/// Whether the block route serves \p want pairs: block > 0, K whole on this one rank, and
/// the basis at most half the space.
bool block_route(const SpectrumRequest& request, MPI_Comm comm, std::size_t rows, std::size_t deflated,
                 std::size_t want);

/// Whether a block basis for \p want pairs fits \p rows (global) rows with \p deflated
/// vectors deflated, at most half the space, and the block size is not 0 (SLEPc's route asked).
bool block_basis_fits(const SpectrumRequest& request, std::size_t rows, std::size_t deflated, std::size_t want);

/// This rank's \p rows entries of the deflation vectors as the columns of a matrix.
Eigen::MatrixXd deflation_matrix(const std::vector<Vec>& deflation, std::size_t rows);

/// The \p want eigenpairs of K nearest σ by block Krylov–Schur on \p op = (K − σI)⁻¹.
BlockPairs block_pairs(detail::BlockOperator& op, const Eigen::MatrixXd& deflation, double sigma,
                       const detail::BlockKrylovSchurOptions& o);

/// Records the block pairs accepted by \p keep (ascending).
template <typename Keep>
void record_block_pairs(const BlockPairs& pairs, const DistributedHessian& H, const SpectrumRequest& request,
                        MPI_Comm comm, Spectrum& s, Keep keep) {
    petsc::VecHandle v, r;
    JAMVIB_PETSC(MatCreateVecs(H.matrix.get(), v.out(), r.out()));
    for (std::size_t c = 0; c < pairs.k.size(); ++c) {
        if (!keep(pairs.k[c])) continue;
        PetscScalar* a = nullptr;
        JAMVIB_PETSC(VecGetArray(v.get(), &a));
        const Eigen::MatrixXd& vectors = pairs.result.vectors;
        std::copy_n(vectors.col(pairs.column[c]).data(), vectors.rows(), a);
        JAMVIB_PETSC(VecRestoreArray(v.get(), &a));
        record_pair(H, request, comm, v.get(), r.get(), pairs.k[c], s);
    }
}

/// A slice [a, b) of the k axis with the inertia counts ν(a), ν(b) (eigenvalues below).
struct Slice {
    double a, b;
    std::int64_t below_a, below_b;
    [[nodiscard]] std::int64_t count() const { return below_b - below_a; }
};

/// Solves one slice by shift-invert at its centre (the lowest slice, from −∞, at
/// \p lowest_shift), translations deflated, checked against its inertia count; \p op is this
/// rank's shift-invert operator from an earlier slice (null at first), refactored at this
/// slice's centre. Appends the pairs to \p s (route_slicing.cpp).
void solve_slice(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, const Slice& sl,
                 double tol, std::size_t nontrivial, const std::vector<Vec>& deflation, Spectrum& s,
                 std::unique_ptr<detail::ShiftInverse>& op, double lowest_shift);

// --- the routes ---------------------------------------------------------------------------

/// route_one_factor.cpp: the lowest \p want modes by SLEPc's Krylov–Schur on one factor of
/// K − σI on p.comm (one rank, or MUMPS distributed over all ranks).
void lowest_on_one_factor(Problem& p, std::size_t want);

/// route_row_split.cpp: the lowest \p want modes by block Krylov–Schur on the team, each rank
/// holding K and its CHOLMOD factor, the basis split by rows.
void lowest_by_row_split(Problem& p, std::size_t want);

/// route_row_split.cpp: the lowest \p want modes by block Krylov–Schur on one MUMPS factor of
/// K − σI distributed over p.comm, the basis by K's own rows (Layout::distributed).
void lowest_by_distributed_block(Problem& p, std::size_t want);

/// route_rank_slices.cpp: the lowest \p want modes as one inertia-bounded slice per team rank.
void lowest_by_rank_slices(Problem& p, std::size_t want);

/// route_slicing.cpp: every mode in [k_lo, k_hi) by slicing on the team, with s.n_negative and
/// s.n_zero_unexpected already counted by \p counter (which this releases).
void slice_range(Problem& p, InertiaCounter& counter, double k_lo, double k_hi);

/// route_slicing.cpp: the lower end of an interval from the zero threshold moved halfway to the
/// first non-zero mode (found by shift-invert, translations deflated), so that no zero mode is
/// in a slice; the unexpected zero modes that run finds are recorded into p.s.
double start_above_zero_modes(Problem& p);

/// route_slepc_slicing.cpp: whether the options ask for SLEPc's own slicing (-eps_all or a
/// -eps_krylovschur_* slicing option); an input error for -eps_interval (the interval is the
/// request's) and for a lowest-K request.
bool slepc_slicing_asked(const SpectrumRequest& request);

/// route_slepc_slicing.cpp: every mode in [k_lo, k_hi) by SLEPc's EPS_ALL slicing, the
/// translations kept out by the interval's lower end (no deflation space), the pairs checked
/// against the inertia count of the interval by \p counter (released here).
void slice_by_slepc(Problem& p, InertiaCounter& counter, double k_lo, double k_hi);

/// route_slicing.cpp: the lowest \p want modes by slicing [0, k_top) and true; false (nothing
/// done) where K has soft modes (negative or unexpected zero ones).
bool lowest_by_slices(Problem& p, std::size_t want);

/// route_range.cpp: the interval [k_lo, k_hi) in k = ω² of a range (or all) request, and the
/// modes below the zero threshold counted by two inertias into p.s.
struct RangeCounts {
    double k_lo = 0, k_hi = 0;
    std::int64_t below_zero = 0;  ///< ν(zero threshold): negative, zero and translation modes
    /// A range from ω = 0 without soft modes: ν(k_hi) − ν(0), the lowest modes it holds; else 0.
    std::size_t lowest = 0;
};
RangeCounts count_range(Problem& p, InertiaCounter& counter);

/// route_range.cpp: a range from ω = 0 holding the lowest \p want modes, solved as the lowest
/// K by the row-split route (checked: every pair below k_hi).
void range_as_lowest(Problem& p, std::size_t want, double k_hi);

/// certify.cpp: certifies the lowest \p want pairs in p.s (s.certified, inertia_below,
/// inertia_shift). \p bounded: the route already matched inertia counts (slices), nothing
/// to do; with request.certify, one inertia count ν(σ) at σ just above the K-th eigenvalue;
/// if it counts more modes, \p solve (the route, for a given count; true if bounded) is run
/// again for all of them and the lowest \p want kept. A count below K, or modes still
/// missing after three attempts, is a numerical error.
void certify_lowest(Problem& p, std::size_t want, bool bounded, const std::function<bool(std::size_t)>& solve);

/// Checks every residual of p.s against detail::residual_bound (sets s.residual_bound and
/// s.tolerance); a pair above it is a numerical error naming the mode.
void enforce_residuals(Problem& p);

}  // namespace jamvib::route
