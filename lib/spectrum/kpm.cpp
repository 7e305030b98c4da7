// The kernel polynomial method for D(ω): Chebyshev moments of K from distributed PETSc
// matrix-vector products, Jackson damping, exact bin integrals in θ = arccos x.
#include "jamvib/kpm.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/random_stream.hpp"
#include "hessian/hessian_petsc.hpp"
#include "hessian/slab_placement.hpp"
#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"
#include "spectrum/stochastic_probes.hpp"

namespace jamvib {

namespace {

using detail::splitmix64;

// ±1 for (seed, probe, disk, component): the probe depends on the disk, not on the rank
// that owns its row or on the spatial renumbering of the rows.
double rademacher(std::uint64_t seed, std::size_t probe, std::uint32_t disk, int component) {
    const std::uint64_t h = splitmix64(splitmix64(splitmix64(seed) ^ std::uint64_t(probe))
                                       ^ (2 * std::uint64_t(disk) + std::uint64_t(component)));
    return (h >> 63) ? 1.0 : -1.0;
}

// Jackson damping factors g_n, n = 0..M−1 (g_0 = 1): the kernel is positive, so the damped
// density is ≥ 0 up to the probes' noise, and it resolves π/M in θ.
std::vector<double> jackson(std::size_t m) {
    std::vector<double> g(m);
    const double q = std::numbers::pi / double(m + 1);
    for (std::size_t n = 0; n < m; ++n)
        g[n] = (double(m - n + 1) * std::cos(q * double(n)) + std::sin(q * double(n)) / std::tan(q)) / double(m + 1);
    return g;
}

// θ of the ω edge: x = ω²/a − 1 clamped to [−1, 1].
double theta_of(double omega, double a) { return std::acos(std::clamp(omega * omega / a - 1.0, -1.0, 1.0)); }

// F(θ) = (1/π)[g_0 μ_0 θ + 2 Σ_{n≥1} g_n μ_n sin(nθ)/n]: ∫ρ dx between two x is the
// difference of F at their θ.
double primitive(const std::vector<double>& mu, const std::vector<double>& g, double theta) {
    double s = g[0] * mu[0] * theta;
    for (std::size_t n = 1; n < mu.size(); ++n) s += 2.0 * g[n] * mu[n] * std::sin(double(n) * theta) / double(n);
    return s / std::numbers::pi;
}

// One packing's bin densities on the edges from moments mu.
std::vector<double> bin_density(const std::vector<double>& mu, const std::vector<double>& g, double a,
                                const std::vector<double>& edges) {
    std::vector<double> d(edges.size() - 1);
    double lo = primitive(mu, g, theta_of(edges[0], a));
    for (std::size_t b = 0; b + 1 < edges.size(); ++b) {
        const double hi = primitive(mu, g, theta_of(edges[b + 1], a));
        d[b] = (lo - hi) / (edges[b + 1] - edges[b]);  // θ decreases as ω grows
        lo = hi;
    }
    return d;
}

bool is_slq(const KpmMoments& k) { return k.method == StochasticDosMethod::slq; }

// ω of a Gauss node: θ ≥ 0 up to rounding (Ritz values lie in the spectrum's hull).
double node_omega(double theta) { return std::sqrt(std::max(0.0, theta)); }

// One probe's quadrature weight per bin [e_b, e_{b+1}) (the last closed), over the bin width.
std::vector<double> node_density(const double* theta, const double* tau, std::size_t count,
                                 const std::vector<double>& edges) {
    std::vector<double> d(edges.size() - 1, 0.0);
    for (std::size_t j = 0; j < count; ++j) {
        const double w = node_omega(theta[j]);
        if (tau[j] == 0 || w < edges.front() || w > edges.back()) continue;
        std::size_t b = std::size_t(std::upper_bound(edges.begin(), edges.end(), w) - edges.begin());
        b = std::min(b, edges.size() - 1) - 1;
        d[b] += tau[j];
    }
    for (std::size_t b = 0; b < d.size(); ++b) d[b] /= edges[b + 1] - edges[b];
    return d;
}

// Probe p's density on the edges: its damped moments (kpm) or its nodes (slq).
std::vector<double> probe_density(const KpmMoments& k, std::size_t p, const std::vector<double>& g,
                                  const std::vector<double>& edges) {
    if (is_slq(k)) {
        const std::size_t s = k.nodes.size() / k.probe_weights.size();
        return node_density(k.nodes.data() + p * s, k.node_weights.data() + p * s, s, edges);
    }
    const std::size_t m = k.moments.size();
    const std::vector<double> mu(k.probe_moments.begin() + std::ptrdiff_t(p * m),
                                 k.probe_moments.begin() + std::ptrdiff_t((p + 1) * m));
    return bin_density(mu, g, k.scale, edges);
}

struct ProbeDensities {
    std::vector<double> mean, error;
};

// The probe-weighted density of one packing and its standard error over the probes.
ProbeDensities packing_density(const KpmMoments& k, const std::vector<double>& edges) {
    const std::size_t m = k.moments.size(), r = k.probe_weights.size(), nb = edges.size() - 1;
    const std::vector<double> g = jackson(m);
    double wsum = 0;
    for (double w : k.probe_weights) wsum += w;
    std::vector<std::vector<double>> per_probe;
    ProbeDensities out;
    if (is_slq(k)) {
        out.mean.assign(nb, 0.0);
        for (std::size_t p = 0; p < r; ++p) {
            per_probe.push_back(probe_density(k, p, g, edges));
            for (std::size_t b = 0; b < nb; ++b) out.mean[b] += k.probe_weights[p] / wsum * per_probe.back()[b];
        }
    } else {
        out.mean = bin_density(k.moments, g, k.scale, edges);
    }
    out.error.assign(nb, r >= 2 ? 0.0 : std::numeric_limits<double>::quiet_NaN());
    if (r < 2) return out;
    for (std::size_t p = 0; p < r; ++p) {
        const std::vector<double> d = is_slq(k) ? per_probe[p] : probe_density(k, p, g, edges);
        const double w = k.probe_weights[p] / wsum;
        for (std::size_t b = 0; b < nb; ++b) out.error[b] += w * w * (d[b] - out.mean[b]) * (d[b] - out.mean[b]);
    }
    for (double& e : out.error) e = std::sqrt(e * double(r) / double(r - 1));
    return out;
}

// slq: the probe-weighted Σ τ_j f(θ_j) over every node.
template <class F>
double node_average(const KpmMoments& k, F f) {
    const std::size_t r = k.probe_weights.size(), s = k.nodes.size() / r;
    double sum = 0, wsum = 0;
    for (std::size_t p = 0; p < r; ++p) {
        double q = 0;
        for (std::size_t j = 0; j < s; ++j) q += k.node_weights[p * s + j] * f(k.nodes[p * s + j]);
        sum += k.probe_weights[p] * q;
        wsum += k.probe_weights[p];
    }
    return sum / wsum;
}

}  // namespace

namespace detail {

namespace {

/// The options' checks (input errors naming \p who and the value).
void verify_options(const KpmOptions& o, const std::string& w) {
    JAMVIB_VERIFY(o.moments >= 2 && o.moments % 2 == 0 && o.moments <= 1'000'000,
                  w + ": moments must be even, 2 .. 1e6, got " + std::to_string(o.moments));
    JAMVIB_VERIFY(o.probes >= 1 && o.probes <= 100'000,
                  w + ": probes must be 1 .. 1e5, got " + std::to_string(o.probes));
    JAMVIB_VERIFY(std::isfinite(o.margin) && o.margin > 0 && o.margin <= 1,
                  w + ": margin must be in (0, 1], got " + format_number(o.margin));
    JAMVIB_VERIFY(Session::active(), w + ": the density of states from matrix-vector products needs a jamvib::Session");
}

/// The operator of an assembled K: its translations and dimension, checked.
StochasticOperator complete(DistributedHessian hessian, const std::string& w) {
    StochasticOperator op;
    op.hessian = std::move(hessian);
    op.translations = translation_vectors(op.hessian);
    const std::int64_t dofs = 2 * op.hessian.layout.n_blocks - std::int64_t(op.translations.size());
    JAMVIB_VERIFY(dofs > 0, w + ": the packing has no non-trivial degrees of freedom (every disk a rattler or fixed)");
    op.dimension = std::size_t(dofs);
    JAMVIB_VERIFY(std::isfinite(op.hessian.gershgorin_bound) && op.hessian.gershgorin_bound > 0,
                  w + ": the dynamical matrix has no positive bound on its spectrum (no contacts?)");
    return op;
}

}  // namespace

StochasticOperator stochastic_operator(const Packing& packing, const PairLaw& law, const KpmOptions& o,
                                       const char* who) {
    verify_options(o, who);
    return complete(assemble_hessian(packing, law, o.hessian, o.distributed ? PETSC_COMM_WORLD : PETSC_COMM_SELF), who);
}

StochasticOperator stochastic_operator(const PackingSlab& slab, const PairLaw& law, const KpmOptions& o,
                                       const char* who, const std::string& source) {
    verify_options(o, who);
    JAMVIB_VERIFY(o.distributed, std::string(who) + ": a packing held in parts is solved over the ranks (distributed)");
    return complete(assemble_placed(place_slab(slab, source, PETSC_COMM_WORLD), law, o.hessian, PETSC_COMM_WORLD), who);
}

double dot(Vec x, Vec y) {
    PetscScalar v = 0;
    JAMVIB_PETSC(VecDot(x, y, &v));
    return double(v);
}

void project_translations(Vec v, const StochasticOperator& op) {
    for (const petsc::VecHandle& t : op.translations) JAMVIB_PETSC(VecAXPY(v, -dot(t.get(), v), t.get()));
}

void fill_probe(Vec v, const StochasticOperator& op, std::uint64_t seed, std::size_t probe) {
    const DofLayout& L = op.hessian.layout;
    PetscScalar* a = nullptr;
    JAMVIB_PETSC(VecGetArray(v, &a));
    for (std::int64_t b = 0; b < L.local_blocks(); ++b) {
        const std::uint32_t disk = L.owned_disks[std::size_t(b)];
        for (int c = 0; c < 2; ++c) a[2 * b + c] = rademacher(seed, probe, disk, c);
    }
    JAMVIB_PETSC(VecRestoreArray(v, &a));
    project_translations(v, op);
}

}  // namespace detail

std::string to_string(StochasticDosMethod method) { return method == StochasticDosMethod::slq ? "slq" : "kpm"; }

KpmMoments stochastic_dos(const Packing& packing, const PairLaw& law, const KpmOptions& options) {
    return options.method == StochasticDosMethod::slq ? slq_quadrature(packing, law, options)
                                                      : kpm_moments(packing, law, options);
}

KpmMoments stochastic_dos(const PackingSlab& slab, const PairLaw& law, const KpmOptions& options,
                          const std::string& source) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool slq = options.method == StochasticDosMethod::slq;
    const detail::StochasticOperator op = detail::stochastic_operator(slab, law, options, slq ? "slq" : "kpm", source);
    KpmMoments out = slq ? detail::slq_quadrature(op, options) : detail::kpm_moments(op, options);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

KpmMoments kpm_moments(const Packing& packing, const PairLaw& law, const KpmOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    KpmMoments out = detail::kpm_moments(detail::stochastic_operator(packing, law, o, "kpm"), o);
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

KpmMoments detail::kpm_moments(const StochasticOperator& op, const KpmOptions& o) {
    const detail::DistributedHessian& H = op.hessian;
    KpmMoments out;
    out.dimension = op.dimension;
    out.k_bound = H.gershgorin_bound;
    const double a = 0.5 * (1.0 + o.margin) * out.k_bound;
    out.scale = a;
    const std::size_t m = o.moments;
    out.moments.assign(m, 0.0);
    out.probe_moments.assign(o.probes * m, 0.0);
    out.probe_weights.assign(o.probes, 0.0);
    Mat K = H.matrix.get();
    petsc::VecHandle prev, cur, next, product;
    JAMVIB_PETSC(MatCreateVecs(K, prev.out(), nullptr));
    JAMVIB_PETSC(VecDuplicate(prev.get(), cur.out()));
    JAMVIB_PETSC(VecDuplicate(prev.get(), next.out()));
    JAMVIB_PETSC(VecDuplicate(prev.get(), product.out()));
    // next = 2 x(K) cur − prev with x(K) = K/a − 1.
    auto step = [&]() {
        JAMVIB_PETSC(MatMult(K, cur.get(), product.get()));
        JAMVIB_PETSC(VecAXPBYPCZ(next.get(), 2.0 / a, -2.0, 0.0, product.get(), cur.get()));
        JAMVIB_PETSC(VecAXPY(next.get(), -1.0, prev.get()));
        ++out.matvecs;
    };
    using detail::dot;
    double weight_sum = 0;
    for (std::size_t p = 0; p < o.probes; ++p) {
        // φ_0 = r: ±1 per row, the translations projected out.
        detail::fill_probe(prev.get(), op, o.seed, p);
        // φ_1 = x(K) φ_0. The doubling relations μ_2n = 2⟨φ_n, φ_n⟩ − μ_0 and
        // μ_2n+1 = 2⟨φ_n+1, φ_n⟩ − μ_1 give M moments for M/2 products.
        JAMVIB_PETSC(MatMult(K, prev.get(), product.get()));
        JAMVIB_PETSC(VecAXPBYPCZ(cur.get(), 1.0 / a, -1.0, 0.0, product.get(), prev.get()));
        ++out.matvecs;
        double* mu = out.probe_moments.data() + p * m;
        mu[0] = dot(prev.get(), prev.get());
        mu[1] = dot(cur.get(), prev.get());
        for (std::size_t n = 1; n < m / 2; ++n) {
            mu[2 * n] = 2.0 * dot(cur.get(), cur.get()) - mu[0];
            step();
            mu[2 * n + 1] = 2.0 * dot(next.get(), cur.get()) - mu[1];
            std::swap(prev, cur);
            std::swap(cur, next);
        }
        const double w = mu[0];
        out.probe_weights[p] = w;
        weight_sum += w;
        for (std::size_t n = 0; n < m; ++n) {
            out.moments[n] += mu[n];
            mu[n] /= w;
        }
    }
    for (double& x : out.moments) x /= weight_sum;
    return out;
}

KpmDensity kpm_density(const std::vector<const KpmMoments*>& packings, const std::vector<double>& edges) {
    JAMVIB_VERIFY(!packings.empty(), "kpm: no packings to average");
    JAMVIB_VERIFY(edges.size() >= 2, "kpm: need at least two bin edges");
    for (std::size_t b = 0; b < edges.size(); ++b)
        JAMVIB_VERIFY(std::isfinite(edges[b]) && edges[b] >= 0 && (b == 0 || edges[b] > edges[b - 1]),
                      "kpm: bin edges must be finite, >= 0 and ascending");
    KpmDensity out;
    out.edges = edges;
    const std::size_t nb = edges.size() - 1;
    out.density.assign(nb, 0.0);
    out.error.assign(nb, 0.0);
    const double share = 1.0 / double(packings.size());
    for (const KpmMoments* k : packings) {
        JAMVIB_VERIFY(k && k->moments.size() >= 2 && k->scale > 0, "kpm: empty moments");
        const ProbeDensities d = packing_density(*k, edges);
        for (std::size_t b = 0; b < nb; ++b) {
            out.density[b] += share * d.mean[b];
            out.error[b] += share * share * d.error[b] * d.error[b];
        }
        const double res = std::numbers::pi * std::sqrt(0.5 * k->scale) / double(k->moments.size());
        out.resolution = std::max(out.resolution, res);
    }
    for (double& e : out.error) e = std::sqrt(e);
    for (const KpmMoments* k : packings) {
        if (is_slq(*k)) {
            const double res = out.resolution;
            out.zero_weight += share * node_average(*k, [res](double t) { return node_omega(t) < res ? 1.0 : 0.0; });
            continue;
        }
        const std::vector<double> g = jackson(k->moments.size());
        out.zero_weight += share
                           * (primitive(k->moments, g, std::numbers::pi)
                              - primitive(k->moments, g, theta_of(out.resolution, k->scale)));
    }
    return out;
}

double kpm_mean_frequency(const std::vector<const KpmMoments*>& packings) {
    JAMVIB_VERIFY(!packings.empty(), "kpm: no packings to average");
    double mean = 0;
    for (const KpmMoments* k : packings) {
        if (is_slq(*k)) {
            mean += node_average(*k, node_omega) / double(packings.size());
            continue;
        }
        const std::size_t m = k->moments.size(), q = 8 * m;
        const std::vector<double> g = jackson(m);
        double s = 0;
        for (std::size_t i = 0; i < q; ++i) {
            const double theta = std::numbers::pi * (double(i) + 0.5) / double(q);
            double series = g[0] * k->moments[0];
            for (std::size_t n = 1; n < m; ++n) series += 2.0 * g[n] * k->moments[n] * std::cos(double(n) * theta);
            s += std::sqrt(std::max(0.0, k->scale * (1.0 + std::cos(theta)))) * series;
        }
        mean += s / double(q) / double(packings.size());
    }
    return mean;
}

double kpm_omega_limit(const std::vector<const KpmMoments*>& packings) {
    double hi = 0;
    for (const KpmMoments* k : packings)
        hi = std::max(hi, is_slq(*k) ? std::sqrt(k->lanczos_bound) : std::sqrt(2.0 * k->scale));
    return hi;
}

void write_kpm_moments(const std::string& path, const KpmMoments& k) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.make_group("/kpm");
        const hsize_t m = k.moments.size(), r = k.probe_weights.size();
        f.write("/kpm/moments", k.moments, {m}, h5md::unit::dimensionless);
        f.write("/kpm/probe_moments", k.probe_moments, {r, m}, h5md::unit::dimensionless);
        f.write("/kpm/probe_weights", k.probe_weights, {r}, h5md::unit::dimensionless);
        f.write_attribute("/kpm", "scale", k.scale);
        f.write_attribute("/kpm", "k_bound", k.k_bound);
        f.write_attribute("/kpm", "dimension", std::int64_t(k.dimension));
        f.write_attribute("/kpm", "matvecs", std::int64_t(k.matvecs));
        f.write_attribute("/kpm", "seconds", k.seconds);
        f.write_attribute("/kpm", "method", to_string(k.method));
        f.write_attribute("/kpm", "kernel", std::string(is_slq(k) ? "gauss" : "jackson"));
        if (is_slq(k)) {
            const hsize_t s = r ? k.nodes.size() / r : 0;
            f.write("/kpm/nodes", k.nodes, {r, s});
            f.write("/kpm/node_weights", k.node_weights, {r, s});
            f.write_attribute("/kpm", "lanczos_bound", k.lanczos_bound);
        }
        f.close();
    }
    out.commit();
}

KpmMoments read_kpm_moments(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    JAMVIB_VERIFY(f.exists("/kpm/moments") && f.exists("/kpm/probe_moments") && f.exists("/kpm/probe_weights"),
                  path + ": not a KPM moments file (no /kpm/moments, probe_moments, probe_weights)");
    KpmMoments k;
    k.moments = f.read_double("/kpm/moments");
    std::vector<hsize_t> dims;
    k.probe_moments = f.read_double("/kpm/probe_moments", &dims);
    k.probe_weights = f.read_double("/kpm/probe_weights");
    k.scale = f.read_attribute_double("/kpm", "scale");
    k.k_bound = f.read_attribute_double("/kpm", "k_bound");
    k.dimension = std::size_t(f.read_attribute_int64("/kpm", "dimension"));
    k.matvecs = std::size_t(f.read_attribute_int64("/kpm", "matvecs"));
    k.seconds = f.read_attribute_double("/kpm", "seconds");
    const std::size_t m = k.moments.size(), r = k.probe_weights.size();
    JAMVIB_VERIFY(m >= 2 && r >= 1 && dims.size() == 2 && dims[0] == r && dims[1] == m,
                  path + ": /kpm/probe_moments must be [probes, moments] = [" + std::to_string(r) + ", "
                      + std::to_string(m) + "]");
    JAMVIB_VERIFY(std::isfinite(k.scale) && k.scale > 0, path + ": /kpm@scale must be positive");
    for (double w : k.probe_weights)
        JAMVIB_VERIFY(std::isfinite(w) && w > 0, path + ": /kpm/probe_weights must be positive");
    for (double x : k.moments) JAMVIB_VERIFY(std::isfinite(x), path + ": /kpm/moments holds a non-finite value");
    const std::string method = f.has_attribute("/kpm", "method") ? f.read_attribute_string("/kpm", "method") : "kpm";
    JAMVIB_VERIFY(method == "kpm" || method == "slq", path + ": /kpm@method must be kpm or slq, got '" + method + "'");
    if (method == "slq") {
        k.method = StochasticDosMethod::slq;
        JAMVIB_VERIFY(f.exists("/kpm/nodes") && f.exists("/kpm/node_weights"),
                      path + ": an slq file needs /kpm/nodes and /kpm/node_weights");
        std::vector<hsize_t> nd, wd;
        k.nodes = f.read_double("/kpm/nodes", &nd);
        k.node_weights = f.read_double("/kpm/node_weights", &wd);
        JAMVIB_VERIFY(
            nd.size() == 2 && nd[0] == r && nd[1] >= 1 && wd == nd,
            path + ": /kpm/nodes and /kpm/node_weights must both be [probes = " + std::to_string(r) + ", steps]");
        for (std::size_t i = 0; i < k.nodes.size(); ++i)
            JAMVIB_VERIFY(std::isfinite(k.nodes[i]) && std::isfinite(k.node_weights[i]) && k.node_weights[i] >= 0,
                          path + ": /kpm/nodes or node_weights holds a non-finite or negative value");
        k.lanczos_bound = f.read_attribute_double("/kpm", "lanczos_bound");
        JAMVIB_VERIFY(std::isfinite(k.lanczos_bound) && k.lanczos_bound > 0,
                      path + ": /kpm@lanczos_bound must be positive");
    }
    return k;
}

}  // namespace jamvib
