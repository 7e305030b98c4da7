// Dense eigen-decomposition of the dynamical matrix with LAPACK dsyevd (OpenBLAS).
#include <algorithm>
#include <cmath>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"

extern "C" void dsyevd_(const char* jobz, const char* uplo, const int* n, double* a, const int* lda, double* w,
                        double* work, const int* lwork, int* iwork, const int* liwork, int* info);

namespace jamvib {

SolverKind parse_solver(const std::string& text, const std::string& what) {
    if (text == "auto") return SolverKind::automatic;
    if (text == "dense") return SolverKind::dense;
    if (text == "slepc" || text == "shift-invert") return SolverKind::shift_invert;
    if (text == "slicing") return SolverKind::slicing;
    input_error(what + ": expected auto, dense, slepc (shift-invert) or slicing, got '" + text + "'");
}

std::string to_string(SolverKind kind) {
    switch (kind) {
        case SolverKind::automatic: return "auto";
        case SolverKind::dense: return "dense";
        case SolverKind::shift_invert: return "shift-invert";
        case SolverKind::slicing: return "slicing";
    }
    return "?";
}

Spectrum dense_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    const std::size_t n = packing.size();
    // Degrees of freedom: mobile non-rattlers.
    std::vector<int> dof(2 * n, -1);
    int m = 0;
    bool any_fixed = false;
    std::size_t n_rattlers = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const bool fixed = packing.fixed.size() == n && packing.fixed[i];
        const bool rattler = packing.rattler.size() == n && packing.rattler[i];
        any_fixed = any_fixed || fixed;
        n_rattlers += rattler ? 1 : 0;
        if (fixed || rattler) continue;
        dof[2 * i] = m++;
        dof[2 * i + 1] = m++;
    }
    Spectrum s;
    s.n = n;
    s.n_rattlers = n_rattlers;
    s.solver = "dense";
    if (m == 0) return s;
    JAMVIB_VERIFY(m <= 40000, "modes: dense solver limited to 20000 mobile disks; use --solver slepc");
    std::vector<double> a(std::size_t(m) * std::size_t(m), 0.0);
    for (const Triplet& t : hessian_triplets(packing, law, request.hessian)) {
        const int r = dof[t.row], c = dof[t.col];
        if (r >= 0 && c >= 0) a[std::size_t(c) * std::size_t(m) + std::size_t(r)] += t.value;
    }
    // Gershgorin bound on k_max, used to scale zero thresholds and the translation shift.
    double bound = 0.0;
    for (int r = 0; r < m; ++r) {
        double row = 0.0;
        for (int c = 0; c < m; ++c) row += std::abs(a[std::size_t(c) * std::size_t(m) + std::size_t(r)]);
        bound = std::max(bound, row);
    }
    // Rigid translations of a periodic box with no fixed disks: t_x ∝ √m_i x̂ over mobile
    // non-rattlers. K t = 0 exactly, so K + s T Tᵀ moves them to s > k_max, where they are
    // identified by construction instead of by a threshold.
    const bool translations = packing.box.periodic && !any_fixed;
    const double shift = 2.0 * bound + 1.0;
    std::vector<std::vector<double>> trans;
    if (translations) {
        for (int d = 0; d < 2; ++d) {
            std::vector<double> t(std::size_t(m), 0.0);
            double norm = 0.0;
            for (std::size_t i = 0; i < n; ++i) {
                if (dof[2 * i] < 0) continue;
                const double w = request.hessian.mass_weighted ? std::sqrt(packing.mass[i]) : 1.0;
                t[std::size_t(dof[2 * i + d])] = w;
                norm += w * w;
            }
            for (double& v : t) v /= std::sqrt(norm);
            trans.push_back(std::move(t));
        }
        for (const auto& t : trans)
            for (int c = 0; c < m; ++c)
                for (int r = 0; r < m; ++r)
                    a[std::size_t(c) * std::size_t(m) + std::size_t(r)] += shift * t[std::size_t(r)] * t[std::size_t(c)];
    }
    const std::vector<double> original = a;  // for residuals
    std::vector<double> w(static_cast<std::size_t>(m));
    const char jobz = 'V', uplo = 'L';
    int info = 0, lwork = -1, liwork = -1, iwork_query = 0;
    double work_query = 0;
    dsyevd_(&jobz, &uplo, &m, a.data(), &m, w.data(), &work_query, &lwork, &iwork_query, &liwork, &info);
    lwork = int(work_query);
    liwork = iwork_query;
    std::vector<double> work(std::size_t(std::max(1, lwork)));
    std::vector<int> iwork(std::size_t(std::max(1, liwork)));
    dsyevd_(&jobz, &uplo, &m, a.data(), &m, w.data(), work.data(), &lwork, iwork.data(), &liwork, &info);
    if (info != 0) numerical_error("modes: LAPACK dsyevd failed with info = " + std::to_string(info));

    const int keep = translations ? m - 2 : m;
    s.n_zero_removed = translations ? 2 : 0;
    s.k_max = keep > 0 ? w[std::size_t(keep - 1)] : 0.0;
    s.zero_threshold = 1e-10 * std::max(s.k_max, 1e-300);
    int first = 0, last = keep;  // [first, last)
    if (request.which == SpectrumRequest::Which::lowest) last = std::min<int>(keep, int(request.count));
    
    for (int k = first; k < last; ++k) {
        const double lambda = w[std::size_t(k)];
        const double omega = lambda >= 0 ? std::sqrt(lambda) : -std::sqrt(-lambda);
        if (request.which == SpectrumRequest::Which::range && (omega < request.omega_min || omega > request.omega_max))
            continue;
        if (std::abs(lambda) < s.zero_threshold) ++s.n_zero_unexpected;
        const double* v = a.data() + std::size_t(k) * std::size_t(m);
        // Residual with the undeflated operator K (translations are orthogonal to v).
        double res = 0.0;
        for (int r = 0; r < m; ++r) {
            double acc = 0.0;
            for (int c = 0; c < m; ++c) acc += original[std::size_t(c) * std::size_t(m) + std::size_t(r)] * v[c];
            res += (acc - lambda * v[r]) * (acc - lambda * v[r]);
        }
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
    return s;
}

Spectrum compute_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    // The SLEPc solvers register here as they are added; the dense route serves all sizes
    // for which it fits in memory.
    return dense_spectrum(packing, law, request);
}

}  // namespace jamvib
