#include "linalg/mumps_cholesky.hpp"

#include <dmumps_c.h>

#include <algorithm>
#include <limits>
#include <string>

#include "core/logging.hpp"
#include "jamvib/error.hpp"
#include "linalg/block_ordering.hpp"
#include "linalg/index_range.hpp"
#include "linalg/petsc_handles.hpp"

namespace jamvib::detail {

namespace {

// ICNTL entries that fix the layout this class hands MUMPS; a user's value for them is
// not read (and so reported unused).
bool layout_control(int i) { return i == 5 || i == 7 || i == 18 || i == 20 || i == 21 || i == 28; }

int to_int(std::size_t count, const char* what) {
    if (count > std::size_t(std::numeric_limits<int>::max()))
        numerical_error(std::string("MUMPS: ") + what + " exceeds what one MPI message can count");
    return int(count);
}

}  // namespace

struct MumpsCholesky::Mumps {
    DMUMPS_STRUC_C id{};
    bool alive = false;
    MPI_Comm comm = MPI_COMM_NULL;
    int rank = 0, size = 1;
    PetscInt first = 0, local = 0, n = 0;
    std::vector<PetscInt> ranges;                 ///< the ranks' first rows, and n
    std::vector<MUMPS_INT> irn, jcn, perm, irhs;  ///< perm: the host's order (PERM_IN), empty elsewhere
    bool ordered = false;                         ///< the host has an order (the same on every rank)
    std::vector<double> values;
    bool user_order = false;  ///< the caller chose ICNTL(7)
    // The solution comes back in MUMPS's distribution (ISOL_loc); `isol_planned` is the one
    // the exchange below was planned for, the same for every solve of one factor.
    mutable std::vector<double> sol, send, received;
    mutable std::vector<MUMPS_INT> isol, isol_planned;
    mutable std::vector<int> send_order, send_counts, send_displs, recv_counts, recv_displs, recv_rows;

    ~Mumps() { destroy(); }
    void destroy() {
        if (!alive) return;
        id.job = -2;
        dmumps_c(&id);
        alive = false;
    }
    void run(int job, const char* stage) {
        id.job = job;
        dmumps_c(&id);
        if (id.infog[0] < 0)
            numerical_error(std::string("MUMPS ") + stage + " failed: INFOG(1) = " + std::to_string(id.infog[0])
                            + ", INFOG(2) = " + std::to_string(id.infog[1]));
    }
    void init(int sym) {
        id = DMUMPS_STRUC_C{};
        id.comm_fortran = MUMPS_INT(MPI_Comm_c2f(comm));
        id.par = 1;  // the host factors its share too
        id.sym = sym;
        run(-1, "initialization");
        alive = true;
        set_controls();
    }
    void set_controls() {
        id.icntl[0] = id.icntl[1] = id.icntl[2] = -1;  // the library never prints
        id.icntl[3] = 0;
        id.icntl[4] = 0;    // assembled matrix
        id.icntl[12] = 1;   // the root by MUMPS itself, not ScaLAPACK, so that INFOG(12) counts every pivot
        id.icntl[17] = 3;   // entries distributed as the caller holds them
        id.icntl[19] = 10;  // right-hand sides distributed by rows
        id.icntl[20] = 1;   // solution distributed (MUMPS's rows; exchanged below)
        id.icntl[27] = 1;   // sequential analysis on the host: it takes the given order
        for (int i = 1; i <= 60; ++i) {
            if (layout_control(i) && i != 7) continue;
            const std::string name = "-mat_mumps_icntl_" + std::to_string(i);
            PetscInt v = 0;
            PetscBool set = PETSC_FALSE;
            JAMVIB_PETSC(PetscOptionsGetInt(nullptr, nullptr, name.c_str(), &v, &set));
            if (!set) continue;
            id.icntl[i - 1] = MUMPS_INT(v);
            if (i == 7) user_order = true;
            if (i == 4 && v > 0) id.icntl[0] = id.icntl[1] = id.icntl[2] = 6;  // the caller asked for MUMPS's output
        }
        for (int i = 1; i <= 15; ++i) {
            const std::string name = "-mat_mumps_cntl_" + std::to_string(i);
            PetscReal v = 0;
            PetscBool set = PETSC_FALSE;
            JAMVIB_PETSC(PetscOptionsGetReal(nullptr, nullptr, name.c_str(), &v, &set));
            if (set) id.cntl[i - 1] = v;
        }
        if (!user_order && ordered) id.icntl[6] = 1;
        id.n = MUMPS_INT(n);
        id.nnz_loc = MUMPS_INT8(values.size());
        id.irn_loc = irn.data();
        id.jcn_loc = jcn.data();
        id.a_loc = values.data();
        id.perm_in = id.icntl[6] == 1 ? perm.data() : nullptr;
    }
    /// Analysis and factorization; a workspace MUMPS underestimated (INFOG(1) = −8, −9) is
    /// doubled and the factorization repeated.
    void factor() {
        run(1, "analysis");
        for (int attempt = 0;; ++attempt) {
            id.job = 2;
            dmumps_c(&id);
            const bool workspace = id.infog[0] == -8 || id.infog[0] == -9;
            if (!workspace || attempt == 4) break;
            id.icntl[13] = std::max<MUMPS_INT>(id.icntl[13], 20) * 2;
        }
        if (id.infog[0] < 0)
            numerical_error("MUMPS could not factor K - sigma I: INFOG(1) = " + std::to_string(id.infog[0])
                            + ", INFOG(2) = " + std::to_string(id.infog[1]));
    }
    void plan_exchange() const {
        const auto P = std::size_t(size);
        send_counts.assign(P, 0);
        std::vector<int> dest(isol.size());
        for (std::size_t i = 0; i < isol.size(); ++i) {
            const PetscInt g = PetscInt(isol[i]) - 1;
            dest[i] = int(std::upper_bound(ranges.begin(), ranges.end(), g) - ranges.begin()) - 1;
            ++send_counts[std::size_t(dest[i])];
        }
        send_displs.assign(P, 0);
        for (std::size_t r = 1; r < P; ++r) send_displs[r] = send_displs[r - 1] + send_counts[r - 1];
        send_order.resize(isol.size());
        std::vector<int> next = send_displs;
        for (std::size_t i = 0; i < isol.size(); ++i) send_order[std::size_t(next[std::size_t(dest[i])]++)] = int(i);
        recv_counts.assign(P, 0);
        MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, comm);
        recv_displs.assign(P, 0);
        for (std::size_t r = 1; r < P; ++r) recv_displs[r] = recv_displs[r - 1] + recv_counts[r - 1];
        std::vector<int> rows_out(isol.size());
        for (std::size_t q = 0; q < isol.size(); ++q) rows_out[q] = int(isol[std::size_t(send_order[q])] - 1);
        recv_rows.resize(std::size_t(local));
        MPI_Alltoallv(rows_out.data(), send_counts.data(), send_displs.data(), MPI_INT, recv_rows.data(),
                      recv_counts.data(), recv_displs.data(), MPI_INT, comm);
        for (int& r : recv_rows) r -= int(first);
        isol_planned = isol;
    }
};

MumpsCholesky::MumpsCholesky(Mat A, double sigma, bool positive_definite) : m_(std::make_unique<Mumps>()) {
    Mumps& m = *m_;
    JAMVIB_PETSC(PetscObjectGetComm(reinterpret_cast<PetscObject>(A), &m.comm));
    MPI_Comm_rank(m.comm, &m.rank);
    MPI_Comm_size(m.comm, &m.size);
    PetscInt end = 0, cols = 0;
    JAMVIB_PETSC(MatGetOwnershipRange(A, &m.first, &end));
    JAMVIB_PETSC(MatGetSize(A, &m.n, &cols));
    m.local = end - m.first;
    JAMVIB_ASSERT(m.first % 2 == 0 && m.local % 2 == 0);
    // MUMPS (built without -DINTSIZE64) indexes rows with 32-bit integers, its entries with 64.
    check_index_range(double(m.n), 32, "the rows of K for MUMPS", "rebuild MUMPS with -DINTSIZE64");
    const PetscInt* ranges = nullptr;
    JAMVIB_PETSC(MatGetOwnershipRanges(A, &ranges));
    m.ranges.assign(ranges, ranges + m.size + 1);

    // The upper triangle of A − σI as triples (1-based), and each local block's neighbours
    // above it in the block graph, for the host's ordering.
    const PetscInt first_block = m.first / 2, local_blocks = m.local / 2;
    std::vector<int> neighbour_counts(std::size_t(local_blocks), 0), neighbours;
    std::vector<int> block_row;
    for (PetscInt b = 0; b < local_blocks; ++b) {
        block_row.clear();
        for (PetscInt r = m.first + 2 * b; r < m.first + 2 * b + 2; ++r) {
            PetscInt count = 0;
            const PetscInt* col = nullptr;
            const PetscScalar* val = nullptr;
            JAMVIB_PETSC(MatGetRow(A, r, &count, &col, &val));
            bool diagonal = false;
            for (PetscInt k = 0; k < count; ++k) {
                if (col[k] < r) continue;
                diagonal = diagonal || col[k] == r;
                m.irn.push_back(MUMPS_INT(r + 1));
                m.jcn.push_back(MUMPS_INT(col[k] + 1));
                m.values.push_back(val[k] - (col[k] == r ? sigma : 0.0));
                if (col[k] / 2 > first_block + b) block_row.push_back(int(col[k] / 2));
            }
            JAMVIB_PETSC(MatRestoreRow(A, r, &count, &col, &val));
            if (!diagonal) {
                m.irn.push_back(MUMPS_INT(r + 1));
                m.jcn.push_back(MUMPS_INT(r + 1));
                m.values.push_back(-sigma);
            }
        }
        std::sort(block_row.begin(), block_row.end());
        block_row.erase(std::unique(block_row.begin(), block_row.end()), block_row.end());
        neighbour_counts[std::size_t(b)] = int(block_row.size());
        neighbours.insert(neighbours.end(), block_row.begin(), block_row.end());
    }
    m.irhs.resize(std::size_t(m.local));
    for (PetscInt i = 0; i < m.local; ++i) m.irhs[std::size_t(i)] = MUMPS_INT(m.first + i + 1);

    // The block graph on the host, ordered there (blocks arrive in rank order, which is the
    // rows' order).
    {
        const int mine[2] = {int(local_blocks), to_int(neighbours.size(), "the block graph")};
        std::vector<int> sizes(m.rank == 0 ? 2 * std::size_t(m.size) : 0);
        MPI_Gather(mine, 2, MPI_INT, sizes.data(), 2, MPI_INT, 0, m.comm);
        std::vector<int> block_counts, block_displs, edge_counts, edge_displs;
        std::vector<int> all_counts, all_neighbours;
        if (m.rank == 0) {
            block_counts.resize(std::size_t(m.size));
            edge_counts.resize(std::size_t(m.size));
            block_displs.assign(std::size_t(m.size), 0);
            edge_displs.assign(std::size_t(m.size), 0);
            std::size_t blocks = 0, edges = 0;
            for (int r = 0; r < m.size; ++r) {
                block_counts[std::size_t(r)] = sizes[2 * std::size_t(r)];
                edge_counts[std::size_t(r)] = sizes[2 * std::size_t(r) + 1];
                block_displs[std::size_t(r)] = to_int(blocks, "the block graph");
                edge_displs[std::size_t(r)] = to_int(edges, "the block graph");
                blocks += std::size_t(block_counts[std::size_t(r)]);
                edges += std::size_t(edge_counts[std::size_t(r)]);
            }
            all_counts.resize(blocks);
            all_neighbours.resize(edges);
        }
        MPI_Gatherv(neighbour_counts.data(), int(local_blocks), MPI_INT, all_counts.data(), block_counts.data(),
                    block_displs.data(), MPI_INT, 0, m.comm);
        MPI_Gatherv(neighbours.data(), int(neighbours.size()), MPI_INT, all_neighbours.data(), edge_counts.data(),
                    edge_displs.data(), MPI_INT, 0, m.comm);
        neighbours = {};
        if (m.rank == 0) {
            std::vector<int> start(all_counts.size() + 1, 0);
            for (std::size_t b = 0; b < all_counts.size(); ++b) start[b + 1] = start[b] + all_counts[b];
            all_counts = {};
            const std::vector<int> block_order = nested_dissection_order(int(start.size() - 1), start, all_neighbours);
            if (!block_order.empty()) {
                const std::vector<int> order = unknowns_of_blocks(block_order);
                m.perm.resize(order.size());
                for (std::size_t k = 0; k < order.size(); ++k) m.perm[std::size_t(order[k])] = MUMPS_INT(k + 1);
            }
        }
        // Every rank learns whether the host has an order (ICNTL(7) must agree).
        int have = m.perm.empty() ? 0 : 1;
        MPI_Bcast(&have, 1, MPI_INT, 0, m.comm);
        m.ordered = have != 0;
    }

    m.init(positive_definite ? 1 : 2);
    m.factor();
    pivoted_ = !positive_definite;
    if (positive_definite && m.id.infog[11] > 0) {
        // A negative pivot: A − σI is not positive definite, so no unpivoted LDLᵀ is to be
        // trusted; the pivoted one on the same order.
        m.destroy();
        m.init(2);
        m.factor();
        pivoted_ = true;
    }
    negative_ = m.id.infog[11];
    const MUMPS_INT entries = m.id.infog[28];
    factor_entries_ = entries >= 0 ? std::int64_t(entries) : -std::int64_t(entries) * 1000000;
    JAMVIB_LOG_DEBUG("spectrum", "MUMPS %s: %lld factor entries, order %s, %lld negative pivots",
                     pivoted_ ? "LDLT (pivoted)" : "LDLT (SPD)", static_cast<long long>(factor_entries_),
                     m.id.icntl[6] == 1 ? "METIS on the blocks" : "MUMPS's", static_cast<long long>(negative_));
    // MUMPS no longer reads the triples unless iterative refinement or error analysis was asked.
    if (m.id.icntl[9] == 0 && m.id.icntl[10] == 0) {
        m.irn = {};
        m.jcn = {};
        m.values = {};
        m.id.irn_loc = m.id.jcn_loc = nullptr;
        m.id.a_loc = nullptr;
    }
    m.perm = {};
    m.id.perm_in = nullptr;
}

MumpsCholesky::~MumpsCholesky() = default;

void MumpsCholesky::solve(const double* x, double* y, std::size_t cols) const {
    Mumps& m = *m_;
    const auto local = std::size_t(m.local);
    const auto lsol = std::size_t(std::max<MUMPS_INT>(m.id.info[22], 0));  // INFO(23): this rank's solution rows
    m.sol.resize(std::max<std::size_t>(lsol * cols, 1));
    m.isol.resize(std::max<std::size_t>(lsol, 1));
    DMUMPS_STRUC_C& id = m.id;
    id.nrhs = MUMPS_INT(cols);
    id.nloc_rhs = MUMPS_INT(local);
    id.lrhs_loc = MUMPS_INT(std::max<std::size_t>(local, 1));
    id.rhs_loc = const_cast<double*>(x);  // read only (MUMPS's distributed right-hand sides are input)
    id.irhs_loc = m.irhs.data();
    id.lsol_loc = MUMPS_INT(lsol);
    id.sol_loc = m.sol.data();
    id.isol_loc = m.isol.data();
    m.run(3, "solve");
    m.isol.resize(lsol);
    if (m.isol != m.isol_planned || m.recv_rows.size() != local) m.plan_exchange();
    // One column at a time: the exchange buffers stay one column long (the block's solutions
    // are already held twice, by MUMPS and in y).
    m.send.resize(std::max<std::size_t>(lsol, 1));
    m.received.resize(std::max<std::size_t>(local, 1));
    for (std::size_t j = 0; j < cols; ++j) {
        const double* column = m.sol.data() + j * lsol;
        for (std::size_t q = 0; q < lsol; ++q) m.send[q] = column[std::size_t(m.send_order[q])];
        MPI_Alltoallv(m.send.data(), m.send_counts.data(), m.send_displs.data(), MPI_DOUBLE, m.received.data(),
                      m.recv_counts.data(), m.recv_displs.data(), MPI_DOUBLE, m.comm);
        double* out = y + j * local;
        for (std::size_t q = 0; q < local; ++q) out[std::size_t(m.recv_rows[q])] = m.received[q];
    }
}

}  // namespace jamvib::detail
