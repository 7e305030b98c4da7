#pragma once
// Internal: how many parts a hot loop of a given size runs in.
#include <cstddef>

namespace jamvib::detail {

/// Threads for a loop over \p items work items (disks): \p requested (0: thread_count()),
/// but 1 below \p threaded_from items, and at most 2·items/threaded_from parts, so that no
/// part gets less work than half of the smallest threaded loop (the size where a hand-off
/// starts to pay, measured per loop: fire.cpp, integrator.cpp, neighbors.cpp).
unsigned threads_for(std::size_t items, unsigned requested, std::size_t threaded_from);

/// For tests: while alive, threads_for() treats every threaded_from as \p threaded_from
/// (e.g. 1, so a small test system runs on every requested thread).
class ThreadedFromOverride {
public:
    explicit ThreadedFromOverride(std::size_t threaded_from);
    ~ThreadedFromOverride();
    ThreadedFromOverride(const ThreadedFromOverride&) = delete;
    ThreadedFromOverride& operator=(const ThreadedFromOverride&) = delete;

private:
    std::size_t previous_;
};

}  // namespace jamvib::detail
