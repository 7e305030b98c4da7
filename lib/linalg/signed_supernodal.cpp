#include "linalg/signed_supernodal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "jamvib/error.hpp"
#include "linalg/blas_lapack.hpp"

namespace jamvib::detail {

namespace {

// C −= W Bᵀ for the m × k block W and the n × k block B (column-major, leading dimensions
// ldw, ldb, ldc) through BLAS.
void subtract_product(int m, int n, int k, const double* w, int ldw, const double* b, int ldb, double* c, int ldc) {
    const char no = 'N', yes = 'T';
    const double minus_one = -1.0, one = 1.0;
    dgemm_(&no, &yes, &m, &n, &k, &minus_one, w, &ldw, b, &ldb, &one, c, &ldc);
}

// Swaps columns (and rows) j < p of the symmetric block B in place, of which the lower
// triangle of the diagonal block and the rows below it are stored (nsrow × nscol, column-major):
// the columns before j (already factored) swap their rows j and p.
void swap_symmetric(double* B, int nsrow, int j, int p) {
    const auto at = [&](int i, int c) -> double& { return B[std::size_t(c) * std::size_t(nsrow) + std::size_t(i)]; };
    for (int c = 0; c < j; ++c) std::swap(at(j, c), at(p, c));
    std::swap(at(j, j), at(p, p));
    for (int i = j + 1; i < p; ++i) std::swap(at(i, j), at(p, i));
    for (int i = p + 1; i < nsrow; ++i) std::swap(at(i, j), at(i, p));
}

// Factors the dense nsrow × nscol block B of one supernode in place (its first nscol rows the
// diagonal block), right-looking: at column j the remaining column of largest |diagonal| is
// swapped in (order[j] records which, as a local column index), then d_j = b_jj, s_j =
// sign d_j, l_jj = √|d_j|, l_ij = b_ij s_j / l_jj, and b_ik −= l_ij s_j l_kj for the later
// columns k. The pivoting keeps to the supernode (its columns share one row structure, so the
// symbolic factor stands) and to 1 × 1 pivots. Returns false at the first |d_j| ≤ floor.
bool factor_block(double* B, int nsrow, int nscol, double* signs, int* order, double floor, SignedFactorization& out,
                  double max_diagonal) {
    const auto column = [&](int c) { return B + std::size_t(c) * std::size_t(nsrow); };
    for (int j = 0; j < nscol; ++j) order[j] = j;
    for (int j = 0; j < nscol; ++j) {
        int p = j;
        for (int k = j + 1; k < nscol; ++k)
            if (std::abs(column(k)[k]) > std::abs(column(p)[p])) p = k;
        if (p != j) {
            swap_symmetric(B, nsrow, j, p);
            std::swap(order[j], order[p]);
        }
        double* cj = column(j);
        const double d = cj[j];
        out.smallest_pivot = std::min(out.smallest_pivot, std::abs(d) / max_diagonal);
        if (!(std::abs(d) > floor)) return false;
        const double s = d < 0 ? -1.0 : 1.0, l = std::sqrt(std::abs(d)), scale = s / l;
        out.negative += d < 0 ? 1 : 0;
        signs[j] = s;
        cj[j] = l;
        for (int i = j + 1; i < nsrow; ++i) cj[i] *= scale;
        for (int k = j + 1; k < nscol; ++k) {
            double* __restrict ck = column(k);
            const double* __restrict lj = cj;
            const double f = lj[k] * s;
#pragma omp simd
            for (int i = k; i < nsrow; ++i) ck[i] -= lj[i] * f;
        }
    }
    return true;
}

}  // namespace

PermutedLower permuted_lower(std::size_t n, const int* starts, const int* rows, const double* values, const int* perm) {
    std::vector<int> inverse(n);
    for (std::size_t k = 0; k < n; ++k) inverse[std::size_t(perm[k])] = int(k);
    PermutedLower out;
    out.starts.assign(n + 1, 0);
    for (std::size_t c = 0; c < n; ++c)
        for (int e = starts[c]; e < starts[c + 1]; ++e)
            ++out.starts[std::size_t(std::min(inverse[std::size_t(rows[e])], inverse[c])) + 1];
    for (std::size_t k = 0; k < n; ++k) out.starts[k + 1] += out.starts[k];
    const auto entries = std::size_t(out.starts[n]);
    out.rows.resize(entries);
    out.values.resize(entries);
    std::vector<int> fill(out.starts.begin(), out.starts.end() - 1);
    for (std::size_t c = 0; c < n; ++c)
        for (int e = starts[c]; e < starts[c + 1]; ++e) {
            const int pr = inverse[std::size_t(rows[e])], pc = inverse[c];
            const auto at = std::size_t(fill[std::size_t(std::min(pr, pc))]++);
            out.rows[at] = std::max(pr, pc);
            out.values[at] = values[e];
        }
    return out;
}

SignedFactorization signed_supernodal_factorize(const cholmod_factor& f, const PermutedLower& a,
                                                SignedFactor& out_factor, double floor) {
    JAMVIB_ASSERT(f.is_super && f.itype == CHOLMOD_INT && a.starts.size() == f.n + 1);
    const auto n = std::size_t(f.n);
    const auto count = std::size_t(f.nsuper);
    const int* super = static_cast<const int*>(f.super);
    const int* pi = static_cast<const int*>(f.pi);
    const int* px = static_cast<const int*>(f.px);
    std::vector<double>& values = out_factor.values;
    std::vector<double>& signs = out_factor.signs;
    values.assign(std::size_t(f.xsize), 0.0);
    signs.assign(n, 1.0);
    const int* cholmod_perm = static_cast<const int*>(f.Perm);
    out_factor.perm.assign(cholmod_perm, cholmod_perm + n);
    out_factor.rows.assign(static_cast<const int*>(f.s), static_cast<const int*>(f.s) + f.ssize);
    int* s_rows = out_factor.rows.data();

    SignedFactorization out;
    out.smallest_pivot = std::numeric_limits<double>::infinity();
    double max_diagonal = 0.0;
    for (std::size_t k = 0; k < n; ++k)
        for (int e = a.starts[k]; e < a.starts[k + 1]; ++e)
            if (std::size_t(a.rows[std::size_t(e)]) == k)
                max_diagonal = std::max(max_diagonal, std::abs(a.values[std::size_t(e)]));
    if (!(max_diagonal > 0)) return out;
    const double pivot_floor = floor * max_diagonal;

    // Left-looking over supernodes as CHOLMOD's own numeric factorization does: supernode d,
    // once factored, waits in the list of the first supernode its remaining rows reach; when
    // that one is assembled d's contribution is subtracted and d moves on to the next.
    std::vector<int> local(n), owner(n), head(count, -1), next(count, -1), position(count, 0), target;
    for (std::size_t s = 0; s < count; ++s)
        for (int k = super[s]; k < super[s + 1]; ++k) owner[std::size_t(k)] = int(s);
    std::vector<double> product, scaled;
    std::vector<int> order, inverse_order, original_perm;
    struct Touched {
        int first, end;  // a descendant's row positions that fell in this supernode's columns
    };
    std::vector<Touched> touched;
    for (std::size_t s = 0; s < count; ++s) {
        const int k1 = super[s], k2 = super[s + 1], nscol = k2 - k1;
        const int* rows = s_rows + pi[s];
        const int nsrow = pi[s + 1] - pi[s];
        double* B = values.data() + px[s];
        for (int i = 0; i < nsrow; ++i) local[std::size_t(rows[i])] = i;
        for (int k = k1; k < k2; ++k) {
            double* column = B + std::size_t(k - k1) * std::size_t(nsrow);
            for (int e = a.starts[std::size_t(k)]; e < a.starts[std::size_t(k) + 1]; ++e)
                column[local[std::size_t(a.rows[std::size_t(e)])]] += a.values[std::size_t(e)];
        }
        touched.clear();
        for (int d = head[s]; d >= 0;) {
            const int after = next[std::size_t(d)];
            const int first = pi[d], end = pi[d + 1], ndrow = end - first, ndcol = super[d + 1] - super[d];
            const int p1 = first + position[std::size_t(d)];
            int p2 = p1;
            while (p2 < end && s_rows[p2] < k2) ++p2;
            const int m1 = p2 - p1, m2 = end - p1;
            const double* Ld = values.data() + px[d] + (p1 - first);
            const double* sd = signs.data() + super[d];
            target.resize(std::size_t(m2));
            for (int i = 0; i < m2; ++i) target[std::size_t(i)] = local[std::size_t(s_rows[p1 + i])];
            if (double(m1) * double(m2) * double(ndcol) < 4096.0) {
                // Small updates directly, entry by entry (a BLAS call costs more than they do).
                for (int j = 0; j < m1; ++j) {
                    double* column = B + std::size_t(s_rows[p1 + j] - k1) * std::size_t(nsrow);
                    for (int c = 0; c < ndcol; ++c) {
                        const double* lc = Ld + std::size_t(c) * std::size_t(ndrow);
                        const double factor = lc[j] * sd[c];
                        for (int i = j; i < m2; ++i) column[target[std::size_t(i)]] -= lc[i] * factor;
                    }
                }
            } else {
                scaled.resize(std::size_t(m2) * std::size_t(ndcol));
                for (int c = 0; c < ndcol; ++c) {
                    const double* lc = Ld + std::size_t(c) * std::size_t(ndrow);
                    double* dst = scaled.data() + std::size_t(c) * std::size_t(m2);
                    for (int i = 0; i < m2; ++i) dst[i] = lc[i] * sd[c];
                }
                product.assign(std::size_t(m2) * std::size_t(m1), 0.0);
                subtract_product(m2, m1, ndcol, scaled.data(), m2, Ld, ndrow, product.data(), m2);
                for (int j = 0; j < m1; ++j) {
                    double* column = B + std::size_t(s_rows[p1 + j] - k1) * std::size_t(nsrow);
                    const double* pj = product.data() + std::size_t(j) * std::size_t(m2);
                    for (int i = j; i < m2; ++i) column[target[std::size_t(i)]] += pj[i];  // product holds −C
                }
            }
            touched.push_back({p1, p2});
            position[std::size_t(d)] = p2 - first;
            if (p2 < end) {
                const int t = owner[std::size_t(s_rows[p2])];
                next[std::size_t(d)] = head[std::size_t(t)];
                head[std::size_t(t)] = d;
            }
            d = after;
        }
        order.resize(std::size_t(nscol));
        if (!factor_block(B, nsrow, nscol, signs.data() + k1, order.data(), pivot_floor, out, max_diagonal)) return out;
        // The pivoting reordered this supernode's columns: the unknown now at k1 + i is the one
        // that was at k1 + order[i], and the descendants' rows that named its columns follow.
        inverse_order.resize(std::size_t(nscol));
        original_perm.assign(out_factor.perm.begin() + k1, out_factor.perm.begin() + k2);
        for (int i = 0; i < nscol; ++i) {
            inverse_order[std::size_t(order[std::size_t(i)])] = i;
            out_factor.perm[std::size_t(k1 + i)] = original_perm[std::size_t(order[std::size_t(i)])];
        }
        for (const Touched& t : touched)
            for (int p = t.first; p < t.end; ++p) s_rows[p] = k1 + inverse_order[std::size_t(s_rows[p] - k1)];
        if (nsrow > nscol) {
            position[s] = nscol;
            const int t = owner[std::size_t(rows[nscol])];
            next[s] = head[std::size_t(t)];
            head[std::size_t(t)] = int(s);
        }
    }
    out.ok = true;
    return out;
}

}  // namespace jamvib::detail
