// Guards against 32-bit index overflow (index_range.hpp).
#include "linalg/index_range.hpp"

#include <petscsys.h>

#include <cmath>
#include <limits>

#include "jamvib/error.hpp"

namespace jamvib::detail {

int petsc_index_bits() { return int(8 * sizeof(PetscInt)); }

std::int64_t index_limit(int bits) {
    return bits >= 64 ? std::numeric_limits<std::int64_t>::max()
                      : (std::int64_t(1) << (bits - 1)) - 1;  // bits is 32 here
}

void check_index_range(double count, int bits, const std::string& what, const std::string& rebuild) {
    JAMVIB_ASSERT(bits == 32 || bits == 64);
    const double limit = double(index_limit(bits));
    if (std::isfinite(count) && count <= limit) return;
    throw Error(ErrorKind::external, "modes: " + what + " has " + format_number(count) + " entries, more than the "
                                         + std::to_string(index_limit(bits)) + " that " + std::to_string(bits)
                                         + "-bit indices address; " + rebuild);
}

void check_petsc_index_range(double count, const std::string& what) {
    check_index_range(count, petsc_index_bits(), what, "rebuild PETSc (and MUMPS) with --with-64-bit-indices");
}

void check_cholmod_index_range(double count, const std::string& what) {
    check_index_range(count, 32, what,
                      "CHOLMOD's int interface and jamvib's supernodal solves are 32-bit: run the "
                      "distributed MUMPS route (SolverTuning::layout = Layout::distributed) instead");
}

}  // namespace jamvib::detail
