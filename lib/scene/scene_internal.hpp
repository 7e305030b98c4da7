#pragma once
// Internal helpers shared by the planner and the runner.
#include <string>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/scene.hpp"

namespace jamvib::scene_detail {

std::string num(double v);        ///< %.17g: exact, for cache keys
std::string short_num(double v);  ///< %g: for labels
/// "alpha1.5_single": the group name of a law in result files.
std::string law_tag(const PairLaw& law);
/// Content hash of a packing file's data (arrays and /parameters), independent of the
/// file's timestamps and layout.
std::string packing_hash(const std::string& path);
/// True if \p path is an HDF5 file whose root attribute jamvib_key equals \p key.
bool stored_key_matches(const std::string& path, const std::string& key);
/// The energies an energy_search stage stored (NaN for each while it has not run).
std::vector<double> searched_energies(const std::string& path, const std::string& key, std::size_t count);
std::string figures_stamp(const Plan& plan, const Scene& scene);
std::vector<std::string> figure_files(const Plan& plan, const Scene& scene);

}  // namespace jamvib::scene_detail
