#pragma once
// The temporaries AtomicOutput has created and not yet committed or removed, so that a
// program ended by a signal can delete them from its handler (the CLI does, for SIGINT,
// SIGTERM and SIGHUP); a library user's own handlers are left alone.
#include <string>

namespace jamvib::detail {

/// Adds \p path to the table of pending temporaries (a fixed table: beyond its slots, or for
/// a path longer than its buffer, the path is not registered and only the next writer of the
/// same name removes it, as after kill -9), with the output \p target it becomes, for
/// messages (output_named_by).
void register_temporary(const std::string& path, const std::string& target) noexcept;

/// Removes \p path from the table (after commit or removal).
void unregister_temporary(const std::string& path) noexcept;

/// The output a failed write should name: \p path itself, or for a pending temporary the file
/// it becomes (a temporary of a temporary followed to the end), so that the message names
/// what the user asked for. Not for signal handlers.
std::string output_named_by(const std::string& path);

/// Unlinks every pending temporary. Async-signal-safe: unlink(2) on the table's own buffers,
/// no allocation, no lock.
void remove_pending_temporaries() noexcept;

}  // namespace jamvib::detail
