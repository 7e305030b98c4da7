// What the SLEPc routes share: the shift-and-invert EPS set-up, k_max, inertia counts, the
// recording of eigenpairs, the block route's options and the team's collectives.
#include <cmath>
#include <limits>
#include <numeric>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "linalg/index_range.hpp"
#include "spectrum/routes.hpp"
#include "spectrum/thresholds.hpp"

namespace jamvib::route {

namespace {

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

/// Lanczos tolerance for k_max. k_max sets the zero threshold (thresholds.hpp) and scales the
/// residuals, so a few digits do, and Lanczos converges slowly at the dense top of the
/// spectrum (each further digit costs iterations; the "k_max" stage of jamvib-bench-spectrum
/// times it), while 1e-4 moves k_max by a few parts in 1e6. Ritz values approach k_max from below, so the estimate errs
/// on the side of stricter residual ratios and a lower zero threshold.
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

}  // namespace

MatrixOperator::MatrixOperator(Mat A) : A_(A) {
    PetscInt rows = 0, cols = 0;
    JAMVIB_PETSC(MatGetLocalSize(A, &rows, &cols));
    rows_ = std::size_t(rows);
    JAMVIB_PETSC(MatCreateVecs(A, x_.out(), y_.out()));
}

void MatrixOperator::apply(const double* x, double* y, std::size_t cols) {
    for (std::size_t c = 0; c < cols; ++c) {
        JAMVIB_PETSC(VecPlaceArray(x_.get(), const_cast<double*>(x) + c * rows_));
        JAMVIB_PETSC(VecPlaceArray(y_.get(), y + c * rows_));
        JAMVIB_PETSC(MatMult(A_, x_.get(), y_.get()));
        JAMVIB_PETSC(VecResetArray(x_.get()));
        JAMVIB_PETSC(VecResetArray(y_.get()));
    }
}

Problem::Problem(const SpectrumRequest& request, const Team& team, MPI_Comm comm)
    : request(request), team(team), comm(comm), clock(s.stage_seconds) {}

bool prepare(Problem& p, const Packing& packing, const PairLaw& law) {
    return prepare(p, detail::assemble_hessian(packing, law, p.request.hessian, p.comm));
}

bool prepare(Problem& p, detail::DistributedHessian assembled) {
    Spectrum& s = p.s;
    p.H = std::move(assembled);
    const detail::DofLayout& L = p.H.layout;
    p.clock.mark("assembly");
    s.n = L.n;
    s.n_rattlers = L.n_rattlers;
    s.n_dof = std::size_t(2 * L.n_blocks);
    if (L.n_blocks == 0) return false;
    p.translations = detail::translation_vectors(p.H);
    for (const auto& t : p.translations) p.deflation.push_back(t.get());
    s.n_zero_removed = p.translations.size();
    p.nontrivial = s.n_dof - s.n_zero_removed;
    s.k_max = team_largest_eigenvalue(p.A(), p.comm, p.team);
    p.clock.mark("k_max");
    // The same rule as the dense route, from K's stored entries (thresholds.hpp).
    MatInfo info;
    JAMVIB_PETSC(MatGetInfo(p.A(), MAT_GLOBAL_SUM, &info));
    s.zero_threshold = detail::zero_threshold(s.k_max, std::size_t(info.nz_used));
    p.zero = s.zero_threshold;
    p.shift = detail::shift_below_zero(p.zero, p.H.gershgorin_bound);
    p.tol = std::max(p.request.tolerance, 1e-14);
    p.slice_block = std::max<std::size_t>(10, p.request.tuning.slice_block);
    return true;
}

void keep_lowest(Spectrum& s, std::size_t want, bool vectors) {
    s.eigenvalues.resize(want);
    s.frequencies.resize(want);
    s.residuals.resize(want);
    s.participation.resize(want);
    if (vectors) s.eigenvectors.resize(want * s.vector_length());
}

/// A Krylov–Schur shift-and-invert EPS on \p A for the \p want eigenvalues nearest \p target,
/// set up (K − σI factored), \p deflation kept out of the Krylov basis. When K − σI is
/// known positive definite (\p positive_definite: σ below 0 and K a minimum) and the
/// communicator has one rank, CHOLMOD's supernodal Cholesky factors it: its solves cost about
/// half of MUMPS's on the same matrix, and shift-invert time is mostly solves (docs/design.md,
/// "Spectrum slicing driver"). If CHOLMOD fails (K not positive definite after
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

/// Runs shift-and-invert Krylov–Schur for the \p want modes nearest the target \p sigma just
/// below 0 (Problem::shift), with \p deflation (the translations) kept out of the Krylov basis,
/// into \p eps. Target just below 0: K − σI is positive definite even with the translations, and the
/// lowest modes are the largest eigenvalues 1/(k − σ) of the inverted operator. Backward
/// stability of the factorization makes the eigenvalue error ~ε‖K‖ whatever σ is.
void run_shift_invert(petsc::EpsHandle& eps, Mat A, MPI_Comm comm, const char* prefix, double sigma, std::size_t want,
                      double tol, const std::vector<Vec>& deflation, bool from_options) {
    eps = setup_sinvert(A, comm, prefix, sigma, want, tol, deflation, true, from_options);
    JAMVIB_PETSC(EPSSolve(eps.get()));
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps.get(), &nconv));
    if (std::size_t(nconv) < want)
        numerical_error("modes: SLEPc shift-invert converged " + std::to_string(nconv) + " of " + std::to_string(want)
                        + " requested modes (try -eps_ncv or -eps_max_it)");
}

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

void scatter_to_disks(const std::uint32_t* disks, std::int64_t blocks, const double* a, double scale,
                      std::vector<double>& full) {
    for (std::int64_t b = 0; b < blocks; ++b) {
        const std::uint32_t disk = disks[b];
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
        scatter_to_disks(L.owned_disks.data(), L.local_blocks(), a, 1.0, full);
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

/// The block size for \p want pairs: the request's, or with SolverTuning::automatic_block
/// 8, and 16 from 500 pairs on (SolverTuning::block).
std::size_t block_size(const SpectrumRequest& request, std::size_t want) {
    if (request.tuning.block != SolverTuning::automatic_block) return request.tuning.block;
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
    return ranks == 1 && block_basis_fits(request, rows, deflated, want);
}

bool block_basis_fits(const SpectrumRequest& request, std::size_t rows, std::size_t deflated, std::size_t want) {
    if (request.tuning.block == 0 || want == 0) return false;
    const auto o = block_options(request, want, 1e-12);
    return 2 * (detail::block_krylov_schur_basis(o) + o.block + deflated) <= rows;
}

/// This rank's \p rows entries of the deflation vectors as the columns of a matrix.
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
    throw Error(ErrorKind::numerical,
                first == team.rank ? message : message + " (on rank " + std::to_string(first) + ")");
}

/// k_max on a team whose ranks each hold K: block Lanczos on K with the basis split by rows
/// and each block's products split by columns (one column per rank), to the tolerance of
/// largest_eigenvalue, so that the ranks share the work instead of each repeating it; one
/// rank: largest_eigenvalue.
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

/// Returns the heap's freed memory to the system: glibc keeps freed blocks resident, and
/// what the assembly, k_max's Lanczos and the factorization (CHOLMOD's analysis, the shifted
/// triangle's triplets) free before the Krylov basis is a fifth of a rank's peak at large N,
/// the basis otherwise coming on top of it.
void release_free_heap() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

/// A first guess for k_want, the eigenvalue below which the lowest \p want modes lie: on
/// quenched packings k_K/k_max ≈ 0.11 × K/rows at low k (the mode count grows ~linearly in k
/// in 2D); the inertia counts then correct it.
double first_guess_k(std::size_t want, const Spectrum& s) { return 0.11 * double(want) / double(s.n_dof) * s.k_max; }

/// Gathers the pairs every team rank found into \p s on every rank, ascending in k.
void merge_over_team(Spectrum& s, const Team& team, bool vectors) {
    // Counted in items of `width` doubles (one per mode, or a 2N-entry vector): MPI's int
    // counts then number modes, not doubles, so K × 2N past 2³¹ does not wrap.
    auto gather = [&](const std::vector<double>& mine, std::size_t width) {
        MPI_Datatype item = MPI_DOUBLE;
        if (width > 1) {
            detail::check_index_range(double(width), 32, "an eigenvector gathered over the ranks",
                                      "gather fewer disks a run");
            MPI_Type_contiguous(int(width), MPI_DOUBLE, &item);
            MPI_Type_commit(&item);
        }
        const int n_mine = int(mine.size() / width);
        std::vector<int> sizes(std::size_t(team.size)), offsets(std::size_t(team.size), 0);
        MPI_Allgather(&n_mine, 1, MPI_INT, sizes.data(), 1, MPI_INT, team.comm);
        std::partial_sum(sizes.begin(), sizes.end() - 1, offsets.begin() + 1);
        std::vector<double> all(std::size_t(offsets.back() + sizes.back()) * width);
        MPI_Allgatherv(mine.data(), n_mine, item, all.data(), sizes.data(), offsets.data(), item, team.comm);
        if (width > 1) MPI_Type_free(&item);
        return all;
    };
    const auto k = gather(s.eigenvalues, 1), res = gather(s.residuals, 1), part = gather(s.participation, 1);
    const std::vector<double> vec = vectors ? gather(s.eigenvectors, 2 * s.n) : std::vector<double>{};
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
        if (vectors)
            s.eigenvectors.insert(s.eigenvectors.end(), vec.begin() + std::ptrdiff_t(i * 2 * s.n),
                                  vec.begin() + std::ptrdiff_t((i + 1) * 2 * s.n));
    }
}

}  // namespace jamvib::route
