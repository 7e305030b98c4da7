// The logging hook: which messages a handler receives from a jamming run, and that nothing is
// formatted while nobody listens (the library's own count of formatted messages).
#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/logging.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/log.hpp"

using namespace jamvib;

namespace {

// A small run of the Δφ protocol: it compresses, probes, steps and polishes, so FIRE, Newton
// and the protocol all trace (the large-N routes are not needed for that).
Packing small_run() {
    JammingOptions o;
    o.n = 32;
    o.delta_phi = 1e-3;
    o.seed = 3;
    return make_jammed_packing(o);
}

// Messages per topic, from any thread.
struct Recorder {
    std::mutex mutex;
    std::map<std::string, std::size_t> per_topic;
    std::size_t total = 0;
    bool all_debug = true;
    LogHandler handler() {
        return [this](LogLevel level, std::string_view topic, std::string_view message) {
            const std::lock_guard<std::mutex> lock(mutex);
            ++per_topic[std::string(topic)];
            ++total;
            all_debug = all_debug && level == LogLevel::debug;
            EXPECT_FALSE(message.empty());
            EXPECT_NE(message.back(), '\n');  // one line, the handler adds its own end
        };
    }
};

// Every test leaves the process without a handler.
class Log : public ::testing::Test {
protected:
    void TearDown() override { set_log_handler({}); }
};

bool same_positions(const Packing& a, const Packing& b) {
    return a.position == b.position && a.box.edges == b.box.edges;
}

}  // namespace

TEST_F(Log, NothingIsFormattedWithoutAHandler) {
    set_log_handler({});
    for (const std::string& topic : log_topics()) EXPECT_FALSE(log_enabled(LogLevel::debug, topic));
    const std::size_t before = detail::log_messages_formatted();
    small_run();
    EXPECT_EQ(detail::log_messages_formatted(), before);
}

TEST_F(Log, HandlerReceivesTheTopicsOfAJammingRun) {
    Recorder r;
    set_log_handler(r.handler(), LogFilter{LogLevel::warning, {"jamming", "fire", "newton"}});
    const std::size_t before = detail::log_messages_formatted();
    small_run();
    EXPECT_GT(r.per_topic["jamming"], 0u);
    EXPECT_GT(r.per_topic["fire"], 0u);
    EXPECT_GT(r.per_topic["newton"], 0u);
    EXPECT_EQ(r.per_topic.size(), 3u);  // nothing else (no "block": no eigensolver ran)
    EXPECT_TRUE(r.all_debug);
    // Every message formatted was delivered: none is built for a topic nobody asked for.
    EXPECT_EQ(detail::log_messages_formatted() - before, r.total);
}

TEST_F(Log, OnlyTheRequestedTopicIsFormatted) {
    Recorder r;
    set_log_handler(r.handler(), LogFilter{LogLevel::warning, {"fire"}});
    EXPECT_TRUE(log_enabled(LogLevel::debug, "fire"));
    EXPECT_FALSE(log_enabled(LogLevel::debug, "jamming"));
    EXPECT_TRUE(log_enabled(LogLevel::warning, "jamming"));  // warnings of every topic pass
    const std::size_t before = detail::log_messages_formatted();
    small_run();
    EXPECT_GT(r.per_topic["fire"], 0u);
    EXPECT_EQ(r.per_topic.size(), 1u);
    EXPECT_EQ(detail::log_messages_formatted() - before, r.total);
}

TEST_F(Log, WarningLevelFormatsNoTrace) {
    Recorder r;
    set_log_handler(r.handler(), LogFilter{LogLevel::warning, {}});
    const std::size_t before = detail::log_messages_formatted();
    small_run();
    EXPECT_EQ(r.total, 0u);
    EXPECT_EQ(detail::log_messages_formatted(), before);
}

TEST_F(Log, StarSelectsEveryTopic) {
    Recorder r;
    set_log_handler(r.handler(), LogFilter{LogLevel::warning, {"*"}});
    for (const std::string& topic : log_topics()) EXPECT_TRUE(log_enabled(LogLevel::debug, topic));
    small_run();
    EXPECT_EQ(r.per_topic.size(), 3u);
}

// Listening changes nothing: the packing is the same to the bit with a handler (even one
// that throws, whose exceptions are dropped) and without.
TEST_F(Log, LoggingDoesNotChangeTheResult) {
    const Packing quiet = small_run();
    std::size_t calls = 0;
    set_log_handler(
        [&](LogLevel, std::string_view, std::string_view) {
            ++calls;
            throw std::runtime_error("handler failure");
        },
        LogFilter{LogLevel::debug, {"*"}});
    Packing traced;
    EXPECT_NO_THROW(traced = small_run());
    EXPECT_GT(calls, 0u);
    EXPECT_TRUE(same_positions(quiet, traced));
}

// Messages from several threads while the handler is replaced: each reaches the old or the
// new handler exactly once.
TEST_F(Log, ThreadSafeDeliveryWhileReplaced) {
    std::atomic<std::size_t> first{0}, second{0};
    set_log_handler([&](LogLevel, std::string_view, std::string_view) { ++first; }, LogFilter{LogLevel::debug, {}});
    constexpr std::size_t threads = 4, per_thread = 2000;
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < threads; ++t)
        pool.emplace_back([] {
            for (std::size_t k = 0; k < per_thread; ++k) JAMVIB_LOG_DEBUG("jamming", "message %zu", k);
        });
    set_log_handler([&](LogLevel, std::string_view, std::string_view) { ++second; }, LogFilter{LogLevel::debug, {}});
    for (std::thread& t : pool) t.join();
    EXPECT_EQ(first + second, threads * per_thread);
}

TEST_F(Log, MessageIsFormattedAsPrintf) {
    std::string got;
    set_log_handler(
        [&](LogLevel, std::string_view topic, std::string_view m) { got = std::string(topic) + ": " + std::string(m); },
        LogFilter{LogLevel::debug, {}});
    JAMVIB_LOG_DEBUG("newton", "step %d residual %.2e", 3, 1.5e-9);
    EXPECT_EQ(got, "newton: step 3 residual 1.50e-09");
    // Longer than the formatter's stack buffer: formatted in full.
    const std::string long_word(2000, 'x');
    JAMVIB_LOG_DEBUG("newton", "%s|", long_word.c_str());
    EXPECT_EQ(got, "newton: " + long_word + "|");
}
