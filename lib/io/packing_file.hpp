#pragma once
// Internal: the parts of reading a packing file that read_packing (the whole file on one
// rank) and read_packing_slab (rows of it on each rank) share: the header with every shape
// checked, rows of the per-particle arrays, and the checks of what a file may claim (by the
// disks a rank holds, and by summaries reduced over the ranks).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "h5file.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// What a packing file declares, every shape checked before anything is read.
struct PackingFile {
    std::size_t n = 0;           ///< particles
    std::size_t n_contacts = 0;  ///< rows of /connectivity/contacts
    bool has_mass = false, has_species = false, has_fixed = false, has_rattler = false;
    bool has_position_low = false, has_edges = false, has_contacts = false;
    Box box;  ///< edges as stored; an open box without them still needs open_box_extent
    PackingParameters parameters;
};
PackingFile read_packing_header(const h5::File& f, const std::string& path);

/// Particles [first, first + count) of the file (box and parameters from the header); the
/// optional arrays the file lacks stay empty, contacts are not read.
Packing read_packing_rows(const h5::File& f, const PackingFile& header, const std::string& path, std::size_t first,
                          std::size_t count);
/// Rows [first, first + count) of /connectivity/contacts, each pair as (min, max).
std::vector<Contact> read_contact_rows(const h5::File& f, std::size_t first, std::size_t count);

/// The edges of an open box without stored edges: max(1, |x| + σ) of \p p's disks per axis.
std::array<double, 2> open_box_extent(const Packing& p);

/// Diameters' range, whether they take at most two values, and φ: what the box and parameter
/// checks need of the whole packing (a reduction over slabs).
struct GeometrySummary {
    double min_diameter = 0, max_diameter = 0, phi = 0;
    double disks = 0;  ///< N
    bool two_values = true;
};
GeometrySummary summarize_geometry(const Packing& p);

/// Each disk's diameter within range; \p first: the file index of p's disk 0 (named in
/// messages).
void check_disk_diameters(const std::string& path, const Packing& p, std::size_t first);
/// Each disk's coordinates within one box length of the box (\p first as above).
void check_disk_positions(const std::string& path, const Packing& p, std::size_t first);
/// Rattler and fixed flags are 0 or 1 (\p first as above).
void check_flag_values(const std::string& path, const Packing& p, std::size_t first);
/// Diameter ratio, box edges and φ within what a packing may claim.
void check_box_geometry(const std::string& path, const Box& box, const GeometrySummary& g);
/// The /parameters attributes that describe the geometry agree with it.
void check_parameters(const std::string& path, const PackingParameters& parameters, const GeometrySummary& g,
                      const h5::File& f);
/// The contact network p.contacts against the geometry: a single-sided packing lists exactly
/// the pairs (with periodic images) at r < σ_ij, up to a rounding band; a double-sided one may
/// hold stretched bonds, but each listed image must exist and be near. Only the pairs
/// \p judged accepts (all where it is empty) are judged; disks are named by \p global (p's
/// indices where null), which also orders the pairs.
void check_contacts(const std::string& path, const Packing& p, const std::vector<std::uint32_t>* global,
                    const std::function<bool(std::uint32_t, std::uint32_t)>& judged);
/// Throws the input error of check_contacts for a listed pair (i, j) (names in the whole
/// packing) at distance \p r that no image brings within reach: a double-sided bond more
/// than 0.5 σ_ij beyond touching, or a single-sided contact that does not touch.
[[noreturn]] void refuse_far_pair(const std::string& path, Sides sides, std::size_t i, std::size_t j, double r,
                                  double sigma);

/// No pile of disks that would make the pair search quadratic: at most 1024 \p candidates
/// (pair_candidates) a disk of the \p disks, plus a constant for tiny packings.
void check_pile_up(const std::string& path, double candidates, std::size_t disks);

}  // namespace jamvib::detail
