#pragma once
// Internal: guards against index overflow in the libraries the spectrum routes call. PETSc's
// PetscInt (this build: see index_bits()), CHOLMOD's int interface and the supernodal solves
// address entries with 32-bit integers; a count past 2³¹ − 1 would wrap and corrupt memory,
// so every such count is checked before the call that would overflow.
#include <cstdint>
#include <string>

namespace jamvib::detail {

/// Bits of PETSc's PetscInt in this build (32 or 64).
int petsc_index_bits();

/// The largest count a \p bits-bit signed index holds (2³¹ − 1 or 2⁶³ − 1).
std::int64_t index_limit(int bits);

/// Throws jamvib::Error (external) if \p count entries of \p what exceed what a \p bits-bit
/// index addresses (count is a double: estimates such as CHOLMOD's lnz may pass 2⁶³ too); the
/// message names the size, the limit and what to rebuild with (\p rebuild).
void check_index_range(double count, int bits, const std::string& what, const std::string& rebuild);

/// check_index_range for counts PETSc and MUMPS take as PetscInt (matrix entries, rows).
void check_petsc_index_range(double count, const std::string& what);

/// check_index_range for CHOLMOD's int interface and jamvib's supernodal solves (factor entries).
void check_cholmod_index_range(double count, const std::string& what);

}  // namespace jamvib::detail
