// One MPI/PETSc/SLEPc session for the whole hard-case executable (the SLEPc routes need it).
#include <gtest/gtest.h>

#include <memory>

#include "jamvib/parallel.hpp"

namespace {
class SessionEnvironment : public ::testing::Environment {
public:
    void SetUp() override { session_ = std::make_unique<jamvib::Session>(); }
    void TearDown() override { session_.reset(); }

private:
    std::unique_ptr<jamvib::Session> session_;
};
const auto* const session_environment = ::testing::AddGlobalTestEnvironment(new SessionEnvironment);
}  // namespace
