// The choice of layout by memory: a model of each route's peak bytes per rank, the node's
// memory per rank, and plan_spectrum (what compute_spectrum would run, without solving). The
// model's terms and the runs that fix its constants: docs/design.md, "Memory per rank and the
// layout".
#include "spectrum/plan.hpp"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include "jamvib/error.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

Layout parse_layout(const std::string& text, const std::string& what) {
    if (text == "auto") return Layout::automatic;
    if (text == "replicated") return Layout::replicated;
    if (text == "distributed") return Layout::distributed;
    input_error(what + ": expected auto, replicated or distributed, got '" + text + "'");
}

std::string to_string(Layout layout) {
    switch (layout) {
        case Layout::automatic:
            return "auto";
        case Layout::replicated:
            return "replicated";
        case Layout::distributed:
            return "distributed";
    }
    return "?";
}

namespace detail {

namespace {

// Constants of the memory model (bytes), from VmHWM of `jamvib modes --lowest 50` runs at
// N = 1e4 and 1e5 on 1 and 2 ranks and MUMPS's own estimates (docs/design.md, "Memory per
// rank and the layout").
constexpr double process_base = 52e6;      ///< MPI, PETSc, SLEPc, HDF5 and their libraries
constexpr double per_disk = 100;           ///< packing, layout, neighbour cells (of the disks a rank holds)
constexpr double per_pair_list = 12;       ///< a Pair of the pair list (transient)
constexpr double per_pair_block = 32;      ///< a PairBlock
constexpr double per_matrix_entry = 12.5;  ///< AIJ value and column index, with row pointers
/// Factor bytes per rows·log₂(rows): CHOLMOD's supernodal LLᵀ (METIS on the disk graph) and
/// MUMPS's LDLᵀ with its workspace at ICNTL(14) = 100, summed over the ranks.
constexpr double cholmod_per_row_log = 15;
constexpr double mumps_per_row_log = 125;
/// The distributed block route's MUMPS factor as VmHWM sees it, per rows·log₂(rows) summed
/// over the ranks: MUMPS's SPD LDLᵀ on METIS's order of the disk graph with what its
/// factorization touched (entries, integers, stack), the triples it was given (freed after the
/// factorization) and the solves' exchange buffers (detail::MumpsCholesky).
constexpr double mumps_block_per_row_log = 80;
/// MUMPS's estimated factor entries (INFOG(20)) per rows·log₂(rows).
constexpr double mumps_fill = 3.1;

/// SLEPc's default basis size for nev wanted pairs (EPSSetDimensions with PETSC_DEFAULT).
double slepc_basis(double nev) { return nev < 500 ? std::max(2 * nev, nev + 15) : nev + std::min(nev, 500.0); }

/// Columns of the block Krylov–Schur basis for \p wanted pairs at block \p b (without the
/// block in flight; detail::block_krylov_schur_basis).
double block_basis(double wanted, double b) { return std::max(2 * wanted, wanted + 6 * b); }
/// The distributed block route's smaller basis (detail::lean_block_krylov_schur_basis).
double lean_block_basis(double wanted, double b) { return std::max(wanted + 4 * b, std::ceil(1.5 * wanted)); }

/// Bytes of the eigenvectors on one rank: gathered, the result and its gathering copy (K × 2N
/// each); kept by disk intervals (\p by_intervals), the rank's 1/P of the result (the exchange
/// moves one vector at a time).
double vector_bytes(const ProblemSize& z, bool by_intervals) {
    if (!z.vectors) return 0;
    const double result = 8.0 * z.modes * 2 * z.disks;
    return by_intervals ? result / std::max(1, z.ranks) : 2 * result;
}

/// rows · log₂(rows), the growth of a nested-dissection factor of a 2D contact network.
double row_log(double rows) { return rows > 1 ? rows * std::log2(rows) : rows; }

/// Bytes of K's own rows on one rank of \p share (1 or 1/P) of the rows, with its pair blocks.
double matrix_bytes(const ProblemSize& z, double share) {
    return share * (per_matrix_entry * z.nonzeros + per_pair_block * z.pairs);
}

}  // namespace

std::size_t reduced_rows(const Packing& packing) {
    std::size_t rows = 0;
    const std::size_t n = packing.size();
    for (std::size_t i = 0; i < n; ++i) {
        const bool fixed = packing.fixed.size() == n && packing.fixed[i];
        const bool rattler = packing.rattler.size() == n && packing.rattler[i];
        rows += (fixed || rattler) ? 0 : 2;
    }
    return rows;
}

SolverKind resolve_solver(const SpectrumRequest& request, std::size_t rows) {
    using Which = SpectrumRequest::Which;
    SolverKind kind = request.solver;
    if (kind == SolverKind::automatic) {
        // Every mode is a dense solve. The lowest K of a few hundred rows on: shift-invert, unless K
        // is a quarter of the modes or no Session runs PETSc (the dense route needs none); the
        // crossover is near 400 rows (accuracy-user-solvers in docs/benchmarks.md and
        // docs/design.md, "Dense or shift-invert"). A range crosses over near 4000 rows.
        if (request.which == Which::all) kind = SolverKind::dense;
        else if (request.which == Which::lowest)
            kind = rows <= 400 || request.count * 4 >= rows || !Session::active() ? SolverKind::dense
                                                                                  : SolverKind::shift_invert;
        else kind = rows <= 4000 ? SolverKind::dense : SolverKind::slicing;
    }
    if (kind == SolverKind::dense) return kind;
    // An interval (or everything) is only reachable by slicing among the SLEPc routes.
    if (kind == SolverKind::shift_invert && request.which != Which::lowest) kind = SolverKind::slicing;
    if (kind == SolverKind::slicing && request.which == Which::lowest) kind = SolverKind::shift_invert;
    return kind;
}

void verify_memory_per_rank(double bytes) {
    JAMVIB_VERIFY(
        std::isfinite(bytes) && bytes >= 0,
        "modes: memory per rank must be a positive number of bytes (0: the node's share), got " + format_number(bytes));
}

double factor_entries(double rows) { return mumps_fill * row_log(rows); }

bool distributed_block_route(const ProblemSize& z, SolverKind kind) {
    if (kind != SolverKind::shift_invert || z.block <= 0 || z.modes <= 0) return false;
    return 2 * (block_basis(z.modes, z.block) + z.block + 2) <= z.rows;  // route::block_basis_fits
}

double disk_share(const ProblemSize& z, Layout layout) {
    const double P = std::max(1, z.ranks);
    if (!(z.in_parts && layout == Layout::distributed && P > 1)) return 1.0;
    // Read in parts and placed (place_slab): a rank's own strips and the two beside them.
    return std::min(1.0, 1.0 / P + 2.0 / std::max(1.0, z.strips));
}

double predicted_peak(const ProblemSize& z, SolverKind kind, Layout layout) {
    const double P = std::max(1, z.ranks);
    const double base = process_base + disk_share(z, layout) * (per_disk * z.disks + per_pair_list * z.pairs);
    // The block routes on several ranks keep eigenvectors by disk intervals where asked
    // (record_split_pairs); the others gather them.
    const bool intervals = z.vectors_distributed && P > 1;
    if (kind == SolverKind::dense)
        return base + vector_bytes(z, false) + 3 * 8.0 * z.rows * z.rows;  // K, vectors, workspace
    const double wanted = kind == SolverKind::slicing ? std::min(z.modes, z.slice_block) : z.modes;
    if (layout == Layout::distributed && P > 1) {
        if (distributed_block_route(z, kind)) {
            // Every large object by rows: K, the factor, the block basis with the block in
            // flight and its image (the eigenvectors are the basis's first columns).
            const double b = z.block;
            const double basis = 8.0 * z.rows / P * (lean_block_basis(z.modes, b) + 2 * b);
            return base + vector_bytes(z, intervals) + matrix_bytes(z, 1 / P)
                   + mumps_block_per_row_log * row_log(z.rows) / P + basis;
        }
        // SLEPc's Krylov–Schur (block 0) or slicing: K, the factor and SLEPc's basis of
        // max(2K, K + 15) columns with the eigenvectors it returns.
        const double basis = 8.0 * z.rows / P * (slepc_basis(wanted) + wanted);
        return base + vector_bytes(z, false) + matrix_bytes(z, 1 / P) + mumps_per_row_log * row_log(z.rows) / P + basis;
    }
    // Replicated: K and one factor whole on every rank; the lowest K's block basis split by
    // rows over the ranks (basis, the block in flight, the result's vectors) with the block's
    // buffers: on one rank the block and its image; split, each rank's share of the block's
    // columns in full rows (sent, solved, received) and its own rows of the block, twice.
    const double b = std::max(1.0, z.block);
    const double columns = std::max(2 * wanted, wanted + 6 * b) + b + wanted;
    const double split = kind == SolverKind::slicing || z.block == 0 ? 1.0 : P;
    const double buffers =
        P > 1 ? 4 * 8.0 * z.rows * std::ceil(b / P) + 2 * 8.0 * z.rows / P * b : 2 * 8.0 * z.rows * b;
    const double basis = 8.0 * z.rows / split * columns + buffers;
    // The row-split route (block > 0, at most a slice's worth: solve_lowest) keeps intervals.
    const bool row_split = kind == SolverKind::shift_invert && z.block > 0 && z.modes <= z.slice_block;
    return base + vector_bytes(z, intervals && row_split) + matrix_bytes(z, 1.0) + cholmod_per_row_log * row_log(z.rows)
           + basis;
}

SpectrumPlan make_plan(const ProblemSize& z, SolverKind kind, Layout requested, double budget) {
    SpectrumPlan plan;
    plan.solver = kind;
    plan.ranks = z.ranks;
    plan.memory_per_rank = budget;
    plan.rows = std::size_t(z.rows);
    plan.nonzeros = z.nonzeros;
    plan.factor_entries = kind == SolverKind::dense ? 0 : factor_entries(z.rows);
    plan.modes = std::size_t(z.modes);
    auto route_name = [&](Layout layout) -> std::string {
        if (kind == SolverKind::dense) return "dense";
        const bool several = z.ranks > 1;
        if (kind == SolverKind::slicing)
            return layout == Layout::distributed && several ? "slicing on one distributed factor"
                                                            : "slicing on each rank's factor";
        if (layout == Layout::distributed && several)
            return distributed_block_route(z, kind) ? "distributed-block" : "one-factor";
        if (z.block == 0) return several ? "rank-slices" : "one-factor";
        return "row-split";
    };
    auto candidate = [&](Layout layout) {
        RoutePlan r;
        r.layout = layout;
        r.route = route_name(layout);
        r.peak_bytes_per_rank = predicted_peak(z, kind, layout);
        r.fits = r.peak_bytes_per_rank <= budget;
        return r;
    };
    auto gb = [](double bytes) {
        return format_number(std::round(bytes / (1024.0 * 1024 * 1024) * 100) / 100) + " GiB";
    };
    // One rank, or the dense solver (which runs on every rank alone): one layout.
    if (kind == SolverKind::dense || z.ranks == 1) {
        plan.candidates.push_back(candidate(Layout::replicated));
        plan.chosen = plan.candidates.front();
        plan.reason = (kind == SolverKind::dense ? std::string("the dense solver runs whole on each rank")
                                                 : std::string("one rank holds K and its factor"))
                      + "; predicted peak " + gb(plan.chosen.peak_bytes_per_rank)
                      + (plan.chosen.fits ? " fits " : " exceeds ") + gb(budget) + " per rank";
        return plan;
    }
    // Fastest first: a sequential factor on each rank beats one distributed factorization,
    // whose solves scale poorly (docs/design.md, "Spectrum slicing driver").
    plan.candidates = {candidate(Layout::replicated), candidate(Layout::distributed)};
    const RoutePlan& fast = plan.candidates[0];
    const RoutePlan& small = plan.candidates[1];
    if (requested != Layout::automatic) {
        plan.chosen = requested == Layout::replicated ? fast : small;
        plan.reason = "layout " + to_string(requested) + " as requested; predicted peak "
                      + gb(plan.chosen.peak_bytes_per_rank) + (plan.chosen.fits ? " fits " : " exceeds ") + gb(budget)
                      + " per rank";
    } else if (fast.fits) {
        plan.chosen = fast;
        plan.reason = "replicated is the faster layout and its predicted peak " + gb(fast.peak_bytes_per_rank)
                      + " fits " + gb(budget) + " per rank";
    } else if (small.fits) {
        plan.chosen = small;
        plan.reason = "replicated would need " + gb(fast.peak_bytes_per_rank) + " per rank, more than " + gb(budget)
                      + "; distributed needs " + gb(small.peak_bytes_per_rank);
    } else {
        plan.chosen = small.peak_bytes_per_rank <= fast.peak_bytes_per_rank ? small : fast;
        plan.reason = "no layout fits " + gb(budget) + " per rank (replicated " + gb(fast.peak_bytes_per_rank)
                      + ", distributed " + gb(small.peak_bytes_per_rank) + "): the smaller is taken";
    }
    return plan;
}

}  // namespace detail

namespace {

/// A byte count from a cgroup file ("max" or unreadable: none).
double cgroup_limit(const char* path) {
    std::ifstream in(path);
    std::string text;
    if (!(in >> text) || text == "max") return std::numeric_limits<double>::infinity();
    try {
        const double v = std::stod(text);
        // cgroup v1 writes "no limit" as a page-rounded 2⁶³ − 1.
        return v > 0 && v < 1e18 ? v : std::numeric_limits<double>::infinity();
    } catch (const std::exception&) {
        return std::numeric_limits<double>::infinity();
    }
}

double mem_total() {
    std::ifstream in("/proc/meminfo");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("MemTotal:", 0) != 0) continue;
        std::istringstream fields(line.substr(9));
        double kib = 0;
        if (fields >> kib) return kib * 1024;
    }
    return std::numeric_limits<double>::infinity();
}

/// The node's memory in bytes: MemTotal, or the cgroup's limit where lower (0 if unknown:
/// then nothing fits and the smallest layout is taken).
double node_memory() {
    const double bytes = std::min({mem_total(), cgroup_limit("/sys/fs/cgroup/memory.max"),
                                   cgroup_limit("/sys/fs/cgroup/memory/memory.limit_in_bytes")});
    return std::isfinite(bytes) ? bytes : 0;
}

}  // namespace

double node_memory_per_rank() {
    const double bytes = node_memory();
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) return bytes;
    MPI_Comm node = MPI_COMM_NULL;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
    int on_node = 1;
    MPI_Comm_size(node, &on_node);
    MPI_Comm_free(&node);
    return bytes / on_node;
}

namespace detail {

SpectrumPlan plan_from_counts(const PairCounts& counts, const PairLaw& law, const SpectrumRequest& request,
                              bool in_parts) {
    law.validate();
    const double given = request.tuning.memory_per_rank;
    verify_memory_per_rank(given);
    ProblemSize z;
    z.disks = counts.disks;
    z.rows = counts.rows;
    z.pairs = counts.pairs;
    // Diagonal 2×2 blocks of the mobile disks and two off-diagonal blocks per mobile pair.
    z.nonzeros = 2 * z.rows + 8 * counts.both_mobile;
    const SolverKind kind = resolve_solver(request, std::size_t(z.rows));
    using Which = SpectrumRequest::Which;
    const double nontrivial = std::max(0.0, z.rows - 2);
    z.modes = request.which == Which::lowest
                  ? std::min(double(request.count), nontrivial)
                  : std::min(double(std::max<std::size_t>(10, request.tuning.slice_block)), nontrivial);
    z.block = request.tuning.block == SolverTuning::automatic_block ? (z.modes >= 500 ? 16 : 8)
                                                                    : double(request.tuning.block);
    z.slice_block = double(std::max<std::size_t>(10, request.tuning.slice_block));
    z.vectors = request.vectors;
    z.vectors_distributed = request.vectors_layout == VectorsLayout::distributed;
    z.ranks = request.distributed && kind != SolverKind::dense ? world_size() : 1;
    z.in_parts = in_parts;
    z.strips = counts.strips;
    // A rank that solves alone (request.distributed false) cannot ask the others: the whole
    // node's memory is its budget.
    const double budget = given > 0 ? given : request.distributed ? node_memory_per_rank() : node_memory();
    return make_plan(z, kind, request.tuning.layout, budget);
}

}  // namespace detail

SpectrumPlan plan_spectrum(const Packing& packing, const PairLaw& law, const SpectrumRequest& request) {
    law.validate();
    detail::PairCounts counts;
    counts.disks = double(packing.size());
    counts.rows = double(detail::reduced_rows(packing));
    const std::size_t n = packing.size();
    const bool has_rattlers = packing.rattler.size() == n, has_fixed = packing.fixed.size() == n;
    auto mobile = [&](std::uint32_t i) {
        return !(has_rattlers && packing.rattler[i]) && !(has_fixed && packing.fixed[i]);
    };
    for (const Pair& p : law_pairs(packing, law.sides)) {
        if (request.hessian.skip_rattlers && has_rattlers && (packing.rattler[p.i] || packing.rattler[p.j])) continue;
        counts.pairs += 1;
        counts.both_mobile += mobile(p.i) && mobile(p.j) ? 1 : 0;
    }
    return detail::plan_from_counts(counts, law, request, false);
}

}  // namespace jamvib
