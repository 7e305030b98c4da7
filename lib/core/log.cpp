#include "jamvib/log.hpp"

#include <algorithm>
#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <memory>
#include <mutex>

#include "core/logging.hpp"

namespace jamvib {

namespace {

struct LogState {
    LogHandler handler;
    LogFilter filter;
    bool every_topic = false;  ///< "*" among the verbose topics
};

// The installed state is immutable: replacing it swaps the pointer, so a message being
// delivered keeps the handler it started with.
std::mutex state_mutex;
std::shared_ptr<const LogState> state;
std::atomic<bool> installed{false};
std::atomic<std::size_t> formatted{0};

std::shared_ptr<const LogState> current_state() {
    const std::lock_guard<std::mutex> lock(state_mutex);
    return state;
}

bool accepts(const LogState& s, LogLevel level, std::string_view topic) {
    if (level >= s.filter.level || s.every_topic) return true;
    const auto& topics = s.filter.verbose_topics;
    return std::find(topics.begin(), topics.end(), topic) != topics.end();
}

void deliver(const LogState& s, LogLevel level, std::string_view topic, std::string_view message) {
    try {
        s.handler(level, topic, message);
    } catch (...) {  // (documented: a diagnostic never stops a computation)
    }
}

}  // namespace

void set_log_handler(LogHandler handler, LogFilter filter) {
    std::shared_ptr<const LogState> next;
    if (handler) {
        const bool every =
            std::find(filter.verbose_topics.begin(), filter.verbose_topics.end(), "*") != filter.verbose_topics.end();
        next = std::make_shared<const LogState>(LogState{std::move(handler), std::move(filter), every});
    }
    const std::lock_guard<std::mutex> lock(state_mutex);
    state = std::move(next);
    installed.store(state != nullptr, std::memory_order_release);
}

bool log_enabled(LogLevel level, std::string_view topic) noexcept {
    if (!installed.load(std::memory_order_acquire)) return false;
    const std::shared_ptr<const LogState> s = current_state();
    return s && accepts(*s, level, topic);
}

void log_message(LogLevel level, std::string_view topic, std::string_view message) {
    if (!installed.load(std::memory_order_acquire)) return;
    const std::shared_ptr<const LogState> s = current_state();
    if (s && accepts(*s, level, topic)) deliver(*s, level, topic, message);
}

const std::vector<std::string>& log_topics() {
    static const std::vector<std::string> topics = {"jamming", "fire", "newton", "block"};
    return topics;
}

namespace detail {

void log_printf(LogLevel level, std::string_view topic, const char* format, ...) {
    formatted.fetch_add(1, std::memory_order_relaxed);
    char buffer[512];
    std::va_list args;
    va_start(args, format);
    std::va_list again;
    va_copy(again, args);
    const int length = std::vsnprintf(buffer, sizeof buffer, format, args);
    va_end(args);
    std::string text;
    if (length >= int(sizeof buffer)) {
        text.resize(std::size_t(length) + 1);
        std::vsnprintf(text.data(), text.size(), format, again);
        text.resize(std::size_t(length));
    } else if (length > 0) {
        text.assign(buffer, std::size_t(length));
    }
    va_end(again);
    log_message(level, topic, text);
}

std::size_t log_messages_formatted() noexcept { return formatted.load(std::memory_order_relaxed); }

}  // namespace detail

}  // namespace jamvib
