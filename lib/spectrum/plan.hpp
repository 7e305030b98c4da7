#pragma once
// Internal: the choice of solver and layout that compute.cpp makes and plan_spectrum reports,
// with the per-route memory model (docs/design.md, "Memory per rank and the layout").
#include <cstddef>

#include "jamvib/spectrum.hpp"

namespace jamvib::detail {

/// Rows of the reduced matrix: 2 × (disks that are neither rattlers nor fixed).
std::size_t reduced_rows(const Packing& packing);

/// The solver compute_spectrum runs for \p request on a reduced K of \p rows rows (never
/// SolverKind::automatic).
SolverKind resolve_solver(const SpectrumRequest& request, std::size_t rows);

/// What the memory model needs of a problem.
struct ProblemSize {
    double disks = 0;     ///< N, every disk of the packing
    double rows = 0;      ///< rows of the reduced K
    double pairs = 0;     ///< interacting pairs (pair list and blocks)
    double nonzeros = 0;  ///< scalar entries of K
    double modes = 0;     ///< wanted modes: the lowest K, or a slice's worth for a range
    double block = 8;     ///< block Krylov–Schur block size (0: SLEPc's route)
    double slice_block = 100;
    bool vectors = false;  ///< eigenvectors kept
    /// With vectors: kept by disk intervals (VectorsLayout::distributed, K × 2N/P a rank) where
    /// the route allows it (the block routes on several ranks); else K × 2N on every rank.
    bool vectors_distributed = false;
    int ranks = 1;
    /// The packing read in parts (PackingSlab): in the distributed layout each rank holds
    /// its own strips and a halo of two (disk_share); else every disk on every rank.
    bool in_parts = false;
    double strips = 1;  ///< Strips of the packing (in_parts)
};

/// The share of the packing's disks (and pair list) a rank holds in \p layout.
double disk_share(const ProblemSize& size, Layout layout);

/// What plan_spectrum counts of a packing, whole or in parts (summed over the ranks).
struct PairCounts {
    double disks = 0, rows = 0;
    double pairs = 0;        ///< interacting pairs (law_pairs, rattlers' skipped where asked)
    double both_mobile = 0;  ///< of those, pairs of two disks with rows
    double strips = 1;       ///< Strips of the placement (in parts)
};

/// The plan from \p counts: plan_spectrum's body for a packing held whole or (\p in_parts)
/// placed from slabs.
SpectrumPlan plan_from_counts(const PairCounts& counts, const PairLaw& law, const SpectrumRequest& request,
                              bool in_parts);

/// Input error unless \p bytes (SolverTuning::memory_per_rank) is finite and >= 0.
void verify_memory_per_rank(double bytes);

/// Entries of one sparse Cholesky factor of a K with \p rows rows (the fill law).
double factor_entries(double rows);

/// Whether the distributed layout runs the block route on its one MUMPS factor for \p kind
/// (the lowest K with a block size and a basis of at most half the rows), not SLEPc's.
bool distributed_block_route(const ProblemSize& size, SolverKind kind);

/// Predicted peak bytes per rank of \p layout's route for \p kind.
double predicted_peak(const ProblemSize& size, SolverKind kind, Layout layout);

/// The plan for a request whose solver is \p kind on \p ranks ranks (the layouts considered,
/// the chosen one and why); \p budget is the memory per rank in bytes.
SpectrumPlan make_plan(const ProblemSize& size, SolverKind kind, Layout requested, double budget);

}  // namespace jamvib::detail
