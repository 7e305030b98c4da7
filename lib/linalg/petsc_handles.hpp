#pragma once
// Internal: move-only owners of PETSc/SLEPc handles and the one checking macro every PETSc
// call goes through (STYLE rule 2; after DOLFINx la/petsc.h and deal.II AssertPETSc).
// PETSc types never leave lib/: this header is not installed.
#include <petscksp.h>
#include <petscmat.h>
#include <petscvec.h>
#include <slepceps.h>

#include <string>
#include <utility>

#include "jamvib/error.hpp"

namespace jamvib::petsc {

/// Throws jamvib::Error(external) naming the failed call and PETSc's own message.
[[noreturn]] inline void fail(PetscErrorCode code, const char* call, const char* file, int line) {
    const char* text = nullptr;
    char* specific = nullptr;
    PetscErrorMessage(code, &text, &specific);
    std::string detail = text ? text : "?";
    if (specific && *specific) detail += ": " + std::string(specific);
    // *SetFromOptions only reads the -word_word options the user gave on the command line:
    // a failure there is bad input (e.g. -eps_tol abc), not a solver failure.
    if (std::string(call).find("SetFromOptions") != std::string::npos)
        throw Error(ErrorKind::input, "PETSc/SLEPc option rejected: " + detail);
    throw Error(ErrorKind::external, std::string("PETSc/SLEPc call failed: ") + call + " (" + detail + ", error "
                                         + std::to_string(int(code)) + ") at " + file + ":" + std::to_string(line));
}

}  // namespace jamvib::petsc

/// Every PETSc/SLEPc call: throws jamvib::Error on a nonzero error code. The Session installs
/// PetscReturnErrorHandler, so PETSc returns codes instead of aborting.
#define JAMVIB_PETSC(call)                                                                                 \
    do {                                                                                                   \
        const PetscErrorCode jamvib_petsc_code_ = (call);                                                  \
        if (jamvib_petsc_code_ != 0) ::jamvib::petsc::fail(jamvib_petsc_code_, #call, __FILE__, __LINE__); \
    } while (0)

namespace jamvib::petsc {

/// Move-only owner of a PETSc object pointer T (Mat, Vec, EPS, KSP, ...) with its destroy
/// function. The destructor never throws (errors on destroy are ignored, as in DOLFINx).
template <typename T, PetscErrorCode (*Destroy)(T*)>
class Handle {
public:
    Handle() = default;
    explicit Handle(T object) noexcept : object_(object) {}
    ~Handle() { reset(); }
    Handle(Handle&& o) noexcept : object_(std::exchange(o.object_, nullptr)) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            reset();
            object_ = std::exchange(o.object_, nullptr);
        }
        return *this;
    }
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;

    [[nodiscard]] T get() const noexcept { return object_; }
    /// For creation calls: MatCreate(comm, m.out()).
    T* out() noexcept {
        reset();
        return &object_;
    }
    explicit operator bool() const noexcept { return object_ != nullptr; }
    void reset() noexcept {
        if (object_) Destroy(&object_);
        object_ = nullptr;
    }

private:
    T object_ = nullptr;
};

using MatHandle = Handle<Mat, MatDestroy>;
using VecHandle = Handle<Vec, VecDestroy>;
using EpsHandle = Handle<EPS, EPSDestroy>;
using KspHandle = Handle<KSP, KSPDestroy>;
using IsHandle = Handle<IS, ISDestroy>;
using NullSpaceHandle = Handle<MatNullSpace, MatNullSpaceDestroy>;
using ScatterHandle = Handle<VecScatter, VecScatterDestroy>;

}  // namespace jamvib::petsc
