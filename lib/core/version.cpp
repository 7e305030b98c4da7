#include "jamvib/version.hpp"

#include "jamvib/version_config.hpp"

namespace jamvib {
std::string version() { return JAMVIB_VERSION_STRING; }
}  // namespace jamvib
