// SLEPc eigensolvers for the dynamical matrix: Krylov–Schur with shift-and-invert (lowest K)
// and Krylov–Schur spectrum slicing (every mode in an interval); MUMPS for the inertia counts
// and distributed factors.
// The EPS is owned here; the two methods differ only in how it is configured (the deal.II
// slepc_solver.h split). Where one rank holds K whole, each shift-and-invert solve runs the
// block Krylov–Schur of block_krylov_schur.hpp on a ShiftInverse instead (block_route: CHOLMOD
// LLᵀ, or for interior slices the supernodal LDLᵀ of signed_supernodal.hpp); on a
// team of ranks that each hold K, the lowest K runs it once with the basis split by rows
// (lowest_by_row_split).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <numeric>
#include <optional>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "hessian/hessian_petsc.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "linalg/petsc_handles.hpp"
#include "linalg/shift_inverse.hpp"

namespace jamvib {

namespace {

using detail::DistributedHessian;

/// Shift-and-invert with a Cholesky factorization (KSP preonly: the factor is exact), by
/// \p solver (MATSOLVERMUMPS or MATSOLVERCHOLMOD).
void configure_sinvert(EPS eps, MatSolverType solver = MATSOLVERMUMPS) {
    ST st = nullptr;
    KSP ksp = nullptr;
    PC pc = nullptr;
    JAMVIB_PETSC(EPSGetST(eps, &st));
    JAMVIB_PETSC(STSetType(st, STSINVERT));
    JAMVIB_PETSC(STGetKSP(st, &ksp));
    JAMVIB_PETSC(KSPSetType(ksp, KSPPREONLY));
    JAMVIB_PETSC(KSPGetPC(ksp, &pc));
    JAMVIB_PETSC(PCSetType(pc, PCCHOLESKY));
    JAMVIB_PETSC(PCFactorSetMatSolverType(pc, solver));
}

bool factor_failed(EPS eps) {
    ST st = nullptr;
    KSP ksp = nullptr;
    PC pc = nullptr;
    JAMVIB_PETSC(EPSGetST(eps, &st));
    JAMVIB_PETSC(STGetKSP(st, &ksp));
    JAMVIB_PETSC(KSPGetPC(ksp, &pc));
    PCFailedReason reason = PC_NOERROR;
    JAMVIB_PETSC(PCGetFailedReason(pc, &reason));
    return reason != PC_NOERROR;
}

/// A Krylov–Schur shift-and-invert EPS on \p A for the \p want eigenvalues nearest \p target,
/// set up (K − σI factored), \p deflation kept out of the Krylov basis. When K − σI is
/// known positive definite (\p positive_definite: σ below 0 and K a minimum) and the
/// communicator has one rank, CHOLMOD's supernodal Cholesky factors it: its solves took 39 ms
/// against MUMPS's 82 ms on the same N = 1e5 matrix (12.7 M factor entries, 69 solves each),
/// and shift-invert time is mostly solves. If CHOLMOD fails (K not positive definite after
/// all), MUMPS's LDLᵀ is used. Otherwise MUMPS, which also runs distributed.
petsc::EpsHandle setup_sinvert(Mat A, MPI_Comm comm, const char* prefix, double target, std::size_t want, double tol,
                               const std::vector<Vec>& deflation, bool positive_definite, bool from_options) {
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    const bool try_cholmod = positive_definite && ranks == 1;
    for (const bool cholmod : {true, false}) {
        if (cholmod && !try_cholmod) continue;
        petsc::EpsHandle eps;
        JAMVIB_PETSC(EPSCreate(comm, eps.out()));
        if (prefix) JAMVIB_PETSC(EPSSetOptionsPrefix(eps.get(), prefix));
        JAMVIB_PETSC(EPSSetOperators(eps.get(), A, nullptr));
        JAMVIB_PETSC(EPSSetProblemType(eps.get(), EPS_HEP));
        JAMVIB_PETSC(EPSSetType(eps.get(), EPSKRYLOVSCHUR));
        configure_sinvert(eps.get(), cholmod ? MATSOLVERCHOLMOD : MATSOLVERMUMPS);
        JAMVIB_PETSC(EPSSetTarget(eps.get(), target));
        JAMVIB_PETSC(EPSSetWhichEigenpairs(eps.get(), EPS_TARGET_MAGNITUDE));
        JAMVIB_PETSC(EPSSetDimensions(eps.get(), PetscInt(want), PETSC_DEFAULT, PETSC_DEFAULT));
        JAMVIB_PETSC(EPSSetTolerances(eps.get(), tol, 1000));
        if (!deflation.empty()) {
            std::vector<Vec> d = deflation;
            JAMVIB_PETSC(EPSSetDeflationSpace(eps.get(), PetscInt(d.size()), d.data()));
        }
        if (from_options) JAMVIB_PETSC(EPSSetFromOptions(eps.get()));
        if (!cholmod) {
            JAMVIB_PETSC(EPSSetUp(eps.get()));
            return eps;
        }
        try {
            JAMVIB_PETSC(EPSSetUp(eps.get()));
            if (!factor_failed(eps.get())) return eps;
        } catch (const Error&) {
            // CHOLMOD reports a matrix that is not positive definite as an error: use MUMPS.
        }
    }
    return {};  // not reached: the MUMPS pass returns or throws
}

/// Lanczos tolerance for k_max. k_max sets the zero threshold (1e-10 k_max) and scales the
/// residuals, so a few digits do; Lanczos converges slowly at the dense top of the spectrum
/// (N = 1e5: tolerance 1e-8 2.7–3.1 s, 1e-5 2.5 s with k_max 6.8e-11 below the 1e-8 value,
/// 1e-4 1.5 s and 3.3e-6 below; N = 1e6 on 2 ranks, team route: 1e-5 25.7 s). Ritz values
/// approach k_max from below, so the estimate errs on the side of stricter residual ratios
/// and a lower zero threshold.
constexpr double kmax_tolerance = 1e-4;

/// Largest eigenvalue of K by Lanczos (matrix-vector products only; own option prefix so
/// that -eps_* options meant for the main solve do not apply).
double largest_eigenvalue(Mat A, MPI_Comm comm) {
    petsc::EpsHandle eps;
    JAMVIB_PETSC(EPSCreate(comm, eps.out()));
    JAMVIB_PETSC(EPSSetOptionsPrefix(eps.get(), "jamvib_kmax_"));
    JAMVIB_PETSC(EPSSetOperators(eps.get(), A, nullptr));
    JAMVIB_PETSC(EPSSetProblemType(eps.get(), EPS_HEP));
    JAMVIB_PETSC(EPSSetType(eps.get(), EPSKRYLOVSCHUR));
    JAMVIB_PETSC(EPSSetWhichEigenpairs(eps.get(), EPS_LARGEST_REAL));
    JAMVIB_PETSC(EPSSetDimensions(eps.get(), 1, PETSC_DEFAULT, PETSC_DEFAULT));
    JAMVIB_PETSC(EPSSetTolerances(eps.get(), kmax_tolerance, 2000));
    JAMVIB_PETSC(EPSSolve(eps.get()));
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps.get(), &nconv));
    if (nconv < 1) numerical_error("modes: Lanczos for the largest eigenvalue of K did not converge");
    PetscScalar k = 0;
    JAMVIB_PETSC(EPSGetEigenvalue(eps.get(), 0, &k, nullptr));
    return double(k);
}

/// K (sequential, every row on this rank) applied to blocks of vectors, for the row-split routes.
class MatrixOperator final : public detail::BlockOperator {
public:
    explicit MatrixOperator(Mat A) : A_(A) {
        PetscInt rows = 0, cols = 0;
        JAMVIB_PETSC(MatGetSize(A, &rows, &cols));
        rows_ = std::size_t(rows);
        JAMVIB_PETSC(MatCreateVecs(A, x_.out(), y_.out()));
    }
    [[nodiscard]] std::size_t rows() const override { return rows_; }
    void apply(const double* x, double* y, std::size_t cols) override {
        for (std::size_t c = 0; c < cols; ++c) {
            JAMVIB_PETSC(VecPlaceArray(x_.get(), const_cast<double*>(x) + c * rows_));
            JAMVIB_PETSC(VecPlaceArray(y_.get(), y + c * rows_));
            JAMVIB_PETSC(MatMult(A_, x_.get(), y_.get()));
            JAMVIB_PETSC(VecResetArray(x_.get()));
            JAMVIB_PETSC(VecResetArray(y_.get()));
        }
    }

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

/// Runs shift-and-invert Krylov–Schur for the \p want modes nearest a target just below 0,
/// with \p deflation (the translations) kept out of the Krylov basis, into \p eps.
/// Target just below 0: K − σI is positive definite even with the translations, and the
/// lowest modes are the largest eigenvalues 1/(k − σ) of the inverted operator. Backward
/// stability of the factorization makes the eigenvalue error ~ε‖K‖ whatever σ is.
void run_shift_invert(petsc::EpsHandle& eps, Mat A, MPI_Comm comm, const char* prefix, double bound, std::size_t want,
                      double tol, const std::vector<Vec>& deflation, bool from_options) {
    eps = setup_sinvert(A, comm, prefix, -1e-9 * bound, want, tol, deflation, true, from_options);
    JAMVIB_PETSC(EPSSolve(eps.get()));
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps.get(), &nconv));
    if (std::size_t(nconv) < want)
        numerical_error("modes: SLEPc shift-invert converged " + std::to_string(nconv) + " of " + std::to_string(want) +
                        " requested modes (try -eps_ncv or -eps_max_it)");
}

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

struct Pair {
    double k;
    PetscInt index;
};

/// ω = √k, negative for a negative k (an unstable mode keeps its sign).
double signed_frequency(double k) { return k >= 0 ? std::sqrt(k) : -std::sqrt(-k); }

/// Participation ratio (Σ_i e_i²)² / (N Σ_i e_i⁴) of a mode from its per-disk sums of
/// e_i² = |u_i|² and e_i⁴ over N disks (rattlers count, with e_i = 0); scale invariant.
double participation_ratio(double sum_e2, double sum_e4, std::size_t n) {
    return sum_e4 > 0 ? sum_e2 * sum_e2 / (double(n) * sum_e4) : 0.0;
}

/// Adds Σ e² and Σ e⁴ (e² = |u_b|² per disk block) of the \p blocks disk blocks at \p a
/// (x, y interleaved) to sums[0] and sums[1].
void add_block_sums(const double* a, std::int64_t blocks, double sums[2]) {
    for (std::int64_t b = 0; b < blocks; ++b) {
        const double e2 = a[2 * b] * a[2 * b] + a[2 * b + 1] * a[2 * b + 1];
        sums[0] += e2;
        sums[1] += e2 * e2;
    }
}

/// Writes this rank's blocks at \p a (its local_blocks() of the layout), times \p scale,
/// into the full-layout vector \p full ([2N], disk-indexed; rattlers untouched).
void scatter_to_disks(const detail::DofLayout& L, const double* a, double scale, std::vector<double>& full) {
    for (std::int64_t b = 0; b < L.local_blocks(); ++b) {
        const std::uint32_t disk = L.disk_of_block[std::size_t(L.first_block + b)];
        full[2 * disk] = scale * a[2 * b];
        full[2 * disk + 1] = scale * a[2 * b + 1];
    }
}

/// Appends one eigenpair to \p s: \p v (normalized here) with eigenvalue \p k, its residual
/// ‖Kv − kv‖ (r is workspace), participation and (optionally) the full-layout vector.
void record_pair(const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, Vec v, Vec r, double k,
                 Spectrum& s) {
    Mat A = H.matrix.get();
    const detail::DofLayout& L = H.layout;
    const std::size_t n = L.n;
    JAMVIB_PETSC(VecNormalize(v, nullptr));
    JAMVIB_PETSC(MatMult(A, v, r));
    JAMVIB_PETSC(VecAXPY(r, -k, v));
    PetscReal res = 0;
    JAMVIB_PETSC(VecNorm(r, NORM_2, &res));
    const PetscScalar* a = nullptr;
    JAMVIB_PETSC(VecGetArrayRead(v, &a));
    double sums[2] = {0.0, 0.0};
    add_block_sums(a, L.local_blocks(), sums);
    std::vector<double> full;
    if (request.vectors) {
        full.assign(2 * n, 0.0);
        scatter_to_disks(L, a, 1.0, full);
    }
    JAMVIB_PETSC(VecRestoreArrayRead(v, &a));
    MPI_Allreduce(MPI_IN_PLACE, sums, 2, MPI_DOUBLE, MPI_SUM, comm);
    if (request.vectors) {
        // Entries are disjoint between ranks, so a sum assembles the vector everywhere.
        MPI_Allreduce(MPI_IN_PLACE, full.data(), int(full.size()), MPI_DOUBLE, MPI_SUM, comm);
        s.eigenvectors.insert(s.eigenvectors.end(), full.begin(), full.end());
    }
    s.eigenvalues.push_back(k);
    s.frequencies.push_back(signed_frequency(k));
    s.residuals.push_back(double(res));
    s.participation.push_back(participation_ratio(sums[0], sums[1], n));
}

/// Reads the converged pairs of \p eps and records those accepted by \p keep, ascending,
/// at most \p max_pairs.
template <typename Keep>
void collect(EPS eps, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, Spectrum& s,
             Keep keep, std::size_t max_pairs) {
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps, &nconv));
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
/// solver's vectors (kept in place: at N = 1e6 one copy of 60 vectors is 1 GB).
struct BlockPairs {
    std::vector<double> k;
    std::vector<Eigen::Index> column;
    detail::BlockKrylovSchurResult result;
};

/// The block size for \p want pairs: the request's, or with SpectrumRequest::automatic_block
/// 8, and 16 from 500 pairs on (the measurements at SpectrumRequest::block).
std::size_t block_size(const SpectrumRequest& request, std::size_t want) {
    if (request.block != SpectrumRequest::automatic_block) return request.block;
    return want >= 500 ? 16 : 8;
}

/// Options of the block route for \p want pairs (block size from the request).
detail::BlockKrylovSchurOptions block_options(const SpectrumRequest& request, std::size_t want, double tol) {
    detail::BlockKrylovSchurOptions o;
    o.want = want;
    o.block = block_size(request, want);
    o.tolerance = tol;
    return o;
}

/// Whether the block route serves \p want pairs: block > 0, K whole on this one rank, and
/// the basis at most half the space (smaller problems are SLEPc's, where single vectors
/// cost little and a block basis would nearly exhaust the space).
bool block_route(const SpectrumRequest& request, MPI_Comm comm, std::size_t rows, std::size_t deflated,
                 std::size_t want) {
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    if (request.block == 0 || ranks != 1 || want == 0) return false;
    const auto o = block_options(request, want, 1e-12);
    return 2 * (detail::block_krylov_schur_basis(o) + o.block + deflated) <= rows;
}

/// The deflation vectors (one rank: every entry local) as the columns of a matrix.
Eigen::MatrixXd deflation_matrix(const std::vector<Vec>& deflation, std::size_t rows) {
    Eigen::MatrixXd d(Eigen::Index(rows), Eigen::Index(deflation.size()));
    for (std::size_t c = 0; c < deflation.size(); ++c) {
        const PetscScalar* a = nullptr;
        JAMVIB_PETSC(VecGetArrayRead(deflation[c], &a));
        std::copy_n(a, rows, d.col(Eigen::Index(c)).data());
        JAMVIB_PETSC(VecRestoreArrayRead(deflation[c], &a));
    }
    return d;
}

/// The \p want eigenpairs of K nearest σ by block Krylov–Schur on \p op = (K − σI)⁻¹.
BlockPairs block_pairs(detail::BlockOperator& op, const Eigen::MatrixXd& deflation, double sigma,
                       const detail::BlockKrylovSchurOptions& o) {
    BlockPairs out;
    out.result = detail::block_krylov_schur(op, deflation, o);
    const Eigen::VectorXd& theta = out.result.values;
    out.column.resize(std::size_t(theta.size()));
    std::iota(out.column.begin(), out.column.end(), Eigen::Index(0));
    std::stable_sort(out.column.begin(), out.column.end(),
                     [&](Eigen::Index x, Eigen::Index y) { return sigma + 1.0 / theta[x] < sigma + 1.0 / theta[y]; });
    for (const Eigen::Index c : out.column) out.k.push_back(sigma + 1.0 / theta[c]);
    return out;
}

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

/// The ranks that share the independent work of spectrum slicing (inertia counts and
/// slices), each with its own sequential copy of K: MPI_COMM_WORLD when the request is
/// distributed, MPI_COMM_SELF otherwise (a team of one).
struct Team {
    MPI_Comm comm = MPI_COMM_SELF;
    int rank = 0, size = 1;
};

/// Collective over the team: if any rank caught an error (\p failure non-empty), every rank
/// throws, with the message of the lowest failing rank, so that no rank waits forever.
void agree_on_failure(const std::string& failure, const Team& team) {
    if (team.size == 1) {
        if (!failure.empty()) throw Error(ErrorKind::numerical, failure);
        return;
    }
    int first = failure.empty() ? team.size : team.rank;
    MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, team.comm);
    if (first == team.size) return;
    int length = first == team.rank ? int(failure.size()) : 0;
    MPI_Bcast(&length, 1, MPI_INT, first, team.comm);
    std::string message = first == team.rank ? failure : std::string(std::size_t(length), ' ');
    MPI_Bcast(message.data(), length, MPI_CHAR, first, team.comm);
    throw Error(ErrorKind::numerical, first == team.rank ? message : message + " (on rank " + std::to_string(first) + ")");
}

/// k_max on a team whose ranks each hold K: block Lanczos on K with the basis split by rows
/// and each block's products split by columns (one column per rank), to the tolerance of
/// largest_eigenvalue; one rank: largest_eigenvalue. (Before: every rank ran the same
/// single-vector Lanczos and rank 0's value was broadcast.)
double team_largest_eigenvalue(Mat A, MPI_Comm comm, const Team& team) {
    if (team.size == 1) return largest_eigenvalue(A, comm);
    MatrixOperator whole(A);
    detail::RowSplitOperator op(whole, team.comm);
    detail::BlockKrylovSchurOptions o;
    o.want = 1;
    o.block = std::size_t(team.size);
    o.tolerance = kmax_tolerance;
    o.comm = team.comm;
    const auto r = detail::block_krylov_schur(op, Eigen::MatrixXd(Eigen::Index(op.rows()), 0), o);
    return r.values[0];
}

/// ν(σ) for every σ of \p sigmas, the counts spread over the team's ranks (round robin).
std::vector<std::int64_t> counts_below(InertiaCounter& count_below, const std::vector<double>& sigmas,
                                       const Team& team) {
    std::vector<std::int64_t> out(sigmas.size(), 0);
    std::string failure;
    try {
        for (std::size_t i = 0; i < sigmas.size(); ++i)
            if (int(i % std::size_t(team.size)) == team.rank) out[i] = count_below(sigmas[i]);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    agree_on_failure(failure, team);
    if (team.size > 1) MPI_Allreduce(MPI_IN_PLACE, out.data(), int(out.size()), MPI_INT64_T, MPI_SUM, team.comm);
    return out;
}

/// A slice [a, b) of the k axis with the inertia counts ν(a), ν(b) (eigenvalues below).
struct Slice {
    double a, b;
    std::int64_t below_a, below_b;
    [[nodiscard]] std::int64_t count() const { return below_b - below_a; }
};

/// Cuts [k_lo, k_hi) into slices of at most \p block modes by MUMPS inertias. First cut:
/// uniform in k with as many slices as ν(k_hi) − ν(k_lo) needs (in 2D the low-frequency mode
/// count grows ~linearly in k = ω², so the slices come out nearly even); then every slice
/// that still holds more than \p block modes is halved, all halvings of a round counted at
/// once over the team.
std::vector<Slice> make_slices(InertiaCounter& count, double k_lo, double k_hi, std::size_t block, const Team& team) {
    const auto ends = counts_below(count, {k_lo, k_hi}, team);
    const std::int64_t total = ends[1] - ends[0];
    if (total <= 0) return {};
    // Aim at 3/4 of the block so that an uneven density rarely forces a halving round.
    const std::size_t pieces = std::max<std::size_t>(1, (4 * std::size_t(total) + 3 * block - 1) / (3 * block));
    std::vector<double> cuts;
    for (std::size_t j = 1; j < pieces; ++j) cuts.push_back(k_lo + (k_hi - k_lo) * double(j) / double(pieces));
    const auto inner = counts_below(count, cuts, team);
    std::vector<Slice> todo, done;
    for (std::size_t j = 0; j < pieces; ++j) {
        const double a = j == 0 ? k_lo : cuts[j - 1], b = j + 1 == pieces ? k_hi : cuts[j];
        const std::int64_t na = j == 0 ? ends[0] : inner[j - 1], nb = j + 1 == pieces ? ends[1] : inner[j];
        todo.push_back({a, b, na, nb});
    }
    while (!todo.empty()) {
        std::vector<Slice> split;
        for (const Slice& sl : todo) {
            if (sl.count() <= 0) continue;
            if (std::size_t(sl.count()) <= block || sl.b - sl.a < 1e-12 * sl.b) done.push_back(sl);
            else split.push_back(sl);
        }
        todo.clear();
        if (split.empty()) break;
        std::vector<double> mids;
        for (const Slice& sl : split) mids.push_back(0.5 * (sl.a + sl.b));
        const auto below_mid = counts_below(count, mids, team);
        for (std::size_t j = 0; j < split.size(); ++j) {
            todo.push_back({split[j].a, mids[j], split[j].below_a, below_mid[j]});
            todo.push_back({mids[j], split[j].b, below_mid[j], split[j].below_b});
        }
    }
    std::sort(done.begin(), done.end(), [](const Slice& x, const Slice& y) { return x.a < y.a; });
    return done;
}

/// Which team rank solves each slice: largest first onto the least loaded rank (the cost of a
/// slice grows with its mode count), deterministic so every rank computes the same table.
std::vector<int> assign_slices(const std::vector<Slice>& slices, int ranks) {
    std::vector<std::size_t> order(slices.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return slices[x].count() > slices[y].count(); });
    std::vector<std::int64_t> load(std::size_t(ranks), 0);
    std::vector<int> owner(slices.size(), 0);
    for (std::size_t j : order) {
        const auto r = std::size_t(std::min_element(load.begin(), load.end()) - load.begin());
        owner[j] = int(r);
        load[r] += slices[j].count() + 8;  // + a factorization's worth of fixed cost
    }
    return owner;
}

/// Solves one slice by shift-invert at its centre, translations deflated: the count =
/// ν(b) − ν(a) modes of [a, b) are exactly the `count` eigenvalues nearest the centre, so
/// `count` plus a margin is asked for (more if some are missed), and the slice must return
/// exactly its inertia count. Block Krylov–Schur on this rank's factor where block_route
/// allows (the factor then serves every attempt), SLEPc's Krylov–Schur otherwise. \p op is
/// this rank's shift-invert operator from an earlier slice (null at first): it is refactored
/// at this slice's centre, keeping its symbolic analysis (1.2 s of a 2.6 s factorization at
/// N = 1e5). Appends the pairs to \p s.
void solve_slice(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm,
                 const Slice& sl, double tol, std::size_t nontrivial, const std::vector<Vec>& deflation, Spectrum& s,
                 std::unique_ptr<detail::ShiftInverse>& op) {
    const auto count = std::size_t(sl.count());
    // The lowest slice (a = −∞, from 0 up) is solved at a target just below 0, where K − σI
    // is positive definite even with the translations (which are deflated).
    const bool lowest = std::isinf(sl.a);
    const double centre = lowest ? -1e-9 * H.gershgorin_bound : 0.5 * (sl.a + sl.b);
    const auto inside_slice = [&](double k) { return k >= sl.a && k < sl.b; };
    // A margin of neighbours in the basis (only the slice's own modes must converge): count/8
    // took 117.3 s for the 943 lowest modes at N = 1e5 on 2 ranks, count/4 121.0 s.
    std::size_t want = count + std::max<std::size_t>(4, count / 8);
    bool factored = false;
    Eigen::MatrixXd deflation_columns;
    for (int attempt = 0;; ++attempt) {
        const std::size_t ask = std::min(want, nontrivial);
        const bool block = block_route(request, comm, s.n_dof, deflation.size(), ask);
        petsc::EpsHandle slice;
        BlockPairs pairs;
        std::vector<double> found;
        if (block) {
            if (!factored) {
                if (op) op->shift_to(centre, lowest);
                else op = std::make_unique<detail::ShiftInverse>(A, centre, lowest);
                deflation_columns = deflation_matrix(deflation, s.n_dof);
                factored = true;
            }
            // Only the slice's own modes must converge; the extra ones asked for are its
            // neighbours' and serve as a margin in the basis.
            detail::BlockKrylovSchurOptions o = block_options(request, ask, tol);
            o.converge = std::min(count, ask);
            pairs = block_pairs(*op, deflation_columns, centre, o);
            found = pairs.k;
        } else {
            slice = setup_sinvert(A, comm, nullptr, centre, ask, tol, deflation, lowest, true);
            JAMVIB_PETSC(EPSSolve(slice.get()));
            PetscInt nconv = 0;
            JAMVIB_PETSC(EPSGetConverged(slice.get(), &nconv));
            for (PetscInt i = 0; i < nconv; ++i) {
                PetscScalar k = 0;
                JAMVIB_PETSC(EPSGetEigenvalue(slice.get(), i, &k, nullptr));
                found.push_back(double(k));
            }
        }
        std::size_t inside = 0, at_edge = 0;
        for (const double k : found) {
            inside += inside_slice(k) ? 1 : 0;
            // A mode within rounding of a slice end may be counted on either side by the
            // inertia; [a, b) membership decides, so no mode is lost or returned twice
            // between neighbouring slices.
            const double edge = 1e-10 * s.k_max;
            at_edge += (std::abs(k - sl.a) < edge || std::abs(k - sl.b) < edge) ? 1 : 0;
        }
        const auto diff = inside > count ? inside - count : count - inside;
        if (diff <= at_edge && (inside >= count || attempt > 0)) {
            if (block) record_block_pairs(pairs, H, request, comm, s, inside_slice);
            else collect(slice.get(), H, request, comm, s, inside_slice, inside);
            return;
        }
        if (inside > count || attempt >= 4 || want >= nontrivial)
            numerical_error("modes: slice [" + format_number(sl.a) + ", " + format_number(sl.b) + ") holds " +
                            std::to_string(count) + " modes by inertia, shift-invert found " + std::to_string(inside));
        want *= 2;
    }
}

void merge_over_team(Spectrum& s, const Team& team, bool vectors);

/// Returns the heap's freed memory to the system: glibc keeps freed blocks resident, and
/// what the assembly, k_max's Lanczos and the factorization (CHOLMOD's analysis, the shifted
/// triangle's triplets) had freed was 0.55 GB of a rank's 2.55 GB before the Krylov basis at
/// N = 1e6, the basis then coming on top of it.
void release_free_heap() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

/// The lowest \p want modes on a team of P ≥ 1 ranks that each hold K (the block route's
/// size condition met; on one rank the split is the whole and every exchange a copy): each
/// rank factors K − σI at σ just below 0 (CHOLMOD, as on one rank), the
/// block Krylov–Schur basis is split by rows over the team, and each block's solves by
/// columns (detail::RowSplitOperator). The Krylov process is the one-rank one (the same
/// applications, the same eigenpairs to rounding), its Gram–Schmidt and solves shared; no
/// inertia counts and no indefinite factorization are needed. N = 1e5, lowest 100, 2 ranks:
/// 21.9 s against 30.7 s by rank slices (lowest_by_team, whose interior slice's MUMPS LDLᵀ
/// solves cost 2× CHOLMOD's). Residuals and participation are then summed from each rank's
/// rows, so no vector is gathered unless the vectors are wanted.
void lowest_by_row_split(Mat A, const DistributedHessian& H, const SpectrumRequest& request, const Team& team,
                         std::size_t want, double tol, const std::vector<Vec>& deflation, Spectrum& s,
                         StageClock& clock) {
    const double sigma = -1e-9 * H.gershgorin_bound;
    std::string failure;
    std::optional<detail::ShiftInverse> whole;
    try {
        whole.emplace(A, sigma, true);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    agree_on_failure(failure, team);
    release_free_heap();
    clock.mark("factor");
    detail::RowSplitOperator op(*whole, team.comm, 2);
    const Eigen::MatrixXd d =
        deflation_matrix(deflation, s.n_dof).middleRows(Eigen::Index(op.first_row()), Eigen::Index(op.rows()));
    auto options = block_options(request, want, tol);
    options.comm = team.comm;
    const BlockPairs pairs = block_pairs(op, d, sigma, options);
    // The factor (1.3 GB a rank at N = 1e6) and the solves' buffers are done with; the
    // residual products below would otherwise add to them (op is not used again).
    whole.reset();
    release_free_heap();
    clock.mark("solve");
    // Residuals ‖Kv − kv‖ and participation from each rank's rows (K applied through the same
    // split, whose disks are never cut: granule 2), summed over the team; no vector is
    // gathered unless the vectors are wanted.
    MatrixOperator K(A);
    detail::RowSplitOperator product(K, team.comm, 2);
    const Eigen::MatrixXd& V = pairs.result.vectors;
    const auto local = Eigen::Index(op.rows()), count = Eigen::Index(pairs.k.size());
    const auto block = Eigen::Index(std::max<std::size_t>(options.block, 1));
    std::vector<double> sums(4 * std::size_t(count), 0.0);  // ‖v‖², ‖Kv − kv‖², Σ e², Σ e⁴
    for (Eigen::Index c0 = 0; c0 < count; c0 += block) {
        const Eigen::Index cols = std::min(block, count - c0);
        Eigen::MatrixXd X(local, cols), KX(local, cols);
        for (Eigen::Index j = 0; j < cols; ++j) X.col(j) = V.col(pairs.column[std::size_t(c0 + j)]);
        product.apply(X.data(), KX.data(), std::size_t(cols));
        for (Eigen::Index j = 0; j < cols; ++j) {
            double* out = sums.data() + 4 * (c0 + j);
            out[0] = X.col(j).squaredNorm();
            out[1] = (KX.col(j) - pairs.k[std::size_t(c0 + j)] * X.col(j)).squaredNorm();
            add_block_sums(X.col(j).data(), local / 2, out + 2);
        }
    }
    MPI_Allreduce(MPI_IN_PLACE, sums.data(), int(sums.size()), MPI_DOUBLE, MPI_SUM, team.comm);
    const auto P = std::size_t(team.size);
    std::vector<int> counts(P), displs(P);  // the split's rows per rank, for gathering vectors
    const int mine = int(local), first = int(op.first_row());
    MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, team.comm);
    MPI_Allgather(&first, 1, MPI_INT, displs.data(), 1, MPI_INT, team.comm);
    const detail::DofLayout& L = H.layout;
    std::vector<double> rows(request.vectors ? s.n_dof : 0);
    for (Eigen::Index i = 0; i < count; ++i) {
        const double* v = sums.data() + 4 * i;
        const double k = pairs.k[std::size_t(i)], norm2 = v[0];
        s.eigenvalues.push_back(k);
        s.frequencies.push_back(signed_frequency(k));
        s.residuals.push_back(std::sqrt(v[1] / norm2));
        s.participation.push_back(participation_ratio(v[2], v[3], L.n));
        if (!request.vectors) continue;
        MPI_Allgatherv(V.col(pairs.column[std::size_t(i)]).data(), int(local), MPI_DOUBLE, rows.data(), counts.data(),
                       displs.data(), MPI_DOUBLE, team.comm);
        std::vector<double> full(2 * L.n, 0.0);
        scatter_to_disks(L, rows.data(), 1.0 / std::sqrt(norm2), full);  // (every block is on this rank)
        s.eigenvectors.insert(s.eigenvectors.end(), full.begin(), full.end());
    }
    clock.mark("residuals");
}

/// A first guess for k_want, the eigenvalue below which the lowest \p want modes lie:
/// measured on quenched packings at N = 1e4 and 1e5, k_K/k_max = 0.105 and 0.122 × K/rows.
double first_guess_k(std::size_t want, const Spectrum& s) { return 0.11 * double(want) / double(s.n_dof) * s.k_max; }

/// The lowest \p want modes on a team of P ranks: [0, σ_top) is cut into P slices of about
/// want/P modes, found from MUMPS inertias around a first guess, and each rank solves one slice
/// (the lowest one by shift-invert at 0 with the translations deflated) on its own copy of K.
/// First guess first_guess_k: in 2D the mode count grows ~linearly in k at low k; the guess is
/// then corrected by linear extrapolation from the counts until ν(σ_top) holds all wanted modes
/// and every slice holds between a quarter and twice its share.
void lowest_by_team(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, const Team& team,
                    std::size_t want, double tol, std::size_t nontrivial, const std::vector<Vec>& deflation, Spectrum& s,
                    StageClock& clock) {
    const auto P = std::size_t(team.size);
    const auto removed = std::int64_t(s.n_zero_removed);
    double top = first_guess_k(want, s);  // guess for k_want
    // Shares of the modes per rank. The lowest slice is positive definite and factored by
    // CHOLMOD (solves ~2× cheaper than MUMPS's LDLᵀ alone). With SLEPc's single-vector
    // Krylov–Schur the per-mode costs of the two slices came out anywhere from 0.6 to 1.1 of
    // each other at N = 1e5 on the shared 2-core machine (47 vs 58 modes: 16.6 vs 32.3 s; 69
    // vs 42: 38 vs 24 s; 56 vs 49: 31 vs 25 s): equal shares. With the block route, whose
    // solves are blocks, the MUMPS slice cost 1.25× (N = 1e5: 45 modes 19.6 s, 55 modes 29.7
    // s) and 1.9× (N = 1e6: 51 modes 300 s, 49 modes 537 s) per mode: the lowest slice takes
    // 1.4 shares there.
    std::vector<double> weight(P, 1.0), ends(P, 0.0);
    if (request.block > 0) weight[0] = 1.4;
    const double total_weight = std::accumulate(weight.begin(), weight.end(), 0.0);
    std::partial_sum(weight.begin(), weight.end(), ends.begin());
    for (double& e : ends) e /= total_weight;
    std::vector<double> sigmas;
    std::vector<std::int64_t> counts;
    InertiaCounter counter(A);
    for (int round = 0;; ++round) {
        // P points: the slice ends at top times the cumulative shares (linear mode count).
        sigmas.clear();
        for (std::size_t j = 0; j < P; ++j) sigmas.push_back(top * ends[j]);
        counts = counts_below(counter, sigmas, team);
        for (auto& c : counts) c -= removed;  // non-trivial modes below each σ
        bool even = counts.back() >= std::int64_t(want);
        const bool bracketed = even;
        for (std::size_t j = 0; j < P && even; ++j) {
            const double share = double(want) * weight[j] / total_weight;
            const double in_slice = double(counts[j] - (j == 0 ? 0 : counts[j - 1]));
            even = in_slice >= 0.25 * share && in_slice <= 2.0 * share;
        }
        // Evenness only balances the work; after two re-aims any bracket of all wanted modes does.
        if (even || (round >= 2 && bracketed)) break;
        if (round >= 8)
            numerical_error("modes: could not bracket the lowest " + std::to_string(want) +
                            " modes by inertia (last: " + std::to_string(counts.back()) + " below " +
                            format_number(top) + ")");
        // Re-aim at k_want by the measured slope, 4 % above it (modes found above the wanted
        // ones are wasted work); if nothing is below yet, ×4.
        const std::int64_t c = counts.back();
        top = c > 0 ? 1.04 * top * double(want) / double(c) : 4.0 * top;
        if (counts.back() >= std::int64_t(nontrivial)) top = std::min(top, sigmas.back());
    }
    counter.release();
    clock.mark("inertia");
    std::vector<Slice> slices;
    for (std::size_t j = 0; j < P; ++j) {
        const double a = j == 0 ? -std::numeric_limits<double>::infinity() : sigmas[j - 1];
        slices.push_back({a, sigmas[j], j == 0 ? removed : counts[j - 1] + removed, counts[j] + removed});
    }
    std::string failure;
    const auto t_solve = std::chrono::steady_clock::now();
    try {
        // Slice j on rank j: the weights above already balance the ranks.
        std::unique_ptr<detail::ShiftInverse> op;
        for (std::size_t j = 0; j < slices.size(); ++j)
            if (int(j) == team.rank) solve_slice(A, H, request, comm, slices[j], tol, nontrivial, deflation, s, op);
    } catch (const std::exception& e) {
        failure = e.what();
    }
    std::vector<double> own(P, 0.0);
    own[std::size_t(team.rank)] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_solve).count();
    agree_on_failure(failure, team);
    clock.mark("solve");
    MPI_Allreduce(MPI_IN_PLACE, own.data(), int(P), MPI_DOUBLE, MPI_SUM, team.comm);
    for (std::size_t r = 0; r < P; ++r)
        s.stage_seconds.emplace_back("solve_rank_" + std::to_string(r) + "_" + std::to_string(slices[r].count()) + "_modes",
                                     own[r]);
    merge_over_team(s, team, request.vectors);
    // The slices hold every mode below σ_top (≥ want of them): keep the lowest want.
    if (s.size() > want) {
        s.eigenvalues.resize(want);
        s.frequencies.resize(want);
        s.residuals.resize(want);
        s.participation.resize(want);
        if (request.vectors) s.eigenvectors.resize(want * 2 * s.n);
    }
    s.slices = slices.size();
    clock.mark("merge");
}

/// Gathers the pairs every team rank found into \p s on every rank, ascending in k.
void merge_over_team(Spectrum& s, const Team& team, bool vectors) {
    auto gather = [&](const std::vector<double>& mine) {
        const int n_mine = int(mine.size());
        std::vector<int> sizes(std::size_t(team.size)), offsets(std::size_t(team.size), 0);
        MPI_Allgather(&n_mine, 1, MPI_INT, sizes.data(), 1, MPI_INT, team.comm);
        std::partial_sum(sizes.begin(), sizes.end() - 1, offsets.begin() + 1);
        std::vector<double> all(std::size_t(offsets.back() + sizes.back()));
        MPI_Allgatherv(mine.data(), n_mine, MPI_DOUBLE, all.data(), sizes.data(), offsets.data(), MPI_DOUBLE,
                       team.comm);
        return all;
    };
    const auto k = gather(s.eigenvalues), res = gather(s.residuals), part = gather(s.participation);
    const std::vector<double> vec = vectors ? gather(s.eigenvectors) : std::vector<double>{};
    std::vector<std::size_t> order(k.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return k[x] < k[y]; });
    s.eigenvalues.clear();
    s.frequencies.clear();
    s.residuals.clear();
    s.participation.clear();
    s.eigenvectors.clear();
    for (std::size_t i : order) {
        s.eigenvalues.push_back(k[i]);
        s.frequencies.push_back(signed_frequency(k[i]));
        s.residuals.push_back(res[i]);
        s.participation.push_back(part[i]);
        if (vectors) s.eigenvectors.insert(s.eigenvectors.end(), vec.begin() + std::ptrdiff_t(i * 2 * s.n),
                                           vec.begin() + std::ptrdiff_t((i + 1) * 2 * s.n));
    }
}

/// Every mode in [k_lo, k_hi) by slicing on \p team (each rank its share of the slices on its
/// own copy of K), with s.n_negative and s.n_zero_unexpected already counted by \p counter
/// (which this releases). A lower end at the zero threshold starts halfway to the first
/// nonzero mode (see inside). Appends the pairs to \p s, ascending.
void slice_range(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm, const Team& team,
                 InertiaCounter& counter, double k_lo, double k_hi, double zero, double tol, std::size_t nontrivial,
                 std::size_t slice_block, const std::vector<Vec>& deflation, Spectrum& s, StageClock& clock) {
    // Zero modes just below a lower end at ~0 stall the slice solves (they are the
    // dominant modes of the inverted operator at a shift next to 0). So when the range
    // starts at ω = 0, the lowest modes up to the first nonzero one are computed by
    // shift-invert (translations deflated) and the slicing interval starts halfway to that
    // mode; unexpected zero modes are returned from that run, negative ones counted.
    const std::size_t soft = s.n_negative + s.n_zero_unexpected;
    if (k_lo <= zero && nontrivial > soft) {
        // Every team rank runs this small solve on its own copy (the slices need k_lo on
        // all of them); rank 0's values are the ones used and returned.
        double first = 0;
        std::string failure;
        try {
            petsc::EpsHandle low;
            run_shift_invert(low, A, comm, "jamvib_soft_", H.gershgorin_bound, soft + 1, tol, deflation, false);
            PetscInt nconv = 0;
            JAMVIB_PETSC(EPSGetConverged(low.get(), &nconv));
            std::vector<double> lowest;
            for (PetscInt i = 0; i < nconv; ++i) {
                PetscScalar k = 0;
                JAMVIB_PETSC(EPSGetEigenvalue(low.get(), i, &k, nullptr));
                lowest.push_back(double(k));
            }
            std::sort(lowest.begin(), lowest.end());
            first = lowest[soft];
            if (first <= zero)
                numerical_error("modes: shift-invert found more zero modes than the inertia count (" +
                                std::to_string(soft) + ")");
            if (s.n_zero_unexpected > 0 && team.rank == 0)
                collect(low.get(), H, request, comm, s, [&](double k) { return std::abs(k) < zero; }, soft);
        } catch (const std::exception& e) {
            failure = e.what();
        }
        agree_on_failure(failure, team);
        MPI_Bcast(&first, 1, MPI_DOUBLE, 0, team.comm);
        k_lo = 0.5 * first;
    }
    clock.mark("zero_count");
    if (k_hi > k_lo) {
        // Spectrum slicing driven by MUMPS inertias: slices of at most `block` modes, each
        // solved by shift-invert Krylov–Schur at its centre with the translations deflated
        // and checked against its inertia count. (SLEPc's built-in EPS_ALL slicing, with
        // EPSKrylovSchurSetPartitions for the ranks, accepts no deflation space and, in
        // SLEPc 3.18 on these matrices, returned unconverged pairs; this driver checks
        // every count.)
        const std::vector<Slice> slices = make_slices(counter, k_lo, k_hi, slice_block, team);
        counter.release();
        clock.mark("inertia");
        std::string failure;
        try {
            const std::vector<int> owner = assign_slices(slices, team.size);
            std::unique_ptr<detail::ShiftInverse> op;
            for (std::size_t j = 0; j < slices.size(); ++j)
                if (owner[j] == team.rank)
                    solve_slice(A, H, request, comm, slices[j], tol, nontrivial, deflation, s, op);
        } catch (const std::exception& e) {
            failure = e.what();
        }
        agree_on_failure(failure, team);
        clock.mark("slices");
        if (team.size > 1) merge_over_team(s, team, request.vectors);
        clock.mark("merge");
        s.slices = slices.size();
    }
}

/// The lowest \p want modes by slicing [0, k_top) where ν(k_top) holds them, on the team, and
/// true; false (nothing done) where K has soft modes (negative or unexpected zero ones),
/// which the one-shift route reports. k_top: the first guess of lowest_by_team, re-aimed by
/// the measured counts until ν(k_top) − ν(0) is between want and 1.1 want + 8 (modes above
/// the wanted ones are wasted work; after three re-aims any bracket does). The pairs above
/// the lowest `want` are dropped.
bool lowest_by_slices(Mat A, const DistributedHessian& H, const SpectrumRequest& request, MPI_Comm comm,
                      const Team& team, std::size_t want, double zero, double tol, std::size_t nontrivial,
                      std::size_t slice_block, const std::vector<Vec>& deflation, Spectrum& s, StageClock& clock) {
    InertiaCounter counter(A);
    const auto c = counts_below(counter, {-zero, zero}, team);
    if (c[0] != 0 || c[1] - c[0] != std::int64_t(s.n_zero_removed)) {
        counter.release();
        return false;
    }
    const std::int64_t below_zero = c[1];
    double top = first_guess_k(want, s);
    for (int round = 0;; ++round) {
        const std::int64_t found = counts_below(counter, {top}, team)[0] - below_zero;
        const auto w = std::int64_t(want);
        if (found >= w && (found <= w + w / 10 + 8 || round >= 3)) break;
        if (round >= 8)
            numerical_error("modes: could not bracket the lowest " + std::to_string(want) + " modes by inertia (last: " +
                            std::to_string(found) + " below " + format_number(top) + ")");
        top = found > 0 ? top * double(want) / double(found) * 1.04 : 4.0 * top;
    }
    slice_range(A, H, request, comm, team, counter, zero, top, zero, tol, nontrivial, slice_block, deflation, s, clock);
    if (s.size() < want)
        numerical_error("modes: slicing returned " + std::to_string(s.size()) + " of the lowest " + std::to_string(want) +
                        " modes");
    s.eigenvalues.resize(want);
    s.frequencies.resize(want);
    s.residuals.resize(want);
    s.participation.resize(want);
    if (request.vectors) s.eigenvectors.resize(want * 2 * s.n);
    s.solver = to_string(SolverKind::slicing);  // what ran (the request was shift-invert)
    return true;
}

}  // namespace

Spectrum slepc_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& user_request,
                        SolverKind kind) {
    JAMVIB_VERIFY(Session::active(), "modes: the SLEPc solvers need a jamvib::Session (PETSc is not initialized)");
    SpectrumRequest request = user_request;
    {
        PetscInt block = 0;
        PetscBool set = PETSC_FALSE;
        JAMVIB_PETSC(PetscOptionsGetInt(nullptr, nullptr, "-jamvib_block", &block, &set));
        if (set) {
            JAMVIB_VERIFY(block >= 0, "modes: -jamvib_block must be >= 0, got " + std::to_string(block));
            request.block = std::size_t(block);
        }
    }
    JAMVIB_VERIFY(kind == SolverKind::shift_invert || kind == SolverKind::slicing,
                  "modes: slepc_spectrum runs shift-invert or slicing, not " + to_string(kind));
    const auto t0 = std::chrono::steady_clock::now();
    Spectrum s;
    StageClock clock(s.stage_seconds);
    // Slicing over several ranks: the slices (and inertia counts) are independent, so each
    // rank factors its own sequential copy of K and solves its share of them (SLEPc's
    // "partitions" idea); sequential MUMPS on each rank beats one distributed factorization
    // shared by both, whose solves scale poorly. Shift-invert distributes K over the ranks.
    Team team;
    const bool lowest_in_slices = kind == SolverKind::shift_invert && request.which == SpectrumRequest::Which::lowest &&
                                  request.count >= 16 * std::size_t(world_size());
    if (request.distributed && request.rank_slices && world_size() > 1 &&
        (kind == SolverKind::slicing || lowest_in_slices)) {
        team.comm = PETSC_COMM_WORLD;
        MPI_Comm_rank(team.comm, &team.rank);
        MPI_Comm_size(team.comm, &team.size);
    }
    const MPI_Comm comm = request.distributed && team.size == 1 ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
    const DistributedHessian H = detail::assemble_hessian(packing, law, request.hessian, comm);
    const detail::DofLayout& L = H.layout;
    clock.mark("assembly");
    s.n = L.n;
    s.n_rattlers = L.n_rattlers;
    s.n_dof = std::size_t(2 * L.n_blocks);
    s.solver = to_string(kind);
    if (L.n_blocks == 0) return s;
    const auto translations = detail::translation_vectors(packing, H, request.hessian.mass_weighted);
    const std::vector<Vec> deflation = [&] {  // the translations' handles, for every solve below
        std::vector<Vec> d;
        for (const auto& t : translations) d.push_back(t.get());
        return d;
    }();
    s.n_zero_removed = translations.size();
    const std::size_t nontrivial = s.n_dof - s.n_zero_removed;
    Mat A = H.matrix.get();
    s.k_max = team_largest_eigenvalue(A, comm, team);
    clock.mark("k_max");
    // Same relative threshold as the dense route: rounding puts true zero modes at
    // ~1e-15 k_max, the softest physical modes of the packings we make are far above 1e-10 k_max.
    s.zero_threshold = 1e-10 * std::max(s.k_max, std::numeric_limits<double>::min());
    const double zero = s.zero_threshold;

    petsc::EpsHandle eps;
    const double tol = std::max(request.tolerance, 1e-14);
    const std::size_t slice_block = std::max<std::size_t>(10, request.slice_block);  // modes per slice

    if (kind == SolverKind::shift_invert) {
        JAMVIB_VERIFY(request.which == SpectrumRequest::Which::lowest || request.which == SpectrumRequest::Which::all,
                      "modes: shift-invert computes the lowest K modes; use slicing for --range");
        const std::size_t want = request.which == SpectrumRequest::Which::all ? nontrivial
                                                                              : std::min(request.count, nontrivial);
        if (want == 0) return s;
        if (block_route(request, comm, s.n_dof, deflation.size(), want)) {
            // Every rank of the team (one rank: the whole "split") holds K. Up to a slice's
            // worth: block Krylov–Schur on (K − σI)⁻¹ at σ just below 0, the basis split by
            // rows over the team. More: slices, each with a basis of twice its own modes
            // rather than one basis of twice all of them (faster for the lowest ~1000 at
            // N = 1e5 on 2 ranks: docs/design.md).
            if (want <= slice_block ||
                !lowest_by_slices(A, H, request, comm, team, want, zero, tol, nontrivial, slice_block, deflation, s, clock))
                lowest_by_row_split(A, H, request, team, want, tol, deflation, s, clock);
        } else if (team.size > 1) {
            lowest_by_team(A, H, request, comm, team, want, tol, nontrivial, deflation, s, clock);
        } else {
            run_shift_invert(eps, A, comm, nullptr, H.gershgorin_bound, want, tol, deflation, true);
            clock.mark("solve");
            collect(eps.get(), H, request, comm, s, [](double) { return true; }, want);
            clock.mark("residuals");
        }
        for (double k : s.eigenvalues) {
            s.n_zero_unexpected += std::abs(k) < zero ? 1 : 0;
            s.n_negative += k <= -zero ? 1 : 0;
        }
    } else {
        // Interval in k = ω². Modes with |k| < zero_threshold (translations and any extra
        // zero modes) are below the interval; they are counted exactly from two inertias.
        double k_lo = zero, k_hi = H.gershgorin_bound * (1.0 + 1e-8) + zero;
        if (request.which == SpectrumRequest::Which::range) {
            JAMVIB_VERIFY(request.omega_max > request.omega_min && request.omega_max > 0,
                          "modes: --range W1:W2 needs W2 > W1 and W2 > 0");
            k_lo = std::max(zero, request.omega_min > 0 ? request.omega_min * request.omega_min : 0.0);
            k_hi = std::min(k_hi, request.omega_max * request.omega_max);
        } else {
            JAMVIB_VERIFY(request.which == SpectrumRequest::Which::all,
                          "modes: slicing computes a frequency range (--range) or all modes, not the lowest K");
        }
        InertiaCounter counter(A);
        std::int64_t below_zero = 0;  // ν(zero threshold): negative, zero and translation modes
        {
            const auto c = counts_below(counter, {-zero, zero}, team);
            s.n_negative = std::size_t(c[0]);
            s.n_zero_unexpected = std::size_t(std::max<std::int64_t>(0, c[1] - c[0] - std::int64_t(s.n_zero_removed)));
            below_zero = c[1];
        }
        // A range from ω = 0 without soft modes (negative or unexpected zero ones) holds the
        // lowest ν(k_hi) − ν(0) modes: up to a slice's worth, one positive-definite shift
        // serves all of them (block Krylov–Schur on the CHOLMOD factor, as --lowest), with no
        // interior slice. More are sliced: for the lowest ~1000 at N = 1e5 on 2 ranks slicing
        // with the supernodal LDLᵀ is faster than one shift, and MUMPS's LDLᵀ is slower
        // (docs/design.md).
        if (k_lo <= zero && s.n_negative + s.n_zero_unexpected == 0) {
            const std::int64_t below_hi = counts_below(counter, {k_hi}, team)[0];
            const auto want = std::size_t(std::max<std::int64_t>(0, below_hi - below_zero));
            if (want > 0 && want <= slice_block && block_route(request, comm, s.n_dof, deflation.size(), want)) {
                counter.release();
                clock.mark("zero_count");
                lowest_by_row_split(A, H, request, team, want, tol, deflation, s, clock);
                // The count says all of them lie below k_hi; a pair at or above it would mean
                // a missed one below.
                if (s.size() != want || (want > 0 && !(s.eigenvalues.back() < k_hi)))
                    numerical_error("modes: the lowest " + std::to_string(want) +
                                    " modes by inertia do not all lie in the range (shift-invert found " +
                                    std::to_string(s.size()) + ")");
                s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                return s;
            }
        }
        slice_range(A, H, request, comm, team, counter, k_lo, k_hi, zero, tol, nontrivial, slice_block, deflation, s,
                    clock);
    }
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
}

}  // namespace jamvib
