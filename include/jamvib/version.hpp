#pragma once
/// \file version.hpp
#include <string>

namespace jamvib {
/// The library version, "MAJOR.MINOR.PATCH", as compiled into the shared library.
std::string version();
/// The git commit the library was built from (12 hex digits, "+dirty" if the work tree had
/// changes), or "unknown" when built outside a git checkout.
std::string git_commit();
/// The CMake build type of the library ("Release", "Debug", ...).
std::string build_type();
/// "MAJOR.MINOR.PATCH (commit C, TYPE build)": what `jamvib --version` prints.
std::string version_long();
}  // namespace jamvib
