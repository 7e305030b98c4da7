#pragma once
// Internal: what makes a jamvib output file an H5MD 1.1 file (data/README.md, "H5MD"): the
// /h5md group every writer opens its file with, and the one vocabulary of unit strings
// (H5MD units module) that every dataset holding a physical quantity carries as `unit`.
#include <string>

#include "h5file.hpp"

namespace jamvib::h5md {

/// Unit strings of the project's reduced units (H5MD units module grammar: symbols with
/// integer powers, separated by spaces). sigma_s: the small-disk diameter; epsilon: the
/// energy scale of the pair law; m_s: the small-disk mass; tau = sigma_s (m_s/epsilon)^(1/2),
/// the time unit, so ω is in tau-1.
namespace unit {
inline constexpr const char* length = "sigma_s";
inline constexpr const char* energy = "epsilon";
inline constexpr const char* mass = "m_s";
inline constexpr const char* time = "tau";
inline constexpr const char* frequency = "tau-1";   ///< ω
inline constexpr const char* eigenvalue = "tau-2";  ///< ω², eigenvalues of the dynamical matrix
inline constexpr const char* velocity = "sigma_s tau-1";
inline constexpr const char* force = "epsilon sigma_s-1";
inline constexpr const char* per_frequency = "tau";            ///< a density in ω, ∫ D(ω) dω = 1
inline constexpr const char* per_force = "sigma_s epsilon-1";  ///< a density in the contact force
inline constexpr const char* mass_length2 = "m_s sigma_s+2";   ///< ⟨√m u √m u⟩, mass-weighted covariances
inline constexpr const char* dimensionless = "1";              ///< counts, fractions, ratios, φ
}  // namespace unit

/// The value of /h5md/modules/units@system.
inline constexpr const char* unit_system = "jamvib-reduced";

/// Creates (truncates) \p path as an H5MD 1.1 file: /h5md with version [1, 1], author
/// (file_author(), jamvib/io.hpp), creator jamvib and version_long() (with the git commit),
/// and the units module. Every jamvib writer starts here.
h5::File create_file(const std::string& path);

/// Writes /connectivity/contacts@particles_group: an object reference to \p group.
void write_particles_group(h5::File& f, const std::string& connectivity, const std::string& group);

}  // namespace jamvib::h5md
