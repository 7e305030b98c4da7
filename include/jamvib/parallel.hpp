#pragma once
/// \file parallel.hpp
/// MPI, PETSc and SLEPc lifetime. Every large-N path runs unchanged under `mpirun -n P`.
#include <string>
#include <vector>

namespace jamvib {

/// RAII owner of the MPI/PETSc/SLEPc initialization (one per process). If MPI is
/// already initialized by the caller, PETSc uses it and this does not finalize MPI.
/// \p options are PETSc/SLEPc options ("-eps_ncv", "64", ...) inserted into the database.
class Session {
public:
    explicit Session(const std::vector<std::string>& options = {});
    ~Session();
    Session(const Session&) = delete;
    Session& operator=(const Session&) = delete;

    /// True while a Session (or the caller) has PETSc initialized.
    static bool active();
    [[nodiscard]] int rank() const;
    [[nodiscard]] int size() const;
};

/// Rank and size in MPI_COMM_WORLD (0 and 1 when MPI is not initialized).
int world_rank();
int world_size();

/// Sums a vector of doubles over all ranks in place (no-op on one rank or without MPI).
void allreduce_sum(std::vector<double>& values);
/// Sums a scalar over all ranks.
double allreduce_sum(double value);
/// Waits for every rank (no-op on one rank or without MPI).
void barrier();
/// Logical OR of a flag over all ranks (a failure on one rank stops every rank).
bool allreduce_or(bool flag);
/// Broadcasts \p data from rank 0 (resized on the receivers).
void broadcast(std::vector<double>& data);

}  // namespace jamvib
