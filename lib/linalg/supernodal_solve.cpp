#include "linalg/supernodal_solve.hpp"

#include <algorithm>
#include <cstdint>

#include "jamvib/error.hpp"

namespace jamvib::detail {

namespace {

// Four doubles, one AVX register (two SSE2 registers in the default clone).
typedef double Quad __attribute__((vector_size(32)));

// The supernodal layout (CHOLMOD's Core/cholmod_factor.h): supernode s holds the columns
// [super[s], super[s+1]) of L; its row indices are s_[pi[s] .. pi[s+1]) (the first `width`
// of them are its own columns) and its values the column-major rows × width block at
// x[px[s]].
struct Supernodes {
    std::size_t count;
    const int *super, *pi, *px, *rows;
    const double* values;
};

// In-place L y = b and then Lᵀ x = y on X, the right-hand sides interleaved: unknown k's
// V × 4 values are X[k·V .. k·V + V) (Quads). Columns are taken four at a time where a
// supernode is wide enough, so that each row of X below the diagonal block is loaded and
// stored once per four columns of L.
template <int V>
[[gnu::always_inline]] inline void forward(const Supernodes& f, Quad* __restrict X) {
    for (std::size_t s = 0; s < f.count; ++s) {
        const int first = f.super[s], width = f.super[s + 1] - first;
        const int* rows = f.rows + f.pi[s];
        const int height = f.pi[s + 1] - f.pi[s];
        const double* L = f.values + f.px[s];
        Quad* Xs = X + std::size_t(first) * V;
        for (int j = 0; j < width; ++j) {  // the diagonal block
            const double* col = L + std::size_t(j) * std::size_t(height);
            const double inverse = 1.0 / col[j];
            Quad xj[V];
            for (int v = 0; v < V; ++v) xj[v] = Xs[j * V + v] *= inverse;
            for (int i = j + 1; i < width; ++i)
                for (int v = 0; v < V; ++v) Xs[i * V + v] -= col[i] * xj[v];
        }
        int j = 0;
        for (; j + 4 <= width; j += 4) {
            const double* c0 = L + std::size_t(j) * std::size_t(height);
            const double *c1 = c0 + height, *c2 = c1 + height, *c3 = c2 + height;
            Quad x0[V], x1[V], x2[V], x3[V];
            for (int v = 0; v < V; ++v) {
                x0[v] = Xs[j * V + v];
                x1[v] = Xs[(j + 1) * V + v];
                x2[v] = Xs[(j + 2) * V + v];
                x3[v] = Xs[(j + 3) * V + v];
            }
            for (int i = width; i < height; ++i) {
                Quad* row = X + std::size_t(rows[i]) * V;
                const double a0 = c0[i], a1 = c1[i], a2 = c2[i], a3 = c3[i];
                for (int v = 0; v < V; ++v) row[v] -= a0 * x0[v] + a1 * x1[v] + a2 * x2[v] + a3 * x3[v];
            }
        }
        for (; j < width; ++j) {
            const double* c0 = L + std::size_t(j) * std::size_t(height);
            Quad x0[V];
            for (int v = 0; v < V; ++v) x0[v] = Xs[j * V + v];
            for (int i = width; i < height; ++i) {
                Quad* row = X + std::size_t(rows[i]) * V;
                for (int v = 0; v < V; ++v) row[v] -= c0[i] * x0[v];
            }
        }
    }
}

template <int V>
[[gnu::always_inline]] inline void backward(const Supernodes& f, Quad* __restrict X) {
    for (std::size_t s = f.count; s-- > 0;) {
        const int first = f.super[s], width = f.super[s + 1] - first;
        const int* rows = f.rows + f.pi[s];
        const int height = f.pi[s + 1] - f.pi[s];
        const double* L = f.values + f.px[s];
        Quad* Xs = X + std::size_t(first) * V;
        int j = 0;
        for (; j + 4 <= width; j += 4) {
            const double* c0 = L + std::size_t(j) * std::size_t(height);
            const double *c1 = c0 + height, *c2 = c1 + height, *c3 = c2 + height;
            Quad s0[V] = {}, s1[V] = {}, s2[V] = {}, s3[V] = {};
            for (int i = width; i < height; ++i) {
                const Quad* row = X + std::size_t(rows[i]) * V;
                const double a0 = c0[i], a1 = c1[i], a2 = c2[i], a3 = c3[i];
                for (int v = 0; v < V; ++v) {
                    const Quad x = row[v];
                    s0[v] += a0 * x;
                    s1[v] += a1 * x;
                    s2[v] += a2 * x;
                    s3[v] += a3 * x;
                }
            }
            for (int v = 0; v < V; ++v) {
                Xs[j * V + v] -= s0[v];
                Xs[(j + 1) * V + v] -= s1[v];
                Xs[(j + 2) * V + v] -= s2[v];
                Xs[(j + 3) * V + v] -= s3[v];
            }
        }
        for (; j < width; ++j) {
            const double* c0 = L + std::size_t(j) * std::size_t(height);
            Quad s0[V] = {};
            for (int i = width; i < height; ++i) {
                const Quad* row = X + std::size_t(rows[i]) * V;
                for (int v = 0; v < V; ++v) s0[v] += c0[i] * row[v];
            }
            for (int v = 0; v < V; ++v) Xs[j * V + v] -= s0[v];
        }
        for (int jj = width - 1; jj >= 0; --jj) {  // the diagonal block, transposed
            const double* col = L + std::size_t(jj) * std::size_t(height);
            Quad sum[V] = {};
            for (int i = jj + 1; i < width; ++i)
                for (int v = 0; v < V; ++v) sum[v] += col[i] * Xs[i * V + v];
            const double inverse = 1.0 / col[jj];
            for (int v = 0; v < V; ++v) Xs[jj * V + v] = (Xs[jj * V + v] - sum[v]) * inverse;
        }
    }
}

// One group of at most 4·V right-hand sides: permute into the interleaved X (padding with
// zeros), substitute, permute back.
template <int V>
[[gnu::always_inline]] inline void solve_group(const Supernodes& f, const int* perm, const double* signs, std::size_t n,
                                               const double* rhs, double* out, std::size_t cols, Quad* X) {
    constexpr std::size_t width = 4 * V;
    double* x = reinterpret_cast<double*>(X);
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t c = 0; c < width; ++c) x[width * k + c] = c < cols ? rhs[c * n + std::size_t(perm[k])] : 0.0;
    forward<V>(f, X);
    if (signs)
        for (std::size_t k = 0; k < n; ++k)
            for (int v = 0; v < V; ++v) X[k * V + std::size_t(v)] *= signs[k];
    backward<V>(f, X);
    for (std::size_t k = 0; k < n; ++k)
        for (std::size_t c = 0; c < cols; ++c) out[c * n + std::size_t(perm[k])] = x[width * k + c];
}

// An AVX2 + FMA build of the loops and a baseline one, chosen at run time. (Not
// target_clones("arch=haswell"): that clone is taken only on a CPU that *is* Haswell, so
// later AVX2 CPUs would run the baseline build.)
using GroupSolve = void (*)(const Supernodes&, const int*, const double*, std::size_t, const double*, double*,
                            std::size_t, Quad*);
template <int V>
__attribute__((target("avx2,fma"))) void solve_group_avx2(const Supernodes& f, const int* perm, const double* signs,
                                                          std::size_t n, const double* rhs, double* out,
                                                          std::size_t cols, Quad* X) {
    solve_group<V>(f, perm, signs, n, rhs, out, cols, X);
}
template <int V>
void solve_group_baseline(const Supernodes& f, const int* perm, const double* signs, std::size_t n, const double* rhs,
                          double* out, std::size_t cols, Quad* X) {
    solve_group<V>(f, perm, signs, n, rhs, out, cols, X);
}
template <int V>
GroupSolve group_solver() {
    static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return avx2 ? &solve_group_avx2<V> : &solve_group_baseline<V>;
}

}  // namespace

void supernodal_solve(const cholmod_factor& factor, const double* rhs, double* out, std::size_t cols,
                      std::vector<double>& workspace, const double* signs) {
    JAMVIB_ASSERT(factor.is_super && factor.is_ll && factor.itype == CHOLMOD_INT && factor.xtype == CHOLMOD_REAL);
    const Supernodes f{factor.nsuper,
                       static_cast<const int*>(factor.super),
                       static_cast<const int*>(factor.pi),
                       static_cast<const int*>(factor.px),
                       static_cast<const int*>(factor.s),
                       static_cast<const double*>(factor.x)};
    const std::size_t n = factor.n;
    const int* perm = static_cast<const int*>(factor.Perm);
    // Groups of 8 (each factor entry then serves 8 columns); a remainder of up to 4 as one
    // group of 4. The Quads need 32-byte alignment: the workspace is over-allocated by 3.
    const std::size_t group = cols > 4 ? 8 : 4;
    workspace.resize(n * group + 3);
    const auto address = reinterpret_cast<std::uintptr_t>(workspace.data());
    Quad* X = reinterpret_cast<Quad*>(workspace.data() + ((32 - address % 32) % 32) / sizeof(double));
    for (std::size_t c = 0; c < cols;) {
        const std::size_t left = cols - c;
        if (left > 4) {
            const std::size_t take = std::min<std::size_t>(left, 8);
            group_solver<2>()(f, perm, signs, n, rhs + c * n, out + c * n, take, X);
            c += take;
        } else {
            group_solver<1>()(f, perm, signs, n, rhs + c * n, out + c * n, left, X);
            c += left;
        }
    }
}

}  // namespace jamvib::detail
