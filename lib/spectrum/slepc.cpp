// SLEPc eigensolvers for the dynamical matrix: Krylov–Schur with shift-and-invert (lowest K)
// and Krylov–Schur spectrum slicing (every mode in an interval), both with MUMPS Cholesky.
// The EPS is owned here; the two methods differ only in how it is configured (the deal.II
// slepc_solver.h split).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "hessian/hessian_petsc.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "spectrum/petsc_handles.hpp"

namespace jamvib {

namespace {

using detail::DistributedHessian;

/// Shift-and-invert with a MUMPS Cholesky factorization (KSP preonly: the factor is exact).
void configure_sinvert(EPS eps) {
    ST st = nullptr;
    KSP ksp = nullptr;
    PC pc = nullptr;
    JAMVIB_PETSC(EPSGetST(eps, &st));
    JAMVIB_PETSC(STSetType(st, STSINVERT));
    JAMVIB_PETSC(STGetKSP(st, &ksp));
    JAMVIB_PETSC(KSPSetType(ksp, KSPPREONLY));
    JAMVIB_PETSC(KSPGetPC(ksp, &pc));
    JAMVIB_PETSC(PCSetType(pc, PCCHOLESKY));
    JAMVIB_PETSC(PCFactorSetMatSolverType(pc, MATSOLVERMUMPS));
}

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
    JAMVIB_PETSC(EPSSetTolerances(eps.get(), 1e-8, 2000));
    JAMVIB_PETSC(EPSSolve(eps.get()));
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps.get(), &nconv));
    if (nconv < 1) numerical_error("modes: Lanczos for the largest eigenvalue of K did not converge");
    PetscScalar k = 0;
    JAMVIB_PETSC(EPSGetEigenvalue(eps.get(), 0, &k, nullptr));
    return double(k);
}

/// Number of eigenvalues of K below sigma, from the inertia of a MUMPS LDLᵀ of K − σI.
std::int64_t count_below(Mat A, double sigma) {
    petsc::MatHandle B, F;
    JAMVIB_PETSC(MatDuplicate(A, MAT_COPY_VALUES, B.out()));
    JAMVIB_PETSC(MatShift(B.get(), -sigma));
    JAMVIB_PETSC(MatGetFactor(B.get(), MATSOLVERMUMPS, MAT_FACTOR_CHOLESKY, F.out()));
    // The global inertia needs the root node factored by MUMPS itself, not ScaLAPACK.
    JAMVIB_PETSC(MatMumpsSetIcntl(F.get(), 13, 1));
    petsc::IsHandle row, col;
    JAMVIB_PETSC(MatGetOrdering(B.get(), MATORDERINGNATURAL, row.out(), col.out()));
    MatFactorInfo info;
    JAMVIB_PETSC(MatFactorInfoInitialize(&info));
    JAMVIB_PETSC(MatCholeskyFactorSymbolic(F.get(), B.get(), row.get(), &info));
    JAMVIB_PETSC(MatCholeskyFactorNumeric(F.get(), B.get(), &info));
    // Only the negative count: σ = ±threshold is never an eigenvalue to working precision
    // (asking MUMPS for exact zero pivots would need ICNTL(24) null-pivot detection).
    PetscInt neg = 0;
    JAMVIB_PETSC(MatGetInertia(F.get(), &neg, nullptr, nullptr));
    return std::int64_t(neg);
}

/// Configures and runs shift-and-invert Krylov–Schur for the \p want modes nearest a target
/// just below 0, with \p deflation (the translations) kept out of the Krylov basis.
/// Target just below 0: K − σI is positive definite even with the translations, and the
/// lowest modes are the largest eigenvalues 1/(k − σ) of the inverted operator. Backward
/// stability of the factorization makes the eigenvalue error ~ε‖K‖ whatever σ is.
void run_shift_invert(EPS eps, double bound, std::size_t want, double tol, const std::vector<Vec>& deflation,
                      bool from_options) {
    configure_sinvert(eps);
    JAMVIB_PETSC(EPSSetTarget(eps, -1e-9 * bound));
    JAMVIB_PETSC(EPSSetWhichEigenpairs(eps, EPS_TARGET_MAGNITUDE));
    JAMVIB_PETSC(EPSSetDimensions(eps, PetscInt(want), PETSC_DEFAULT, PETSC_DEFAULT));
    JAMVIB_PETSC(EPSSetTolerances(eps, tol, 1000));
    if (!deflation.empty()) {
        std::vector<Vec> d = deflation;
        JAMVIB_PETSC(EPSSetDeflationSpace(eps, PetscInt(d.size()), d.data()));
    }
    if (from_options) JAMVIB_PETSC(EPSSetFromOptions(eps));
    JAMVIB_PETSC(EPSSolve(eps));
    PetscInt nconv = 0;
    JAMVIB_PETSC(EPSGetConverged(eps, &nconv));
    if (std::size_t(nconv) < want)
        numerical_error("modes: SLEPc shift-invert converged " + std::to_string(nconv) + " of " + std::to_string(want) +
                        " requested modes (try -eps_ncv or -eps_max_it)");
}

struct Pair {
    double k;
    PetscInt index;
};

/// Reads the converged pairs of \p eps, computes ‖Kv − kv‖, participation and (optionally)
/// the full-layout vectors, keeping pairs accepted by \p keep, ascending.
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
    Mat A = H.matrix.get();
    petsc::VecHandle v, r;
    JAMVIB_PETSC(MatCreateVecs(A, v.out(), r.out()));
    const detail::DofLayout& L = H.layout;
    const std::size_t n = L.n;
    std::vector<double> full;
    for (const Pair& p : pairs) {
        PetscScalar k = 0;
        JAMVIB_PETSC(EPSGetEigenpair(eps, p.index, &k, nullptr, v.get(), nullptr));
        JAMVIB_PETSC(VecNormalize(v.get(), nullptr));
        JAMVIB_PETSC(MatMult(A, v.get(), r.get()));
        JAMVIB_PETSC(VecAXPY(r.get(), -k, v.get()));
        PetscReal res = 0;
        JAMVIB_PETSC(VecNorm(r.get(), NORM_2, &res));
        const PetscScalar* a = nullptr;
        JAMVIB_PETSC(VecGetArrayRead(v.get(), &a));
        double sums[2] = {0.0, 0.0};
        for (std::int64_t b = 0; b < L.local_blocks(); ++b) {
            const double e2 = a[2 * b] * a[2 * b] + a[2 * b + 1] * a[2 * b + 1];
            sums[0] += e2;
            sums[1] += e2 * e2;
        }
        if (request.vectors) {
            full.assign(2 * n, 0.0);
            for (std::int64_t b = 0; b < L.local_blocks(); ++b) {
                const std::uint32_t disk = L.disk_of_block[std::size_t(L.first_block + b)];
                full[2 * disk] = a[2 * b];
                full[2 * disk + 1] = a[2 * b + 1];
            }
        }
        JAMVIB_PETSC(VecRestoreArrayRead(v.get(), &a));
        MPI_Allreduce(MPI_IN_PLACE, sums, 2, MPI_DOUBLE, MPI_SUM, comm);
        if (request.vectors) {
            // Entries are disjoint between ranks, so a sum assembles the vector everywhere.
            MPI_Allreduce(MPI_IN_PLACE, full.data(), int(full.size()), MPI_DOUBLE, MPI_SUM, comm);
            s.eigenvectors.insert(s.eigenvectors.end(), full.begin(), full.end());
        }
        const double kk = double(k);
        s.eigenvalues.push_back(kk);
        s.frequencies.push_back(kk >= 0 ? std::sqrt(kk) : -std::sqrt(-kk));
        s.residuals.push_back(double(res));
        s.participation.push_back(sums[1] > 0 ? sums[0] * sums[0] / (double(n) * sums[1]) : 0.0);
    }
}

}  // namespace

Spectrum slepc_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request,
                        SolverKind kind) {
    JAMVIB_VERIFY(Session::active(), "modes: the SLEPc solvers need a jamvib::Session (PETSc is not initialized)");
    JAMVIB_VERIFY(kind == SolverKind::shift_invert || kind == SolverKind::slicing,
                  "modes: slepc_spectrum runs shift-invert or slicing, not " + to_string(kind));
    const auto t0 = std::chrono::steady_clock::now();
    const MPI_Comm comm = request.distributed ? PETSC_COMM_WORLD : PETSC_COMM_SELF;
    const DistributedHessian H = detail::assemble_hessian(packing, law, request.hessian, comm);
    const detail::DofLayout& L = H.layout;
    Spectrum s;
    s.n = L.n;
    s.n_rattlers = L.n_rattlers;
    s.n_dof = std::size_t(2 * L.n_blocks);
    s.solver = to_string(kind);
    if (L.n_blocks == 0) return s;
    const auto translations = detail::translation_vectors(packing, H, request.hessian.mass_weighted);
    s.n_zero_removed = translations.size();
    const std::size_t nontrivial = s.n_dof - s.n_zero_removed;
    Mat A = H.matrix.get();
    s.k_max = largest_eigenvalue(A, comm);
    // Same relative threshold as the dense route: rounding puts true zero modes at
    // ~1e-15 k_max, the softest physical modes of the packings we make are far above 1e-10 k_max.
    s.zero_threshold = 1e-10 * std::max(s.k_max, std::numeric_limits<double>::min());
    const double zero = s.zero_threshold;

    petsc::EpsHandle eps;
    JAMVIB_PETSC(EPSCreate(comm, eps.out()));
    JAMVIB_PETSC(EPSSetOperators(eps.get(), A, nullptr));
    JAMVIB_PETSC(EPSSetProblemType(eps.get(), EPS_HEP));
    JAMVIB_PETSC(EPSSetType(eps.get(), EPSKRYLOVSCHUR));
    configure_sinvert(eps.get());
    const double tol = std::max(request.tolerance, 1e-14);

    if (kind == SolverKind::shift_invert) {
        JAMVIB_VERIFY(request.which == SpectrumRequest::Which::lowest || request.which == SpectrumRequest::Which::all,
                      "modes: shift-invert computes the lowest K modes; use slicing for --range");
        const std::size_t want = request.which == SpectrumRequest::Which::all ? nontrivial
                                                                              : std::min(request.count, nontrivial);
        if (want == 0) return s;
        std::vector<Vec> deflation;
        for (const auto& t : translations) deflation.push_back(t.get());
        run_shift_invert(eps.get(), H.gershgorin_bound, want, tol, deflation, true);
        collect(eps.get(), H, request, comm, s, [](double) { return true; }, want);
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
        const std::int64_t below_minus = count_below(A, -zero), below_plus = count_below(A, zero);
        s.n_negative = std::size_t(below_minus);
        const std::int64_t zeros = below_plus - below_minus;
        s.n_zero_unexpected = std::size_t(std::max<std::int64_t>(0, zeros - std::int64_t(s.n_zero_removed)));
        // SLEPc slicing takes no deflation space, and zero modes just below a lower end at
        // ~0 stall its Lanczos runs (it reports an inertia mismatch). So when the range starts
        // at ω = 0, the lowest modes up to the first nonzero one are computed by shift-invert
        // (translations deflated) and the slicing interval starts halfway to that mode;
        // unexpected zero modes are returned from that run, negative ones counted.
        const std::size_t soft = s.n_negative + s.n_zero_unexpected;
        if (k_lo <= zero && nontrivial > soft) {
            petsc::EpsHandle low;
            JAMVIB_PETSC(EPSCreate(comm, low.out()));
            JAMVIB_PETSC(EPSSetOptionsPrefix(low.get(), "jamvib_soft_"));
            JAMVIB_PETSC(EPSSetOperators(low.get(), A, nullptr));
            JAMVIB_PETSC(EPSSetProblemType(low.get(), EPS_HEP));
            JAMVIB_PETSC(EPSSetType(low.get(), EPSKRYLOVSCHUR));
            std::vector<Vec> deflation;
            for (const auto& t : translations) deflation.push_back(t.get());
            run_shift_invert(low.get(), H.gershgorin_bound, soft + 1, tol, deflation, false);
            PetscInt nconv = 0;
            JAMVIB_PETSC(EPSGetConverged(low.get(), &nconv));
            std::vector<double> lowest;
            for (PetscInt i = 0; i < nconv; ++i) {
                PetscScalar k = 0;
                JAMVIB_PETSC(EPSGetEigenvalue(low.get(), i, &k, nullptr));
                lowest.push_back(double(k));
            }
            std::sort(lowest.begin(), lowest.end());
            const double first = lowest[soft];
            if (first <= zero)
                numerical_error("modes: shift-invert found more zero modes than the inertia count (" +
                                std::to_string(soft) + ")");
            if (s.n_zero_unexpected > 0)
                collect(low.get(), H, request, comm, s, [&](double k) { return std::abs(k) < zero; }, soft);
            k_lo = 0.5 * first;
        }
        if (k_hi > k_lo) {
            // Spectrum slicing driven by MUMPS inertias: [k_lo, k_hi] is bisected until each
            // slice holds at most `block` modes (counts from LDLᵀ inertias of K − σI); every
            // slice is then solved by shift-invert Krylov–Schur at its centre, with the
            // translations deflated, and must return exactly its inertia count. (SLEPc's
            // built-in EPS_ALL slicing accepts no deflation space and, in SLEPc 3.18 on these
            // matrices, returned unconverged pairs; this driver checks every count.)
            const std::size_t block = std::max<std::size_t>(10, request.slice_block);
            struct Slice {
                double a, b;
                std::int64_t below_a, below_b;
            };
            std::vector<Slice> todo{{k_lo, k_hi, count_below(A, k_lo), count_below(A, k_hi)}}, done;
            while (!todo.empty()) {
                Slice sl = todo.back();
                todo.pop_back();
                const std::int64_t count = sl.below_b - sl.below_a;
                if (count <= 0) continue;
                if (std::size_t(count) <= block || sl.b - sl.a < 1e-12 * sl.b) {
                    done.push_back(sl);
                    continue;
                }
                const double mid = 0.5 * (sl.a + sl.b);
                const std::int64_t below_mid = count_below(A, mid);
                todo.push_back({mid, sl.b, below_mid, sl.below_b});
                todo.push_back({sl.a, mid, sl.below_a, below_mid});
            }
            std::sort(done.begin(), done.end(), [](const Slice& x, const Slice& y) { return x.a < y.a; });
            std::vector<Vec> deflation;
            for (const auto& t : translations) deflation.push_back(t.get());
            for (const Slice& sl : done) {
                const auto count = std::size_t(sl.below_b - sl.below_a);
                const double centre = 0.5 * (sl.a + sl.b);
                // The `count` modes of the slice are among the modes nearest its centre; ask
                // for more until all of them are found.
                std::size_t want = count + std::max<std::size_t>(4, count / 2);
                for (int attempt = 0;; ++attempt) {
                    petsc::EpsHandle slice;
                    JAMVIB_PETSC(EPSCreate(comm, slice.out()));
                    JAMVIB_PETSC(EPSSetOperators(slice.get(), A, nullptr));
                    JAMVIB_PETSC(EPSSetProblemType(slice.get(), EPS_HEP));
                    JAMVIB_PETSC(EPSSetType(slice.get(), EPSKRYLOVSCHUR));
                    configure_sinvert(slice.get());
                    JAMVIB_PETSC(EPSSetTarget(slice.get(), centre));
                    JAMVIB_PETSC(EPSSetWhichEigenpairs(slice.get(), EPS_TARGET_MAGNITUDE));
                    JAMVIB_PETSC(EPSSetDimensions(slice.get(), PetscInt(std::min(want, nontrivial)), PETSC_DEFAULT,
                                                  PETSC_DEFAULT));
                    JAMVIB_PETSC(EPSSetTolerances(slice.get(), tol, 1000));
                    if (!deflation.empty())
                        JAMVIB_PETSC(EPSSetDeflationSpace(slice.get(), PetscInt(deflation.size()), deflation.data()));
                    JAMVIB_PETSC(EPSSetFromOptions(slice.get()));
                    JAMVIB_PETSC(EPSSolve(slice.get()));
                    PetscInt nconv = 0;
                    JAMVIB_PETSC(EPSGetConverged(slice.get(), &nconv));
                    std::size_t inside = 0, at_edge = 0;
                    for (PetscInt i = 0; i < nconv; ++i) {
                        PetscScalar k = 0;
                        JAMVIB_PETSC(EPSGetEigenvalue(slice.get(), i, &k, nullptr));
                        inside += (double(k) >= sl.a && double(k) < sl.b) ? 1 : 0;
                        // A mode within rounding of a slice end may be counted on either side
                        // by the inertia; [a, b) membership decides, so no mode is lost or
                        // returned twice between neighbouring slices.
                        const double edge = 1e-10 * s.k_max;
                        at_edge += (std::abs(double(k) - sl.a) < edge || std::abs(double(k) - sl.b) < edge) ? 1 : 0;
                    }
                    const auto diff = inside > count ? inside - count : count - inside;
                    if (diff <= at_edge && (inside >= count || attempt > 0)) {
                        collect(slice.get(), H, request, comm, s,
                                [&](double k) { return k >= sl.a && k < sl.b; }, inside);
                        break;
                    }
                    if (inside > count || attempt >= 4 || want >= nontrivial)
                        numerical_error("modes: slice [" + std::to_string(sl.a) + ", " + std::to_string(sl.b) +
                                        ") holds " + std::to_string(count) + " modes by inertia, shift-invert found " +
                                        std::to_string(inside));
                    want *= 2;
                }
            }
            s.slices = done.size();
        }
    }
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
}

}  // namespace jamvib
