#include "jamvib/version.hpp"

#include "git_commit.hpp"
#include "jamvib/version_config.hpp"

namespace jamvib {
std::string version() { return JAMVIB_VERSION_STRING; }
std::string git_commit() { return JAMVIB_GIT_COMMIT; }
std::string build_type() { return JAMVIB_BUILD_TYPE; }
std::string version_long() { return version() + " (commit " + git_commit() + ", " + build_type() + " build)"; }
}  // namespace jamvib
