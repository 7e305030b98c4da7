#pragma once
// One jamvib::Session (MPI/PETSc/SLEPc) alive for all tests of a GoogleTest binary, for the
// executables whose tests call the SLEPc routes. Register it once per binary with
// ::testing::AddGlobalTestEnvironment(new jamvib_test::SessionEnvironment).
#include <gtest/gtest.h>

#include <memory>

#include "jamvib/parallel.hpp"

namespace jamvib_test {

class SessionEnvironment : public ::testing::Environment {
public:
    void SetUp() override { session_ = std::make_unique<jamvib::Session>(); }
    void TearDown() override { session_.reset(); }

private:
    std::unique_ptr<jamvib::Session> session_;
};

}  // namespace jamvib_test
