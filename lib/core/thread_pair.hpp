#pragma once
// Internal: a second thread for hot loops that split their work in two (the machine this
// library targets has two cores; the FIRE force loop at N ≥ 2e4 runs ~150 µs per step, so a
// hand-off of ~1 µs per phase pays). The worker spins briefly between phases and then
// sleeps on a futex (std::atomic::wait), so it costs nothing while the caller is idle.
#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <string>
#include <thread>

namespace jamvib::detail {

/// Number of threads for one process's hot loops: $JAMVIB_THREADS if set (1 or 2), else 2
/// when the machine has at least two hardware threads per MPI rank on this node
/// ($OMPI_COMM_WORLD_LOCAL_SIZE, OpenMPI), else 1.
inline unsigned hot_loop_threads() {
    if (const char* s = std::getenv("JAMVIB_THREADS")) return std::atoi(s) >= 2 ? 2u : 1u;
    unsigned ranks = 1;
    if (const char* s = std::getenv("OMPI_COMM_WORLD_LOCAL_SIZE")) ranks = unsigned(std::max(1, std::atoi(s)));
    return std::thread::hardware_concurrency() >= 2 * ranks ? 2u : 1u;
}

/// Runs a phase as part 0 on the calling thread and part 1 on a worker thread (or both
/// parts in turn on the caller if constructed with two_threads = false).
class ThreadPair {
public:
    explicit ThreadPair(bool two_threads) {
        if (two_threads) worker_ = std::thread([this] { work(); });
    }
    ~ThreadPair() {
        if (!worker_.joinable()) return;
        job_ = nullptr;
        stop_.store(true, std::memory_order_relaxed);
        epoch_.fetch_add(1, std::memory_order_release);
        epoch_.notify_one();
        worker_.join();
    }
    ThreadPair(const ThreadPair&) = delete;
    ThreadPair& operator=(const ThreadPair&) = delete;

    [[nodiscard]] bool threaded() const noexcept { return worker_.joinable(); }

    /// Calls f(0) and f(1), concurrently when threaded; returns when both have returned.
    /// f must not throw.
    template <class F>
    void run(F& f) {
        if (!worker_.joinable()) {
            f(0);
            f(1);
            return;
        }
        context_ = &f;
        job_ = [](void* c, int part) { (*static_cast<F*>(c))(part); };
        const unsigned e = epoch_.fetch_add(1, std::memory_order_release) + 1;
        epoch_.notify_one();
        f(0);
        wait_until(done_, e);
    }

private:
    static void wait_until(std::atomic<unsigned>& a, unsigned value) {
        for (int spin = 0; spin < 4000; ++spin) {  // (~0.2 ms of pause instructions)
            if (a.load(std::memory_order_acquire) == value) return;
#if defined(__x86_64__)
            __builtin_ia32_pause();
#endif
        }
        for (unsigned v = a.load(std::memory_order_acquire); v != value; v = a.load(std::memory_order_acquire))
            a.wait(v, std::memory_order_acquire);
    }
    void work() {
        unsigned seen = 0;
        for (;;) {
            wait_until(epoch_, seen + 1);
            seen += 1;
            if (stop_.load(std::memory_order_relaxed)) return;
            job_(context_, 1);
            done_.store(seen, std::memory_order_release);
            done_.notify_one();
        }
    }

    std::thread worker_;
    std::atomic<unsigned> epoch_{0}, done_{0};
    std::atomic<bool> stop_{false};
    void (*job_)(void*, int) = nullptr;
    void* context_ = nullptr;
};

}  // namespace jamvib::detail
