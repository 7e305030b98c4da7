#include "fuzz/limits.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace jamvib::fuzz {

namespace {
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif
}  // namespace

void cap_address_space(rlim_t extra) {
    if (kAddressSanitizer) return;
    std::ifstream status("/proc/self/status");
    std::string key;
    rlim_t used_kb = 0;
    while (status >> key)
        if (key == "VmSize:") {
            status >> used_kb;
            break;
        }
    const rlimit limit{used_kb * 1024 + extra, used_kb * 1024 + extra};
    if (used_kb == 0 || ::setrlimit(RLIMIT_AS, &limit) != 0) {
        std::fprintf(stderr, "fuzz: cannot cap the address space\n");
        std::exit(1);
    }
}

void arm_alarm(unsigned seconds) { ::alarm(seconds); }

}  // namespace jamvib::fuzz
