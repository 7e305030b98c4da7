#pragma once
/// \file threads.hpp
/// How many threads the library's hot loops use: FIRE, the neighbour search, the MD
/// integrator and its observers. Each of these splits its work into static contiguous ranges
/// and combines partial results in range order, so a run is bit-reproducible for a given
/// thread count; counts differ in the order of floating-point sums only (see docs/design.md,
/// "Threads"). Work below the size where a hand-off pays runs on the calling thread.
///
/// The count comes, in this order, from the call's own option (MinimizeOptions::threads,
/// JammingOptions::minimize, MdOptions::threads, NveIntegrator's constructor) when it is
/// not 0, from set_thread_count() when that was called with a value other than 0, and
/// otherwise from hardware_threads_per_rank(). The library reads no environment variable
/// for it ($JAMVIB_THREADS is the command-line tool's override).

namespace jamvib {

/// The machine's hardware threads divided by the MPI ranks on this node (from the launcher's
/// environment: OpenMPI's OMPI_COMM_WORLD_LOCAL_SIZE, MPICH's MPI_LOCALNRANKS, Slurm's
/// SLURM_NTASKS_PER_NODE), at least 1.
unsigned hardware_threads_per_rank();

/// Sets the library-wide thread count used where a call's options leave `threads` at 0
/// (and by calls without options, such as find_pairs); 0 restores the default,
/// hardware_threads_per_rank(). Call it before starting threaded work, not during it.
void set_thread_count(unsigned threads);

/// The library-wide thread count now in effect (≥ 1).
unsigned thread_count();

}  // namespace jamvib
