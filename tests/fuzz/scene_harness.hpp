#pragma once
// The property the scene-parser fuzz targets check, shared by the deterministic mutation
// driver (run by ctest) and the optional libFuzzer entry point: parsing any text, in both
// profiles, either gives a scene whose plan can be made or throws jamvib::Error of the input
// kind naming the source; never another exception, a crash, a hang or an unbounded
// allocation (the drivers cap time and memory).
#include <cstddef>
#include <cstdint>
#include <string>

namespace jamvib::fuzz {

enum class SceneOutcome { accepted, refused };

/// Parses \p text (named \p source, relative files resolving against \p directory) quick
/// and full, and plans each accepted scene into \p output_dir (which must hold no results,
/// so nothing is cached). Any failure of the property prints what happened and aborts, so
/// both drivers report it as a crash with the input kept. Accepted means the quick profile
/// parsed and planned.
SceneOutcome parse_and_check(const std::string& text, const std::string& source, const std::string& directory,
                             const std::string& output_dir);

}  // namespace jamvib::fuzz
