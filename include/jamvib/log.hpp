#pragma once
/// \file log.hpp
/// The library's one diagnostic channel. jamvib never prints: its traces (the jamming
/// protocol's steps, FIRE's and Newton's progress, the block eigensolvers' restarts) are
/// messages to the handler set here, and while none is set no message is even formatted.
///
/// Topics the library emits (log_topics()):
///  - `jamming`: every minimization, probe, step and rearrangement of the jamming protocol;
///  - `fire`: FIRE every 4096 steps and at its end (residual, time step, list rebuilds);
///  - `newton`: every Newton iteration on the rigid core (residual, step length, shift);
///  - `block`: block Krylov–Schur restarts and shift-invert factorizations (rank 0 only for
///    the restarts).
/// All of these are LogLevel::debug; the library emits no info or warning messages today.
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace jamvib {

enum class LogLevel { debug, info, warning };

/// Receives one message: one line, without a trailing newline. Called on the thread that
/// emitted it, possibly from several threads at once, so it must be thread-safe. An
/// exception it throws is dropped (a diagnostic never stops a computation).
using LogHandler = std::function<void(LogLevel level, std::string_view topic, std::string_view message)>;

/// Which messages reach the handler.
struct LogFilter {
    /// Messages of every topic at this level or above.
    LogLevel level = LogLevel::warning;
    /// Topics whose messages are delivered at every level; "*" stands for every topic.
    std::vector<std::string> verbose_topics;
};

/// Installs \p handler with \p filter, replacing the previous one; an empty handler removes
/// it (then nothing is delivered or formatted). Thread-safe: a message being delivered
/// while the handler is replaced goes to the old or the new one.
void set_log_handler(LogHandler handler, LogFilter filter = {});

/// Whether a message of \p level and \p topic would be delivered: false at the cost of one
/// atomic load while no handler is set. Check it before formatting a message.
[[nodiscard]] bool log_enabled(LogLevel level, std::string_view topic) noexcept;

/// Delivers \p message to the handler if log_enabled(level, topic).
void log_message(LogLevel level, std::string_view topic, std::string_view message);

/// The topics the library emits (above), for a caller's help text and its check of names.
[[nodiscard]] const std::vector<std::string>& log_topics();

}  // namespace jamvib
