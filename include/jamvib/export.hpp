#pragma once
/// \file export.hpp
/// Packings in the formats other tools read: a LAMMPS data file with a tabulated copy of the
/// pair law and an input script that reproduces the potential energy, extended XYZ (OVITO,
/// ASE) and plain text. Every writer is atomic (a temporary file renamed on success).
#include <string>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

enum class ExportFormat { lammps_data, xyz, text };

/// Parses "lammps-data", "xyz" or "text"; input error naming \p what otherwise.
ExportFormat parse_export_format(const std::string& text, const std::string& what = "--format");

/// What export_packing wrote.
struct ExportResult {
    std::vector<std::string> files;  ///< the main file first
    std::size_t atom_types = 0;      ///< lammps-data: one per (diameter, mass)
};

/// Writes \p packing to \p path in \p format (lengths in σ_s, masses in m, 2D).
///
/// - lammps-data: `atom_style atomic`, one atom type per distinct (diameter, mass), the
///   diameters listed in the header comment and in the `Masses` section's comments; positions
///   wrapped into the box, z = 0. Beside it, PATH.table holds the law of \p law tabulated for
///   every pair of types (E = ε/(α+1)(1 − r/σ_ij)^(α+1), F = ε/σ_ij (1 − r/σ_ij)^α, spline
///   table over [σ_ij (1 − 2 δ_max), σ_ij] with δ_max the largest overlap of the packing), and
///   PATH.in an input script (`units lj`, `dimension 2`, `pair_style table spline`) that
///   reads both and prints the total potential energy with `run 0`. Periodic boxes only;
///   single-sided laws only (LAMMPS pair styles see distances, not a reference network).
/// - xyz: extended XYZ, `Lattice` and `pbc` from the box, `Properties=species:S:1:pos:R:3:
///   diameter:R:1:rattler:I:1:fixed:I:1`.
/// - text: one line "x y sigma" per disk after a `#` header giving N and the box.
ExportResult export_packing(const Packing& packing, const std::string& path, ExportFormat format, const PairLaw& law);

}  // namespace jamvib
