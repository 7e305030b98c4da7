#pragma once
// Internal: a team of T threads for hot loops split into T parts: the caller runs part 0 and
// T − 1 persistent workers run parts 1 … T − 1. A hand-off costs ~1 µs, so a phase must do
// tens of µs of work to pay (the callers' thresholds: fire.cpp, integrator.cpp,
// neighbors.cpp). Workers spin briefly between phases and then sleep on a futex
// (std::atomic::wait), so they cost nothing while the caller is idle. Results are
// reproducible for a given T when each part works on its own static range (range()) and
// partial results are combined in part order.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <utility>
#include <vector>

namespace jamvib::detail {

class ThreadTeam {
public:
    /// \p threads ≥ 1 parts; 1 runs every phase inline on the caller, with no thread.
    explicit ThreadTeam(unsigned threads) : size_(threads < 1 ? 1u : threads) {
        workers_.reserve(size_ - 1);
        try {
            for (unsigned part = 1; part < size_; ++part) workers_.emplace_back([this, part] { work(part); });
        } catch (...) {  // (no thread could be started: stop the ones that were)
            stop();
            throw;
        }
    }
    ~ThreadTeam() { stop(); }
    ThreadTeam(const ThreadTeam&) = delete;
    ThreadTeam& operator=(const ThreadTeam&) = delete;

    /// Number of parts of every phase (threads, the caller included).
    [[nodiscard]] unsigned size() const noexcept { return size_; }

    /// Part \p part of the static split of [0, n) into size() contiguous ranges
    /// [⌊n·t/T⌋, ⌊n·(t+1)/T⌋), of sizes differing by at most one; the same for every call
    /// with the same n and size().
    [[nodiscard]] std::pair<std::size_t, std::size_t> range(std::size_t n, unsigned part) const noexcept {
        return split(n, part, size_);
    }
    static std::pair<std::size_t, std::size_t> split(std::size_t n, unsigned part, unsigned parts) noexcept {
        return {n * part / parts, n * (part + 1) / parts};
    }

    /// Calls f(0) … f(size() − 1), concurrently (f(0) on the caller); returns when all have
    /// returned. f must not throw (catch inside and hand the exception back per part).
    template <class F>
    void run(F& f) {
        if (workers_.empty()) {
            f(0u);
            return;
        }
        context_ = &f;
        job_ = [](void* c, unsigned part) { (*static_cast<F*>(c))(part); };
        const std::uint64_t e = epoch_.fetch_add(1, std::memory_order_release) + 1;
        epoch_.notify_all();
        f(0u);
        wait_until(done_, e * (size_ - 1));
    }

private:
    /// Ends and joins the workers (idle: between phases).
    void stop() noexcept {
        if (workers_.empty()) return;
        job_ = nullptr;
        stop_.store(true, std::memory_order_relaxed);
        epoch_.fetch_add(1, std::memory_order_release);
        epoch_.notify_all();
        for (std::thread& w : workers_) w.join();
        workers_.clear();
    }
    static void wait_until(std::atomic<std::uint64_t>& a, std::uint64_t value) {
        for (int spin = 0; spin < 4000; ++spin) {  // (~0.2 ms of pause instructions)
            if (a.load(std::memory_order_acquire) == value) return;
#if defined(__x86_64__)
            __builtin_ia32_pause();
#endif
            // With more runnable threads than cores, the thread this one waits for may be
            // waiting for this core: give it up now and then (a no-op on an idle core).
            if (spin % 64 == 63) std::this_thread::yield();
        }
        for (std::uint64_t v = a.load(std::memory_order_acquire); v != value; v = a.load(std::memory_order_acquire))
            a.wait(v, std::memory_order_acquire);
    }
    void work(unsigned part) {
        std::uint64_t seen = 0;
        for (;;) {
            wait_until(epoch_, seen + 1);
            seen += 1;
            if (stop_.load(std::memory_order_relaxed)) return;
            job_(context_, part);
            // The last worker to finish wakes the caller (a counter of finished parts over
            // all phases: phase e is done at e·(T − 1)).
            if (done_.fetch_add(1, std::memory_order_acq_rel) + 1 == seen * (size_ - 1)) done_.notify_one();
        }
    }

    unsigned size_;
    std::vector<std::thread> workers_;
    std::atomic<std::uint64_t> epoch_{0}, done_{0};
    std::atomic<bool> stop_{false};
    void (*job_)(void*, unsigned) = nullptr;
    void* context_ = nullptr;
};

}  // namespace jamvib::detail
