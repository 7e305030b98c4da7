// Dense eigen-decomposition of the dynamical matrix with LAPACK (OpenBLAS): dsyevd's three
// phases, the last one blocked wider than LAPACK's dormtr.
#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"
#include "linalg/blas_lapack.hpp"
#include "spectrum/thresholds.hpp"

namespace jamvib {

namespace {
// OpenBLAS's thread count for the scope of one solve, when OpenBLAS is the LAPACK in use
// (looked up at run time so that any LAPACK links). Threaded blocked reductions sum in an
// order that depends on the thread count, and under `mpirun -n P` OpenBLAS picks fewer
// threads per rank; small problems therefore run on one thread, so that their eigenvalues
// are bit-identical on any number of ranks (STYLE rule 8) — and they gain little from threads.
class BlasThreads {
public:
    /// \p threads ≤ 0: leave OpenBLAS's own count.
    explicit BlasThreads(int threads) {
        if (threads <= 0) return;
        set_ = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
        auto get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
        if (!set_ || !get) return;
        previous_ = get();
        set_(threads);
    }
    ~BlasThreads() {
        if (set_ && previous_ > 0) set_(previous_);
    }
    BlasThreads(const BlasThreads&) = delete;
    BlasThreads& operator=(const BlasThreads&) = delete;

private:
    void (*set_)(int) = nullptr;
    int previous_ = 0;
};

/// Z ← Q Z for the Q = H(1) ⋯ H(n−1) that dsytrd('L') left in \p a and \p tau (what
/// dormtr('L', 'L', 'N') does), with the reflectors applied in blocks of 128 through
/// dlarft/dlarfb. dormtr blocks them by ilaenv's 32 (at most 64), so its dgemm calls have an
/// inner dimension of 32, which is slower than 128 for the back-transform of a few thousand
/// rows (docs/design.md, "Dense route"; jamvib-bench-spectrum --dense-n); the results agree
/// to rounding.
void apply_tridiagonal_q(int n, double* a, const double* tau, double* z, int ncols) {
    constexpr int block = 128;
    const int reflectors = n - 1;
    if (reflectors <= 0 || ncols <= 0) return;
    std::vector<double> t(std::size_t(block) * block), work(std::size_t(ncols) * block);
    // Reflector i lives in a(i+1 :, i) with its unit entry at row i + 1: the QR-shaped
    // (n − 1) × (n − 1) block a(1 :, 0 :) acting on rows 1 … n − 1 of z; last block first.
    double* v = a + 1;
    double* c = z + 1;
    const int ld = n;
    for (int i = ((reflectors - 1) / block) * block; i >= 0; i -= block) {
        const int count = std::min(block, reflectors - i), rows = reflectors - i;
        double* vi = v + i + std::size_t(i) * std::size_t(ld);
        dlarft_("F", "C", &rows, &count, vi, &ld, tau + i, t.data(), &block);
        dlarfb_("L", "N", "F", "C", &rows, &ncols, &count, vi, &ld, t.data(), &block, c + i, &ld, work.data(), &ncols);
    }
}
}  // namespace

SolverKind parse_solver(const std::string& text, const std::string& what) {
    if (text == "auto") return SolverKind::automatic;
    if (text == "dense") return SolverKind::dense;
    if (text == "slepc" || text == "shift-invert") return SolverKind::shift_invert;
    if (text == "slicing") return SolverKind::slicing;
    input_error(what + ": expected auto, dense, slepc (shift-invert) or slicing, got '" + text + "'");
}

std::string to_string(SolverKind kind) {
    switch (kind) {
        case SolverKind::automatic:
            return "auto";
        case SolverKind::dense:
            return "dense";
        case SolverKind::shift_invert:
            return "shift-invert";
        case SolverKind::slicing:
            return "slicing";
    }
    return "?";
}

namespace {

/// The reduced K in compressed rows (duplicates summed), for residuals and bounds in O(nnz).
struct Csr {
    std::vector<int> start, col;
    std::vector<double> value;
    void multiply(const double* x, double* y) const {
        const int m = int(start.size()) - 1;
        for (int r = 0; r < m; ++r) {
            double acc = 0.0;
            for (int k = start[std::size_t(r)]; k < start[std::size_t(r) + 1]; ++k)
                acc += value[std::size_t(k)] * x[col[std::size_t(k)]];
            y[r] = acc;
        }
    }
};

Csr to_csr(const std::vector<Triplet>& triplets, const std::vector<int>& dof, int m) {
    Csr c;
    c.start.assign(std::size_t(m) + 1, 0);
    for (const Triplet& t : triplets)
        if (dof[std::size_t(t.row)] >= 0 && dof[std::size_t(t.col)] >= 0)
            ++c.start[std::size_t(dof[std::size_t(t.row)]) + 1];
    for (int r = 0; r < m; ++r) c.start[std::size_t(r) + 1] += c.start[std::size_t(r)];
    std::vector<int> fill(c.start.begin(), c.start.end() - 1);
    c.col.resize(std::size_t(c.start.back()));
    c.value.resize(std::size_t(c.start.back()));
    for (const Triplet& t : triplets) {
        const int r = dof[std::size_t(t.row)], col = dof[std::size_t(t.col)];
        if (r < 0 || col < 0) continue;
        const int k = fill[std::size_t(r)]++;
        c.col[std::size_t(k)] = col;
        c.value[std::size_t(k)] = t.value;
    }
    return c;
}

}  // namespace

Spectrum dense_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::size_t n = packing.size();
    // Degrees of freedom: mobile non-rattlers.
    std::vector<int> dof(2 * n, -1);
    int m = 0;
    bool any_fixed = false;
    std::size_t n_rattlers = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const bool fixed = packing.is_fixed(i);
        const bool rattler = packing.is_rattler(i);
        any_fixed = any_fixed || fixed;
        n_rattlers += rattler ? 1 : 0;
        if (fixed || rattler) continue;
        dof[2 * i] = m++;
        dof[2 * i + 1] = m++;
    }
    Spectrum s;
    s.n = n;
    s.n_rattlers = n_rattlers;
    s.n_dof = std::size_t(m);
    s.solver = "dense";
    if (m == 0) return s;
    JAMVIB_VERIFY(m <= 40000, "modes: dense solver limited to 20000 mobile disks (got " + std::to_string(m / 2)
                                  + "); use --solver slepc with --lowest K or --range W1:W2");
    const Csr K = to_csr(hessian_triplets(packing, law, request.hessian), dof, m);
    std::vector<double> a(std::size_t(m) * std::size_t(m), 0.0);
    for (int r = 0; r < m; ++r)
        for (int k = K.start[std::size_t(r)]; k < K.start[std::size_t(r) + 1]; ++k)
            a[std::size_t(K.col[std::size_t(k)]) * std::size_t(m) + std::size_t(r)] += K.value[std::size_t(k)];
    // Gershgorin bound on k_max, used to scale the translation shift.
    double bound = 0.0;
    for (int r = 0; r < m; ++r) {
        double row = 0.0;
        for (int k = K.start[std::size_t(r)]; k < K.start[std::size_t(r) + 1]; ++k)
            row += std::abs(K.value[std::size_t(k)]);
        bound = std::max(bound, row);
    }
    // Rigid translations of a periodic box with no fixed disks: t_x ∝ √m_i x̂ over mobile
    // non-rattlers. K t = 0 exactly, so K + s T Tᵀ moves them to s > k_max, where they are
    // identified by construction instead of by a threshold.
    const bool translations = packing.box.periodic && !any_fixed;
    const double shift = 2.0 * bound + 1.0;
    if (translations) {
        const bool weighted = request.hessian.mass_weighted && packing.mass.size() == n;
        for (int d = 0; d < 2; ++d) {
            std::vector<double> t(std::size_t(m), 0.0);
            double norm = 0.0;
            for (std::size_t i = 0; i < n; ++i) {
                if (dof[2 * i] < 0) continue;
                const double w = weighted ? std::sqrt(packing.mass[i]) : 1.0;
                t[std::size_t(dof[2 * i + d])] = w;
                norm += w * w;
            }
            for (double& v : t) v /= std::sqrt(norm);
            // Only the lower triangle is read by dsytrd ('L').
            for (int c = 0; c < m; ++c) {
                if (t[std::size_t(c)] == 0.0) continue;
                const double sc = shift * t[std::size_t(c)];
                double* column = a.data() + std::size_t(c) * std::size_t(m);
                for (int r = c; r < m; ++r) column[r] += sc * t[std::size_t(r)];
            }
        }
    }
    // Vectors are always computed: residuals and participation ratios need them. dsyevd's
    // phases: tridiagonal reduction, divide and conquer on the tridiagonal, back-transform.
    std::vector<double> w(static_cast<std::size_t>(m));
    {
        const BlasThreads threads(m < 2048 ? 1 : 0);
        std::vector<double> off(static_cast<std::size_t>(m)), tau(static_cast<std::size_t>(m));
        int info = 0, lwork = -1, liwork = -1, iwork_query = 0;
        double work_query = 0;
        dsytrd_("L", &m, a.data(), &m, w.data(), off.data(), tau.data(), &work_query, &lwork, &info);
        lwork = std::max(1, int(work_query));
        std::vector<double> work(static_cast<std::size_t>(lwork));
        dsytrd_("L", &m, a.data(), &m, w.data(), off.data(), tau.data(), work.data(), &lwork, &info);
        if (info != 0) numerical_error("modes: LAPACK dsytrd failed with info = " + std::to_string(info));
        std::vector<double> z(std::size_t(m) * std::size_t(m));
        lwork = -1;
        dstedc_("I", &m, w.data(), off.data(), z.data(), &m, &work_query, &lwork, &iwork_query, &liwork, &info);
        lwork = std::max(1, int(work_query));
        liwork = std::max(1, iwork_query);
        work.assign(std::size_t(lwork), 0.0);
        std::vector<int> iwork(static_cast<std::size_t>(liwork));
        dstedc_("I", &m, w.data(), off.data(), z.data(), &m, work.data(), &lwork, iwork.data(), &liwork, &info);
        if (info != 0) numerical_error("modes: LAPACK dstedc failed with info = " + std::to_string(info));
        work = {};
        iwork = {};
        apply_tridiagonal_q(m, a.data(), tau.data(), z.data(), m);
        a = std::move(z);  // the eigenvectors, column k for w[k] (ascending)
    }

    const int keep = translations ? m - 2 : m;
    s.n_zero_removed = translations ? 2 : 0;
    s.k_max = keep > 0 ? w[std::size_t(keep - 1)] : 0.0;
    s.zero_threshold = detail::zero_threshold(s.k_max, std::size_t(K.start.back()));
    // Zero and negative modes are counted over the whole spectrum, whatever was requested.
    for (int k = 0; k < keep; ++k) {
        s.n_zero_unexpected += std::abs(w[std::size_t(k)]) < s.zero_threshold ? 1 : 0;
        s.n_negative += w[std::size_t(k)] <= -s.zero_threshold ? 1 : 0;
    }
    int last = keep;  // [0, last)
    if (request.which == SpectrumRequest::Which::lowest) last = std::min<int>(keep, int(request.count));
    std::vector<double> kv(static_cast<std::size_t>(m));
    for (int k = 0; k < last; ++k) {
        const double lambda = w[std::size_t(k)];
        const double omega = lambda >= 0 ? std::sqrt(lambda) : -std::sqrt(-lambda);
        if (request.which == SpectrumRequest::Which::range && (omega < request.omega_min || omega > request.omega_max))
            continue;
        const double* v = a.data() + std::size_t(k) * std::size_t(m);
        // Residual with the sparse, undeflated K (translations are orthogonal to v): O(nnz).
        K.multiply(v, kv.data());
        double res = 0.0;
        for (int r = 0; r < m; ++r) res += (kv[std::size_t(r)] - lambda * v[r]) * (kv[std::size_t(r)] - lambda * v[r]);
        double p2 = 0.0, p4 = 0.0;
        for (std::size_t i = 0; i < n; ++i) {
            if (dof[2 * i] < 0) continue;
            const double e2 = v[dof[2 * i]] * v[dof[2 * i]] + v[dof[2 * i + 1]] * v[dof[2 * i + 1]];
            p2 += e2;
            p4 += e2 * e2;
        }
        s.eigenvalues.push_back(lambda);
        s.frequencies.push_back(omega);
        s.residuals.push_back(std::sqrt(res));
        s.participation.push_back(p4 > 0 ? p2 * p2 / (double(n) * p4) : 0.0);
        if (request.vectors) {
            const std::size_t base = s.eigenvectors.size();
            s.eigenvectors.resize(base + 2 * n, 0.0);
            for (std::size_t q = 0; q < 2 * n; ++q)
                if (dof[q] >= 0) s.eigenvectors[base + q] = v[dof[q]];
        }
    }
    // Every mode was computed: nothing of the requested set can be missing.
    s.certified = true;
    detail::enforce_residual_bound(s, request.tolerance, std::numeric_limits<double>::quiet_NaN());
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return s;
}

}  // namespace jamvib
