// One MPI/PETSc/SLEPc session for the whole hard-case executable (the SLEPc routes need it).
#include "support/session_environment.hpp"

namespace {
const auto* const session_environment = ::testing::AddGlobalTestEnvironment(new jamvib_test::SessionEnvironment);
}  // namespace
