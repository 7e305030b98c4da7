#pragma once
// Internal: how the library emits its diagnostics through the logging hook (jamvib/log.hpp).
#include <cstddef>
#include <string_view>

#include "jamvib/log.hpp"

namespace jamvib::detail {

/// Formats a printf-style message and delivers it through log_message(). Callers go through
/// JAMVIB_LOG, which checks log_enabled() first, so that nothing is formatted (nor are the
/// arguments evaluated) while nobody listens.
void log_printf(LogLevel level, std::string_view topic, const char* format, ...) __attribute__((format(printf, 3, 4)));

/// How many messages log_printf() has formatted in this process (the unit test's check that
/// nothing is formatted without a handler).
std::size_t log_messages_formatted() noexcept;

}  // namespace jamvib::detail

/// Emits a printf-style message on \p topic at \p level if a handler would receive it.
#define JAMVIB_LOG(level, topic, ...)                                                                     \
    do {                                                                                                  \
        if (::jamvib::log_enabled(level, topic)) ::jamvib::detail::log_printf(level, topic, __VA_ARGS__); \
    } while (0)

/// JAMVIB_LOG at LogLevel::debug, the level of every trace the library emits.
#define JAMVIB_LOG_DEBUG(topic, ...) JAMVIB_LOG(::jamvib::LogLevel::debug, topic, __VA_ARGS__)
