#pragma once
// Internal: packings from other tools' files, read by read_packing when a file is not HDF5.
#include <string>

#include "jamvib/packing.hpp"

namespace jamvib::detail {

enum class ForeignFormat { none, xyz, lammps_data };

/// What a regular file's first lines say it is: extended XYZ (a count, then a line with
/// Lattice=), a LAMMPS data file ("N atoms" in its header), or none of them (HDF5, anything
/// else, or not a regular file).
ForeignFormat sniff_packing_format(const std::string& path);

/// Reads an extended XYZ or LAMMPS data file as a packing: contacts and rattlers from the
/// positions, α = 1 unless the file records another, φ_J unknown,
/// parameters.imported_from = "FORMAT:PATH". Input errors name the file and line.
Packing read_foreign_packing(const std::string& path, ForeignFormat format);

}  // namespace jamvib::detail
