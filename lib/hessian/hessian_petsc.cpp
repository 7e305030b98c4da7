// Distributed assembly of the dynamical matrix (issue 3, item 2).
#include "hessian/hessian_petsc.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/packing_checks.hpp"
#include "linalg/index_range.hpp"

namespace jamvib::detail {

namespace {

int comm_rank(MPI_Comm comm) {
    int r = 0;
    MPI_Comm_rank(comm, &r);
    return r;
}
int comm_size(MPI_Comm comm) {
    int s = 1;
    MPI_Comm_size(comm, &s);
    return s;
}

}  // namespace

Strips make_strips(const Box& box, double max_diameter, std::size_t disks) {
    Strips s;
    s.edge = box.edges[1];
    s.periodic = box.periodic;
    const double want = max_diameter > 0 ? 2.0 * max_diameter : 1.0;
    // At most 4√N strips (a packing near jamming has ~0.4√N): a sparse box of tiny disks
    // would otherwise give a strip count, and per-strip counts, without bound.
    const double cap = std::max(1.0, std::floor(4.0 * std::sqrt(double(disks))));
    s.count = std::int64_t(std::clamp(std::floor(s.edge / want), 1.0, cap));
    s.height = s.edge / double(s.count);
    return s;
}

double wrapped(double x, double edge, bool periodic) noexcept { return periodic ? x - edge * std::floor(x / edge) : x; }

std::int64_t Strips::of(double y) const noexcept {
    const double u = std::floor(wrapped(y, edge, periodic) / height);
    // Clamped in floating point: an open box's outer strips take what lies beyond them, and
    // a wrapped y that rounds up to L belongs to the last strip.
    return std::int64_t(std::clamp(u, 0.0, double(count - 1)));
}

std::int64_t first_block_of_rank(std::int64_t n_blocks, std::int64_t rank, std::int64_t ranks) noexcept {
    return std::int64_t(even_split_first(std::size_t(n_blocks), std::size_t(rank), std::size_t(ranks)));
}

DofLayout make_dof_layout(const Packing& packing, MPI_Comm comm, std::vector<std::int64_t>& block_of_disk) {
    DofLayout L;
    const std::size_t n = packing.size();
    L.n = n;
    block_of_disk.assign(n, -1);
    const bool has_fixed = packing.fixed.size() == n;
    const bool has_rattler = packing.rattler.size() == n;
    double dmax = 0.0;
    std::vector<std::uint32_t> kept;
    kept.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        dmax = std::max(dmax, packing.diameter[i]);
        const bool fixed = has_fixed && packing.fixed[i];
        const bool rattler = has_rattler && packing.rattler[i];
        L.n_fixed += fixed ? 1 : 0;
        L.n_rattlers += rattler ? 1 : 0;
        if (!fixed && !rattler) kept.push_back(std::uint32_t(i));
    }
    // Contiguous row ranges are compact slabs, so few rows couple to another rank. Ties keep
    // the disk order, so the layout is the same on every rank.
    const Strips strips = make_strips(packing.box, dmax, n);
    const double lx = packing.box.edges[0];
    const bool periodic = packing.box.periodic;
    std::vector<std::pair<std::int64_t, double>> key(n);
    for (std::uint32_t i : kept)
        key[i] = {strips.of(packing.position[2 * i + 1]), wrapped(packing.position[2 * i], lx, periodic)};
    std::stable_sort(kept.begin(), kept.end(), [&](std::uint32_t a, std::uint32_t b) { return key[a] < key[b]; });
    L.n_blocks = std::int64_t(kept.size());
    for (std::int64_t b = 0; b < L.n_blocks; ++b) block_of_disk[kept[std::size_t(b)]] = b;
    const std::int64_t size = comm_size(comm), rank = comm_rank(comm);
    L.first_block = first_block_of_rank(L.n_blocks, rank, size);
    L.end_block = first_block_of_rank(L.n_blocks, rank + 1, size);
    L.owned_disks.assign(kept.begin() + L.first_block, kept.begin() + L.end_block);
    L.disk_of_block = std::move(kept);
    L.translations = packing.box.periodic && L.n_fixed == 0;
    return L;
}

std::vector<std::uint32_t> gathered_disks_of_blocks(const DofLayout& L, MPI_Comm comm) {
    if (!L.disk_of_block.empty() || L.n_blocks == 0) return L.disk_of_block;
    const int ranks = comm_size(comm);
    std::vector<int> counts(static_cast<std::size_t>(ranks)), displs(static_cast<std::size_t>(ranks));
    for (int q = 0; q < ranks; ++q) {
        displs[std::size_t(q)] = int(first_block_of_rank(L.n_blocks, q, ranks));
        counts[std::size_t(q)] = int(first_block_of_rank(L.n_blocks, q + 1, ranks)) - displs[std::size_t(q)];
    }
    std::vector<std::uint32_t> all(std::size_t(L.n_blocks));
    MPI_Allgatherv(L.owned_disks.data(), int(L.owned_disks.size()), MPI_UINT32_T, all.data(), counts.data(),
                   displs.data(), MPI_UINT32_T, comm);
    return all;
}

DistributedHessian assemble_hessian(const Packing& packing, const PairLaw& law, const HessianOptions& options,
                                    MPI_Comm comm) {
    std::vector<std::int64_t> block_of_disk;
    DofLayout layout = make_dof_layout(packing, comm, block_of_disk);
    const std::vector<std::uint32_t> owned = layout.owned_disks;
    return assemble_hessian(packing, block_of_disk, owned, std::move(layout), law, options, comm);
}

DistributedHessian assemble_hessian(const Packing& packing, const std::vector<std::int64_t>& block_of_disk,
                                    const std::vector<std::uint32_t>& owned_local, DofLayout layout, const PairLaw& law,
                                    const HessianOptions& options, MPI_Comm comm) {
    DistributedHessian H;
    H.layout = std::move(layout);
    const DofLayout& L = H.layout;
    // Only the pairs that touch this rank's rows: a pair between two other ranks' disks
    // would be evaluated and stored here only to be skipped.
    std::vector<char> touches(packing.size(), 0);
    for (std::uint32_t d : owned_local) touches[d] = 1;
    const std::vector<PairBlock> blocks = pair_blocks_touching(packing, law, options, touches);
    touches = {};
    const bool weighted = options.mass_weighted && packing.mass.size() == packing.size();
    if (weighted)
        for (std::uint32_t d : owned_local) H.owned_sqrt_mass.push_back(std::sqrt(packing.mass[d]));
    const std::int64_t lo = L.first_block, hi = L.end_block, nloc = hi - lo;
    auto owned = [&](std::int64_t b) { return b >= lo && b < hi; };

    // Exact preallocation: distinct block columns of every owned block row (CSR, diagonal
    // always present so that shifts K − σI have their diagonal allocated).
    std::vector<std::int64_t> start(std::size_t(nloc) + 1, 0);
    for (std::int64_t r = 0; r < nloc; ++r) start[std::size_t(r) + 1] = 1;
    for (const PairBlock& b : blocks) {
        const std::int64_t I = block_of_disk[b.i], J = block_of_disk[b.j];
        if (I >= 0 && J >= 0) {
            if (owned(I)) ++start[std::size_t(I - lo) + 1];
            if (owned(J)) ++start[std::size_t(J - lo) + 1];
        }
    }
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<std::int64_t> cols(std::size_t(start.back()));
    std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
    for (std::int64_t r = 0; r < nloc; ++r) cols[std::size_t(fill[std::size_t(r)]++)] = lo + r;
    for (const PairBlock& b : blocks) {
        const std::int64_t I = block_of_disk[b.i], J = block_of_disk[b.j];
        if (I < 0 || J < 0) continue;
        if (owned(I)) cols[std::size_t(fill[std::size_t(I - lo)]++)] = J;
        if (owned(J)) cols[std::size_t(fill[std::size_t(J - lo)]++)] = I;
    }
    // PetscInt addresses this rank's entries (4 a block) and the rows: checked before a
    // 32-bit PetscInt would wrap. Counted in 64 bits.
    check_petsc_index_range(double(2 * L.n_blocks), "K's rows");
    check_petsc_index_range(4.0 * double(start.back()), "this rank's rows of K");
    std::vector<PetscInt> dnnz(static_cast<std::size_t>(nloc)), onnz(static_cast<std::size_t>(nloc));
    for (std::int64_t r = 0; r < nloc; ++r) {
        auto first = cols.begin() + start[std::size_t(r)], last = cols.begin() + start[std::size_t(r) + 1];
        std::sort(first, last);
        last = std::unique(first, last);  // tiny boxes: two images of one pair share a block
        PetscInt d = 0, o = 0;
        for (auto it = first; it != last; ++it) (owned(*it) ? d : o) += 1;
        dnnz[std::size_t(r)] = d;
        onnz[std::size_t(r)] = o;
    }

    Mat A = nullptr;
    JAMVIB_PETSC(MatCreate(comm, H.matrix.out()));
    A = H.matrix.get();
    JAMVIB_PETSC(
        MatSetSizes(A, PetscInt(2 * nloc), PetscInt(2 * nloc), PetscInt(2 * L.n_blocks), PetscInt(2 * L.n_blocks)));
    JAMVIB_PETSC(MatSetBlockSize(A, 2));
    JAMVIB_PETSC(MatSetType(A, MATAIJ));
    JAMVIB_PETSC(MatXAIJSetPreallocation(A, 2, dnnz.data(), onnz.data(), nullptr, nullptr));
    JAMVIB_PETSC(MatSetOption(A, MAT_NEW_NONZERO_ALLOCATION_ERR, PETSC_TRUE));

    auto add = [&](std::int64_t row, std::int64_t col, const PetscScalar v[4]) {
        const PetscInt r = PetscInt(row), c = PetscInt(col);
        JAMVIB_PETSC(MatSetValuesBlocked(A, 1, &r, 1, &c, v, ADD_VALUES));
    };
    const PetscScalar zero[4] = {0, 0, 0, 0};
    for (std::int64_t r = lo; r < hi; ++r) add(r, r, zero);
    for (const PairBlock& b : blocks) {
        const std::int64_t I = block_of_disk[b.i], J = block_of_disk[b.j];
        const bool oi = I >= 0 && owned(I), oj = J >= 0 && owned(J);
        if (!oi && !oj) continue;
        const double mi = weighted ? packing.mass[b.i] : 1.0, mj = weighted ? packing.mass[b.j] : 1.0;
        const double wij = -1.0 / std::sqrt(mi * mj);
        const PetscScalar kii[4] = {b.xx / mi, b.xy / mi, b.xy / mi, b.yy / mi};
        const PetscScalar kjj[4] = {b.xx / mj, b.xy / mj, b.xy / mj, b.yy / mj};
        const PetscScalar kij[4] = {b.xx * wij, b.xy * wij, b.xy * wij, b.yy * wij};
        // A fixed partner (J < 0) still stiffens i: its spring enters K_ii like a wall.
        if (oi) {
            add(I, I, kii);
            if (J >= 0) add(I, J, kij);
        }
        if (oj) {
            add(J, J, kjj);
            if (I >= 0) add(J, I, kij);
        }
    }
    JAMVIB_PETSC(MatAssemblyBegin(A, MAT_FINAL_ASSEMBLY));
    JAMVIB_PETSC(MatAssemblyEnd(A, MAT_FINAL_ASSEMBLY));
    JAMVIB_PETSC(MatSetOption(A, MAT_SYMMETRIC, PETSC_TRUE));
    JAMVIB_PETSC(MatSetOption(A, MAT_SYMMETRY_ETERNAL, PETSC_TRUE));

    double bound = 0.0;
    PetscInt rstart = 0, rend = 0;
    JAMVIB_PETSC(MatGetOwnershipRange(A, &rstart, &rend));
    for (PetscInt r = rstart; r < rend; ++r) {
        PetscInt ncols = 0;
        const PetscScalar* vals = nullptr;
        JAMVIB_PETSC(MatGetRow(A, r, &ncols, nullptr, &vals));
        double s = 0.0;
        for (PetscInt c = 0; c < ncols; ++c) s += std::abs(vals[c]);
        JAMVIB_PETSC(MatRestoreRow(A, r, &ncols, nullptr, &vals));
        bound = std::max(bound, s);
    }
    MPI_Allreduce(MPI_IN_PLACE, &bound, 1, MPI_DOUBLE, MPI_MAX, comm);
    H.gershgorin_bound = bound;
    MatInfo info;
    JAMVIB_PETSC(MatGetInfo(A, MAT_GLOBAL_SUM, &info));
    H.nonzeros = std::int64_t(info.nz_used);
    return H;
}

std::vector<petsc::VecHandle> translation_vectors(const DistributedHessian& hessian) {
    std::vector<petsc::VecHandle> out;
    const DofLayout& L = hessian.layout;
    if (!L.translations || L.n_blocks == 0) return out;
    const bool weighted = !hessian.owned_sqrt_mass.empty();
    for (int d = 0; d < 2; ++d) {
        petsc::VecHandle v;
        JAMVIB_PETSC(MatCreateVecs(hessian.matrix.get(), v.out(), nullptr));
        PetscScalar* a = nullptr;
        JAMVIB_PETSC(VecGetArray(v.get(), &a));
        for (std::int64_t b = 0; b < L.local_blocks(); ++b) {
            a[2 * b + d] = weighted ? hessian.owned_sqrt_mass[std::size_t(b)] : 1.0;
            a[2 * b + 1 - d] = 0.0;
        }
        JAMVIB_PETSC(VecRestoreArray(v.get(), &a));
        JAMVIB_PETSC(VecNormalize(v.get(), nullptr));
        out.push_back(std::move(v));
    }
    return out;
}

}  // namespace jamvib::detail
