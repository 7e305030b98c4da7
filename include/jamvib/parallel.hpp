#pragma once
/// \file parallel.hpp
/// MPI, PETSc and SLEPc lifetime. Every large-N path runs unchanged under `mpirun -n P`.
#include <exception>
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

/// Collective (every rank calls it at the same point): if any rank passes a failure, every
/// rank throws the failure of the lowest such rank (its ErrorKind and message; an exception
/// other than jamvib::Error counts as ErrorKind::external), so no rank goes on to a later
/// collective alone and every rank reports the real cause. No-op on one rank if \p failure
/// is null; rethrows it otherwise.
void throw_if_any_rank_failed(const std::exception_ptr& failure);

/// What every rank learns about how a command ended on all ranks.
struct Outcome {
    bool agreed = true;       ///< false: this rank failed and the others did not answer in time
    bool any_failed = false;  ///< some rank failed
    int status = 0;           ///< the first failing rank's exit status (0 if none failed)
    std::string message;      ///< the first failing rank's message
    int failed_rank = -1;     ///< the first failing rank (-1 if none)
};

/// Called once by every rank at the end of a command with its own exit status (0 success)
/// and message. Runs on a private communicator, so it cannot be confused with a collective
/// another rank is still blocked in. A rank that succeeded waits for all; a rank that failed
/// waits at most \p timeout_seconds and then returns agreed = false (the caller should
/// report and call abort_all_ranks, since the others are stuck waiting for it).
Outcome agree_on_outcome(int status, const std::string& message, double timeout_seconds);

/// Ends every rank with \p status (MPI_Abort under MPI, _Exit otherwise).
[[noreturn]] void abort_all_ranks(int status);

/// PETSc/SLEPc options that were set but never read by any solver ("-eps_nevv"), each with
/// its leading '-'. Empty without a Session.
std::vector<std::string> unused_petsc_options();

/// Collective over MPI_COMM_WORLD (every rank calls it at the same point): the options of
/// unused_petsc_options() that no rank has read, the same list on every rank, so that every
/// rank takes the same decision on them (a solver may read an option on some ranks only).
/// Rank 0's database names the candidates (every rank was given the same options). On one
/// rank (or without MPI) it is unused_petsc_options().
std::vector<std::string> petsc_options_unused_on_every_rank();

}  // namespace jamvib
