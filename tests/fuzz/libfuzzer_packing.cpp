// libFuzzer entry point over the packing reader, sharing the harness of the ctest driver
// (optional: configure with clang and -DJAMVIB_LIBFUZZER=ON). Build it with
//
//   CXX=clang++ CC=clang cmake -S . -B build/fuzz -DJAMVIB_LIBFUZZER=ON
//   cmake --build build/fuzz -j2 --target fuzz_packing_libfuzzer
//
// and run it on a copy of the corpus, since libFuzzer adds the inputs it finds to its first
// directory:
//
//   cp -r tests/fuzz/corpus /tmp/corpus && build/fuzz/tests/fuzz_packing_libfuzzer /tmp/corpus -max_total_time=60
//   -rss_limit_mb=2048
#include <hdf5.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz/packing_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::string path = "/tmp/jamvib-libfuzzer-" + std::to_string(::getpid()) + ".h5";
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    (void)jamvib::fuzz::read_bytes_and_check(data, size, path);
    return 0;
}
