#pragma once
// Checks every subcommand shares: option validators (counts, positive numbers) and the
// output-path rules (never over an input, fail before the work starts).
#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "jamvib/io.hpp"

namespace jamvib::cli {

/// An unsigned count in [lo, hi]: digits only, so "-3" is refused instead of wrapping to
/// 2^64 - 3, and an absurd value is refused before anything is allocated.
CLI::Validator count_in(std::uint64_t lo, std::uint64_t hi);

/// A finite number > 0 (refuses nan, inf, 0 and negatives, which would otherwise fall back
/// to a default).
CLI::Validator positive_number();
/// A finite number >= 0.
CLI::Validator nonnegative_number();

/// Input error if \p output is the same file as any of \p inputs: same device and inode
/// (so a hard link, a symlink or "./x" of the input counts), or the same path.
void refuse_overwriting_inputs(const std::string& output, const std::vector<std::string>& inputs,
                               const std::string& flag = "--output");

/// The shared output check, run before any work: refuses an output that is one of the
/// inputs and probes the path (directory exists and is writable). The probe's temporary is
/// removed when the returned object dies.
std::unique_ptr<AtomicOutput> check_output(const std::string& output, const std::vector<std::string>& inputs,
                                           const std::string& flag = "--output");

/// Which ranks refuse_unused_petsc_options() asks.
enum class OptionRanks {
    every_rank,  ///< collective: every rank calls it at the same point and takes the same decision
    this_rank,   ///< this rank's own reads: for work rank 0 does alone while the others wait
};

/// Input error naming every PETSc/SLEPc option given that no solver has read (misspelled, or
/// it does not apply to the route taken), leaving out those PETSc reads only at its
/// finalization (-log_*, -options_*, -malloc_*, ...). A command that writes outputs calls it
/// after its last solver and before it writes or commits any output (streamed ones and
/// checkpoints included), so that such a run exits 2 and leaves nothing behind; main runs it
/// once more, on every rank, after each command (for the commands that write nothing).
void refuse_unused_petsc_options(OptionRanks ranks);

/// Input error unless \p path is a directory or does not exist yet (for --checkpoints,
/// --output-dir).
void check_directory_option(const std::string& path, const std::string& flag);

}  // namespace jamvib::cli
