// Deterministic mutation fuzzing of the packing reader (issue 25), run by ctest:
//
//   fuzz_packing_reader CORPUS_DIR ITERATIONS [SEED]
//
// Each iteration takes a corpus file (tests/fuzz/corpus), applies up to four mutations,
// byte-level (truncate, flip bits, overwrite or duplicate a range, splice in another seed)
// or structural through HDF5 (resize or delete a dataset, set an element or an attribute to
// a hostile value, declare huge extents that are not stored), and checks with the shared
// harness that the read succeeds with a valid packing or throws jamvib::Error. The address
// space is capped (setrlimit) and each read has an alarm, so an unbounded allocation or a
// hang fails the test too. The same SEED gives the same inputs.
#include <hdf5.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "fuzz/limits.hpp"
#include "fuzz/packing_harness.hpp"
#include "io/h5file.hpp"

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;
using Rng = std::mt19937_64;

namespace {

// Per read: the corpus packings load in milliseconds.
constexpr unsigned kSecondsPerRead = 20;
// Beyond the address space in use at start: the largest read a corpus-sized file justifies
// (deflate's 1032:1 on 100 KB) is about 100 MB.
constexpr rlim_t kExtraAddressSpace = rlim_t(1) << 30;

Bytes load(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return Bytes(std::istreambuf_iterator<char>(in), {});
}

void save(const std::string& path, const Bytes& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

std::size_t below(Rng& rng, std::size_t n) { return n == 0 ? 0 : std::size_t(rng() % n); }

// Byte-level mutations.
void mutate_bytes(Rng& rng, Bytes& b, const std::vector<Bytes>& corpus) {
    if (b.empty()) return;
    switch (below(rng, 5)) {
        case 0:  // truncate
            b.resize(below(rng, b.size()));
            break;
        case 1:  // flip 1 to 8 bits
            for (std::size_t k = 0, m = 1 + below(rng, 8); k < m; ++k)
                b[below(rng, b.size())] ^= std::uint8_t(1u << below(rng, 8));
            break;
        case 2: {  // overwrite a range with 0x00, 0xff or random bytes
            const std::size_t at = below(rng, b.size()), len = std::min(b.size() - at, 1 + below(rng, 64));
            const int kind = int(below(rng, 3));
            for (std::size_t k = at; k < at + len; ++k)
                b[k] = kind == 0 ? 0x00 : kind == 1 ? 0xff : std::uint8_t(rng());
            break;
        }
        case 3: {  // duplicate a range in place
            const std::size_t at = below(rng, b.size()), len = std::min(b.size() - at, 1 + below(rng, 256));
            const Bytes piece(b.begin() + std::ptrdiff_t(at), b.begin() + std::ptrdiff_t(at + len));
            b.insert(b.begin() + std::ptrdiff_t(below(rng, b.size())), piece.begin(), piece.end());
            break;
        }
        default: {  // splice a range of another seed at the same offset
            const Bytes& other = corpus[below(rng, corpus.size())];
            const std::size_t at = below(rng, std::min(b.size(), other.size()));
            const std::size_t len = std::min({b.size() - at, other.size() - at, 1 + below(rng, 512)});
            std::copy_n(other.begin() + std::ptrdiff_t(at), len, b.begin() + std::ptrdiff_t(at));
        }
    }
}

const char* const kDatasets[] = {"/particles/all/position",  "/particles/all/diameter", "/particles/all/mass",
                                 "/particles/all/species",   "/particles/all/rattler",  "/particles/all/fixed",
                                 "/particles/all/box/edges", "/connectivity/contacts",  "/particles/all/position_low"};
const char* const kAttributes[] = {"phi", "phi_j", "delta_phi", "seed", "diameter_ratio", "alpha", "sides"};

double hostile_value(Rng& rng) {
    static const double values[] = {std::numeric_limits<double>::quiet_NaN(),
                                    INFINITY,
                                    -INFINITY,
                                    0.0,
                                    -1.0,
                                    1.0,
                                    7.0,
                                    256.0,
                                    1e-300,
                                    1e300,
                                    1e9,
                                    -1e-12,
                                    3e9,
                                    0.5,
                                    2.0,
                                    1e-3,
                                    1e3};
    return values[below(rng, std::size(values))];
}

bool exists(hid_t file, const std::string& path) {
    std::size_t start = 1;
    while (true) {
        const auto end = path.find('/', start);
        const std::string partial = path.substr(0, end);
        if (H5Lexists(file, partial.c_str(), H5P_DEFAULT) <= 0) return false;
        if (end == std::string::npos) return true;
        start = end + 1;
    }
}

// At most 2^22 values: what the driver itself may allocate for a mutation.
bool small(const std::vector<hsize_t>& dims) {
    hsize_t count = 1;
    for (hsize_t v : dims) {
        if (v > (hsize_t(1) << 22) || count * v > (hsize_t(1) << 22)) return false;
        count *= v;
    }
    return true;
}

std::vector<double> read_all(hid_t file, const std::string& name, std::vector<hsize_t>& dims) {
    hid_t d = H5Dopen2(file, name.c_str(), H5P_DEFAULT);
    if (d < 0) return {};
    hid_t s = H5Dget_space(d);
    const int rank = H5Sget_simple_extent_ndims(s);
    dims.assign(std::size_t(std::max(rank, 0)), 0);
    if (rank > 0) H5Sget_simple_extent_dims(s, dims.data(), nullptr);
    hsize_t count = 1;
    for (hsize_t v : dims) count = v && count > (hsize_t(1) << 24) / v ? (hsize_t(1) << 25) : count * v;
    std::vector<double> out;
    if (count <= (hsize_t(1) << 24)) {
        out.resize(count);
        if (count && H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) out.clear();
    }
    H5Sclose(s);
    H5Dclose(d);
    return out;
}

// Creates \p name with \p dims: written values, or (unstored) chunked extents.
void create(hid_t file, const std::string& name, const std::vector<hsize_t>& dims, const std::vector<double>* values,
            bool integer, bool compress) {
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_obj_track_times(dcpl, false);
    if (!values || compress) {
        std::vector<hsize_t> chunk = dims;
        for (hsize_t& c : chunk) c = std::clamp<hsize_t>(c, 1, 4096);
        H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
        if (compress) H5Pset_deflate(dcpl, 9);
    }
    hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
    H5Pset_create_intermediate_group(lcpl, 1);
    hid_t d =
        H5Dcreate2(file, name.c_str(), integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE, space, lcpl, dcpl, H5P_DEFAULT);
    if (d >= 0 && values && !values->empty()) {
        if (integer) {
            std::vector<std::int64_t> v(values->size());
            for (std::size_t k = 0; k < v.size(); ++k)
                v[k] = std::isfinite((*values)[k]) && std::abs((*values)[k]) < 9e18 ? std::int64_t((*values)[k]) : -1;
            H5Dwrite(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
        } else {
            H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values->data());
        }
    }
    if (d >= 0) H5Dclose(d);
    H5Pclose(lcpl);
    H5Pclose(dcpl);
    H5Sclose(space);
}

// Structural mutations, through HDF5 on a copy in \p path. Returns false if the file does
// not open (then the byte-level mutations have already made it unreadable).
bool mutate_structure(Rng& rng, const std::string& path) {
    hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    if (file < 0) return false;
    const std::string name = kDatasets[below(rng, std::size(kDatasets))];
    const bool integer = name.find("species") != std::string::npos || name.find("rattler") != std::string::npos
                         || name.find("fixed") != std::string::npos || name.find("contacts") != std::string::npos;
    std::vector<hsize_t> dims;
    std::vector<double> values = exists(file, name) ? read_all(file, name, dims) : std::vector<double>{};
    switch (below(rng, 7)) {
        case 0:  // delete a dataset, a group or the parameters
            if (exists(file, name)) H5Ldelete(file, name.c_str(), H5P_DEFAULT);
            else if (exists(file, "/parameters")) H5Ldelete(file, "/parameters", H5P_DEFAULT);
            break;
        case 1: {  // one element set to a hostile value
            if (values.empty()) break;
            values[below(rng, values.size())] = hostile_value(rng);
            H5Ldelete(file, name.c_str(), H5P_DEFAULT);
            create(file, name, dims, &values, integer, false);
            break;
        }
        case 2: {  // a resized first dimension (rows dropped, repeated, or zero)
            if (dims.empty()) break;
            hsize_t row = 1;
            for (std::size_t k = 1; k < dims.size(); ++k) row *= dims[k];
            const hsize_t choices[] = {0, dims[0] / 2, dims[0] + 1, 2 * dims[0]};
            const hsize_t rows = choices[below(rng, 4)];
            if (!small({rows, row})) break;
            std::vector<double> resized(rows * row);
            for (std::size_t k = 0; k < resized.size(); ++k)
                resized[k] = values.empty() ? 0.0 : values[k % values.size()];
            dims[0] = rows;
            if (!small(dims)) break;  // the driver's own memory, on a dataset earlier mutations made huge
            H5Ldelete(file, name.c_str(), H5P_DEFAULT);
            create(file, name, dims, &resized, integer, false);
            break;
        }
        case 3: {  // huge extents that are not stored, or zeros that compress 1000-fold
            if (dims.empty()) dims = {16};
            const bool compress = below(rng, 2) == 0;
            dims[0] = compress ? 1u << 20 : hsize_t(2e8);
            if (compress && !small(dims)) break;
            if (exists(file, name)) H5Ldelete(file, name.c_str(), H5P_DEFAULT);
            std::vector<double> zeros;
            if (compress) {
                hsize_t count = 1;
                for (hsize_t v : dims) count *= v;
                zeros.assign(count, 0.0);
            }
            create(file, name, dims, compress ? &zeros : nullptr, integer, compress);
            break;
        }
        case 4: {  // every value scaled
            if (values.empty()) break;
            const double factors[] = {-1.0, 1e-6, 1e6, 0.5, 3.0};
            const double factor = factors[below(rng, 5)];
            for (double& v : values) v *= factor;
            H5Ldelete(file, name.c_str(), H5P_DEFAULT);
            create(file, name, dims, &values, integer, false);
            break;
        }
        case 5: {  // a /parameters attribute set to a hostile number or a string
            const char* attribute = kAttributes[below(rng, std::size(kAttributes))];
            if (!exists(file, "/parameters")) break;
            hid_t g = H5Oopen(file, "/parameters", H5P_DEFAULT);
            if (H5Aexists(g, attribute) > 0) H5Adelete(g, attribute);
            hid_t space = H5Screate(H5S_SCALAR);
            if (below(rng, 4) == 0) {
                hid_t type = H5Tcopy(H5T_C_S1);
                H5Tset_size(type, 6);
                hid_t a = H5Acreate2(g, attribute, type, space, H5P_DEFAULT, H5P_DEFAULT);
                H5Awrite(a, type, "double");
                H5Aclose(a);
                H5Tclose(type);
            } else {
                const double v = hostile_value(rng);
                hid_t a = H5Acreate2(g, attribute, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT);
                H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
                H5Aclose(a);
            }
            H5Sclose(space);
            H5Oclose(g);
            break;
        }
        default: {  // the box boundary attribute replaced
            if (!exists(file, "/particles/all/box")) break;
            hid_t g = H5Oopen(file, "/particles/all/box", H5P_DEFAULT);
            const char* attribute = below(rng, 2) ? "boundary" : "dimension";
            if (H5Aexists(g, attribute) > 0) H5Adelete(g, attribute);
            hid_t space = H5Screate(H5S_SCALAR);
            const std::int64_t v = std::int64_t(below(rng, 4));
            hid_t a = H5Acreate2(g, attribute, H5T_NATIVE_INT64, space, H5P_DEFAULT, H5P_DEFAULT);
            H5Awrite(a, H5T_NATIVE_INT64, &v);
            H5Aclose(a);
            H5Sclose(space);
            H5Oclose(g);
        }
    }
    H5Fclose(file);
    return true;
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: %s CORPUS_DIR ITERATIONS [SEED]\n", argv[0]);
        return 2;
    }
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    std::vector<fs::path> names;
    for (const auto& e : fs::directory_iterator(argv[1]))
        if (e.path().extension() == ".h5") names.push_back(e.path());
    std::sort(names.begin(), names.end());
    if (names.empty()) {
        std::fprintf(stderr, "fuzz: no .h5 files in %s\n", argv[1]);
        return 2;
    }
    std::vector<Bytes> corpus;
    for (const auto& n : names) corpus.push_back(load(n));
    const long iterations = std::atol(argv[2]);
    Rng rng(argc > 3 ? std::strtoull(argv[3], nullptr, 10) : 25);

    const fs::path scratch = fs::temp_directory_path() / ("jamvib-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(scratch);
    const std::string input = (scratch / "input.h5").string();
    jamvib::fuzz::cap_address_space(kExtraAddressSpace);
    // A hang is killed by SIGALRM's default action, which ctest reports as a failure.
    long accepted = 0, refused = 0;
    // Every seed as it is first: the valid ones must load, the broken ones must be refused.
    for (std::size_t k = 0; k < names.size(); ++k) {
        jamvib::fuzz::arm_alarm(kSecondsPerRead);
        const bool valid = names[k].filename().string().rfind("valid-", 0) == 0;
        const auto outcome = jamvib::fuzz::read_and_check(names[k].string());
        if ((outcome == jamvib::fuzz::Outcome::accepted) != valid) {
            std::fprintf(stderr, "fuzz: seed %s was %s\n", names[k].c_str(), valid ? "refused" : "accepted");
            return 1;
        }
    }
    // Mutations of valid seeds reach the checks behind the first refusal: most picks are valid.
    std::vector<std::size_t> valid_seeds;
    for (std::size_t k = 0; k < names.size(); ++k)
        if (names[k].filename().string().rfind("valid-", 0) == 0) valid_seeds.push_back(k);
    for (long it = 0; it < iterations; ++it) {
        const std::size_t pick = !valid_seeds.empty() && below(rng, 5) < 3 ? valid_seeds[below(rng, valid_seeds.size())]
                                                                           : below(rng, corpus.size());
        // Structural mutations first, on an intact file: HDF5 itself may crash when asked to
        // modify a file whose bytes are damaged (the reader only reads).
        const std::size_t structural = below(rng, 3), byte_level = structural == 0 ? 1 + below(rng, 2) : below(rng, 3);
        save(input, corpus[pick]);
        for (std::size_t m = 0; m < structural; ++m) mutate_structure(rng, input);
        if (byte_level > 0) {
            Bytes bytes = load(input);
            for (std::size_t m = 0; m < byte_level; ++m) mutate_bytes(rng, bytes, corpus);
            save(input, bytes);
        }
        jamvib::fuzz::arm_alarm(kSecondsPerRead);
        const auto outcome = jamvib::fuzz::read_and_check(input);
        (outcome == jamvib::fuzz::Outcome::accepted ? accepted : refused) += 1;
        if (it % 500 == 0)
            std::fprintf(stderr, "fuzz: iteration %ld (seed file %s)\n", it, names[pick].filename().c_str());
    }
    jamvib::fuzz::arm_alarm(0);
    std::error_code ec;
    fs::remove_all(scratch, ec);
    std::printf("fuzz: %ld mutated reads: %ld accepted, %ld refused with jamvib::Error\n", iterations, accepted,
                refused);
    return 0;
}
