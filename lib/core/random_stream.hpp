#pragma once
// Counter-based random numbers: every stream is keyed by (seed, particle, ...) and never by the
// rank or thread that draws it (STYLE rule 8), so results do not depend on the layout.
#include <cstdint>

namespace jamvib::detail {

/// SplitMix64's output of x + γ (γ = 2^64/φ): a bijection with full avalanche, used to hash
/// keys into independent streams.
constexpr std::uint64_t splitmix64(std::uint64_t x) noexcept {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

/// The SplitMix64 sequence from \p state: next() = splitmix64(state), then state += γ.
struct SplitMix64 {
    std::uint64_t state;
    std::uint64_t next() noexcept {
        const std::uint64_t z = splitmix64(state);
        state += 0x9e3779b97f4a7c15ULL;
        return z;
    }
    /// Uniform in the open interval (0, 1), 53 random bits.
    double uniform() noexcept { return (double(next() >> 11) + 0.5) * 0x1.0p-53; }
};

}  // namespace jamvib::detail
