// Stochastic Lanczos quadrature for D(ω): per probe, moments/2 Lanczos steps on K and the Gauss
// quadrature of the probe's spectral measure from the tridiagonal's eigenpairs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "jamvib/error.hpp"
#include "jamvib/kpm.hpp"
#include "linalg/blas_lapack.hpp"
#include "spectrum/stochastic_probes.hpp"

namespace jamvib {

namespace {

// Gauss nodes (ascending) and weights of the Lanczos tridiagonal T (diagonal alpha,
// off-diagonal beta[0 .. s − 2]), and the residual norm β_s |s_{s,max}| of the top Ritz value.
struct Quadrature {
    std::vector<double> nodes, weights;
    double top_residual = 0;
};

Quadrature gauss_quadrature(std::vector<double> alpha, std::vector<double> beta, double beta_last) {
    const int n = int(alpha.size());
    Quadrature q;
    std::vector<double> z(std::size_t(n) * std::size_t(n)), work(std::size_t(std::max(1, 2 * n - 2)));
    int info = 0;
    beta.resize(std::size_t(std::max(1, n)));
    dstev_("V", &n, alpha.data(), beta.data(), z.data(), &n, work.data(), &info);
    if (info != 0) throw Error(ErrorKind::external, "slq: LAPACK dstev failed (info " + std::to_string(info) + ")");
    q.nodes = alpha;
    q.weights.resize(std::size_t(n));
    for (int j = 0; j < n; ++j)
        q.weights[std::size_t(j)] = z[std::size_t(j) * std::size_t(n)] * z[std::size_t(j) * std::size_t(n)];
    q.top_residual = beta_last * std::abs(z[std::size_t(n - 1) * std::size_t(n) + std::size_t(n - 1)]);
    return q;
}

}  // namespace

KpmMoments slq_quadrature(const Packing& packing, const PairLaw& law, const KpmOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    KpmMoments out = detail::slq_quadrature(detail::stochastic_operator(packing, law, o, "slq"), o);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

KpmMoments detail::slq_quadrature(const StochasticOperator& op, const KpmOptions& o) {
    using detail::dot;
    KpmMoments out;
    out.method = StochasticDosMethod::slq;
    out.dimension = op.dimension;
    out.k_bound = op.hessian.gershgorin_bound;
    // The Chebyshev moments of the quadrature measure use KPM's map, so that they stay in
    // [−1, 1] whatever the nodes (every Ritz value lies below the Gershgorin bound).
    const double a = 0.5 * (1.0 + o.margin) * out.k_bound;
    out.scale = a;
    const std::size_t m = o.moments, steps = std::min<std::size_t>(m / 2, op.dimension);
    out.moments.assign(m, 0.0);
    out.probe_moments.assign(o.probes * m, 0.0);
    out.probe_weights.assign(o.probes, 0.0);
    out.nodes.assign(o.probes * steps, 0.0);
    out.node_weights.assign(o.probes * steps, 0.0);
    Mat K = op.hessian.matrix.get();
    petsc::VecHandle prev, cur, w;
    JAMVIB_PETSC(MatCreateVecs(K, cur.out(), nullptr));
    JAMVIB_PETSC(VecDuplicate(cur.get(), prev.out()));
    JAMVIB_PETSC(VecDuplicate(cur.get(), w.out()));
    double weight_sum = 0;
    for (std::size_t p = 0; p < o.probes; ++p) {
        detail::fill_probe(cur.get(), op, o.seed, p);
        const double r2 = dot(cur.get(), cur.get());
        JAMVIB_VERIFY(r2 > 0, "slq: probe " + std::to_string(p) + " vanishes after the translations are projected out");
        JAMVIB_PETSC(VecScale(cur.get(), 1.0 / std::sqrt(r2)));
        JAMVIB_PETSC(VecSet(prev.get(), 0.0));
        std::vector<double> alpha, beta;
        double beta_prev = 0, beta_last = 0, scale = 0;
        for (std::size_t j = 0; j < steps; ++j) {
            JAMVIB_PETSC(MatMult(K, cur.get(), w.get()));
            ++out.matvecs;
            const double aj = dot(cur.get(), w.get());
            JAMVIB_PETSC(VecAXPBYPCZ(w.get(), -aj, -beta_prev, 1.0, cur.get(), prev.get()));
            // K t = 0 exactly, but rounding lets the translations back in: remove them, and
            // repeat the projection on q_j once (local reorthogonalization, one dot).
            detail::project_translations(w.get(), op);
            const double c = dot(cur.get(), w.get());
            JAMVIB_PETSC(VecAXPY(w.get(), -c, cur.get()));
            alpha.push_back(aj + c);
            scale = std::max(scale, std::abs(aj + c) + beta_prev);
            const double bj = std::sqrt(dot(w.get(), w.get()));
            beta_last = bj;
            // An invariant subspace (a probe that excites few modes): the quadrature is exact.
            if (bj <= 1e-12 * scale) break;
            if (j + 1 == steps) break;
            beta.push_back(bj);
            std::swap(prev, cur);
            std::swap(cur, w);
            JAMVIB_PETSC(VecScale(cur.get(), 1.0 / bj));
            beta_prev = bj;
        }
        const Quadrature q = gauss_quadrature(alpha, beta, beta_last);
        out.lanczos_bound = std::max(out.lanczos_bound, q.nodes.back() + q.top_residual);
        double* mu = out.probe_moments.data() + p * m;
        for (std::size_t j = 0; j < q.nodes.size(); ++j) {
            out.nodes[p * steps + j] = q.nodes[j];
            out.node_weights[p * steps + j] = q.weights[j];
            // T_n(x) = cos(n arccos x) at the node's x = θ/a − 1.
            const double phi = std::acos(std::clamp(q.nodes[j] / a - 1.0, -1.0, 1.0));
            for (std::size_t n = 0; n < m; ++n) mu[n] += q.weights[j] * std::cos(double(n) * phi);
        }
        out.probe_weights[p] = r2;
        weight_sum += r2;
        for (std::size_t n = 0; n < m; ++n) out.moments[n] += r2 * mu[n];
    }
    for (double& x : out.moments) x /= weight_sum;
    return out;
}

}  // namespace jamvib
