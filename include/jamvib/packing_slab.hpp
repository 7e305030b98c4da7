#pragma once
/// \file packing_slab.hpp
/// A packing held in parts over the MPI ranks, for sizes no rank holds whole (the
/// distributed layout of the spectrum solvers, SpectrumRequest::tuning.layout).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "jamvib/packing.hpp"

namespace jamvib {

/// One rank's part of a packing of `total` disks. Over the ranks of MPI_COMM_WORLD every disk
/// is on exactly one rank, and which disks a rank holds is free (read_packing_slab gives each
/// rank a contiguous range of the file; a caller's own distributed code may hand over any
/// split). Units and arrays as in Packing; indices are those of the whole packing.
struct PackingSlab {
    Box box;                           ///< the whole packing's box
    PackingParameters parameters;      ///< the whole packing's parameters
    std::size_t total = 0;             ///< N, disks in the whole packing (every rank the same)
    std::vector<std::uint32_t> index;  ///< [n] index in the whole packing of each disk here
    std::vector<double> position;      ///< [2n] interleaved x, y
    std::vector<double> diameter;      ///< [n], > 0
    std::vector<double> mass;          ///< [n], > 0
    std::vector<std::int8_t> fixed;    ///< [n], 1 = immobile
    std::vector<std::int8_t> rattler;  ///< [n], 1 = rattler (the contact network's, iteratively); see rattlers_given
    /// Pairs of the reference contact network (whole-packing indices, i < j), each pair (and
    /// image) on exactly one rank, not necessarily the rank of either disk; see contacts_given.
    std::vector<Contact> contacts;
    /// Whether the network is given (it is then checked against the geometry); if not, it is
    /// the pairs at r < σ_ij, found where the parts are placed. The same on every rank.
    bool contacts_given = false;
    /// Whether the rattler flags are given (then checked against the network); if not, they
    /// are found from it. The same on every rank.
    bool rattlers_given = false;

    [[nodiscard]] std::size_t size() const noexcept { return index.size(); }
};

/// Reads a packing file in parts, collective over MPI_COMM_WORLD: of N particles, rank q of P
/// reads particles [q·⌊N/P⌋ + min(q, N mod P), …) (the first N mod P ranks one more) and the
/// same split of the contact network, so no rank reads or holds the whole file. Every check of
/// read_packing that one disk or a sum over disks decides is made here and agreed over the
/// ranks (the first failing rank's message on every rank); the checks that need neighbours
/// (pile-ups, coincident disks, the network against the geometry, the rattler flags) are made
/// where the parts are placed in space (compute_spectrum with a slab). An HDF5 packing file
/// only: other formats are read whole by read_packing.
PackingSlab read_packing_slab(const std::string& path);

/// Whether a packing file can be read in parts (an HDF5 packing file; not another tool's format).
bool packing_file_splits(const std::string& path);

}  // namespace jamvib
