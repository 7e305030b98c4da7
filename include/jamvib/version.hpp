#pragma once
/// \file version.hpp
#include <string>

namespace jamvib {
/// The library version, "MAJOR.MINOR.PATCH", as compiled into the shared library.
std::string version();
}  // namespace jamvib
