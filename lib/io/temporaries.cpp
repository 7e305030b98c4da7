#include "io/temporaries.hpp"

#include <unistd.h>

#include <array>
#include <atomic>
#include <cstring>
#include <map>
#include <mutex>

namespace jamvib::detail {

namespace {

// A slot is claimed (0 -> 1) by one writer, filled, then published (1 -> 2); a signal handler
// unlinks published slots only, so it never reads a half-copied path.
constexpr std::size_t kSlots = 64, kPathBytes = 4096;
struct Slot {
    std::atomic<int> state{0};  // 0 free, 1 being written, 2 published
    char path[kPathBytes];
};
std::array<Slot, kSlots> slots;
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler reads the slots' state");

// Temporary -> output, for messages only (the handler never reads it).
std::mutex targets_mutex;
std::map<std::string, std::string> targets;

}  // namespace

void register_temporary(const std::string& path, const std::string& target) noexcept {
    try {
        const std::lock_guard<std::mutex> lock(targets_mutex);
        targets[path] = target;
    } catch (...) {  // only a message loses the output's name
    }
    if (path.empty() || path.size() >= kPathBytes) return;
    for (Slot& s : slots) {
        int expected = 0;
        if (!s.state.compare_exchange_strong(expected, 1, std::memory_order_acquire)) continue;
        std::memcpy(s.path, path.c_str(), path.size() + 1);
        s.state.store(2, std::memory_order_release);
        return;
    }
}

void unregister_temporary(const std::string& path) noexcept {
    try {
        const std::lock_guard<std::mutex> lock(targets_mutex);
        targets.erase(path);
    } catch (...) {}
    for (Slot& s : slots) {
        int expected = 2;
        if (s.state.load(std::memory_order_acquire) != 2 || path != s.path) continue;
        if (s.state.compare_exchange_strong(expected, 1, std::memory_order_acquire))
            s.state.store(0, std::memory_order_release);
        return;
    }
}

std::string output_named_by(const std::string& path) {
    const std::lock_guard<std::mutex> lock(targets_mutex);
    std::string name = path;
    for (std::size_t hops = 0; hops < targets.size(); ++hops) {
        const auto it = targets.find(name);
        if (it == targets.end() || it->second.empty()) break;
        name = it->second;
    }
    return name;
}

void remove_pending_temporaries() noexcept {
    for (Slot& s : slots)
        if (s.state.load(std::memory_order_acquire) == 2) ::unlink(s.path);
}

}  // namespace jamvib::detail
