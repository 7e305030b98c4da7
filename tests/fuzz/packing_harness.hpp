#pragma once
// The property the packing-reader fuzz targets check, shared by the deterministic mutation
// driver (run by ctest) and the optional libFuzzer entry point: reading any file either
// gives a packing that passes validation or throws jamvib::Error; never another exception,
// a crash, a hang or an unbounded allocation (the drivers cap time and memory).
#include <cstddef>
#include <cstdint>
#include <string>

namespace jamvib::fuzz {

enum class Outcome { accepted, refused };

/// Reads \p path with read_packing and checks the result. A jamvib::Error is a refusal; any
/// other exception, or an accepted packing that breaks an invariant, prints what happened
/// and aborts (so both drivers report it as a crash with the input kept).
Outcome read_and_check(const std::string& path);

/// Writes \p size bytes to \p path and runs read_and_check on it.
Outcome read_bytes_and_check(const std::uint8_t* data, std::size_t size, const std::string& path);

}  // namespace jamvib::fuzz
