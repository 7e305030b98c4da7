#include "jamvib/threads.hpp"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <string>
#include <thread>

#include "core/thread_policy.hpp"

namespace jamvib {

namespace {
std::atomic<unsigned> library_threads{0};            // 0: hardware_threads_per_rank()
std::atomic<std::size_t> threaded_from_override{0};  // 0: none

// A positive integer from the environment variable \p name, else 0.
unsigned positive_from_environment(const char* name) {
    const char* s = std::getenv(name);
    if (s == nullptr) return 0;
    char* end = nullptr;
    const long v = std::strtol(s, &end, 10);
    return (end != s && *end == '\0' && v > 0 && v < 1'000'000) ? unsigned(v) : 0u;
}
}  // namespace

unsigned hardware_threads_per_rank() {
    const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
    unsigned ranks = 1;
    for (const char* name : {"OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS", "SLURM_NTASKS_PER_NODE"})
        if (const unsigned r = positive_from_environment(name)) {
            ranks = r;
            break;
        }
    return std::max(1u, hardware / ranks);
}

void set_thread_count(unsigned threads) { library_threads.store(threads, std::memory_order_relaxed); }

unsigned thread_count() {
    const unsigned set = library_threads.load(std::memory_order_relaxed);
    return set > 0 ? set : hardware_threads_per_rank();
}

namespace detail {

unsigned threads_for(std::size_t items, unsigned requested, std::size_t threaded_from) {
    const std::size_t forced = threaded_from_override.load(std::memory_order_relaxed);
    if (forced > 0) threaded_from = forced;
    const unsigned wanted = requested > 0 ? requested : thread_count();
    if (wanted <= 1 || items < threaded_from || items < 2) return 1;
    const std::size_t most = std::max<std::size_t>(2, 2 * items / std::max<std::size_t>(1, threaded_from));
    return unsigned(std::min<std::size_t>({wanted, most, items}));
}

ThreadedFromOverride::ThreadedFromOverride(std::size_t threaded_from)
    : previous_(threaded_from_override.exchange(threaded_from, std::memory_order_relaxed)) {}
ThreadedFromOverride::~ThreadedFromOverride() { threaded_from_override.store(previous_, std::memory_order_relaxed); }

}  // namespace detail
}  // namespace jamvib
