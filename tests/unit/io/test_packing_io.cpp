// Packing files: round trips, files written by others, and rejection of bad input.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <numeric>
#include <thread>

#include "io/h5file.hpp"
#include "io/packing_file.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "support/scratch_directory.hpp"

using namespace jamvib;
namespace fs = std::filesystem;

namespace {
// This process's scratch directory, removed when the test process exits (ctest runs each
// test in a process of its own, so each leaves nothing behind in the temp directory).
std::string scratch(const std::string& name) { return testing_scratch::scratch_path(name); }

Packing small_packing() {
    JammingOptions o;
    o.n = 16;
    o.delta_phi = 1e-3;
    o.seed = 4;
    return make_jammed_packing(o);
}

// Writes a minimal H5MD file by hand with the given arrays, as another program would.
void write_foreign(const std::string& path, const std::vector<double>& pos, const std::vector<double>& dia,
                   std::vector<double> edges = {3.0, 3.0}, bool time_dependent = false) {
    h5::File f = h5::File::create(path);
    const hsize_t n = dia.size();
    const hsize_t cols = pos.size() % 2 == 0 ? 2 : 1, rows = pos.size() / cols;
    if (time_dependent) {
        std::vector<double> two = pos;  // frame 0 = garbage offsets, frame 1 = the real one
        for (double& v : two) v += 0.25;
        two.insert(two.end(), pos.begin(), pos.end());
        f.write("/particles/all/position/value", two, {2, rows, cols});
        f.write("/particles/all/position/step", std::vector<std::int64_t>{0, 10}, {2});
    } else {
        f.write("/particles/all/position", pos, {rows, cols});
    }
    f.write("/particles/all/diameter", dia, {n});
    f.make_group("/particles/all/box");
    f.write_attribute("/particles/all/box", "dimension", std::int64_t(2));
    f.write_attribute("/particles/all/box", "boundary", std::vector<std::string>{"periodic", "periodic"});
    f.write("/particles/all/box/edges", edges, {hsize_t(edges.size())});
    f.close();
}

std::string expect_input_error(const std::string& path) {
    try {
        (void)read_packing(path);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input) << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no error for " << path;
    return {};
}
}  // namespace

TEST(PackingIO, RoundTripIsExact) {
    const Packing p = small_packing();
    const std::string path = scratch("round.h5");
    write_packing(path, p);
    const Packing q = read_packing(path);
    // Bit-exact: HDF5 stores the doubles as they are.
    EXPECT_EQ(q.position, p.position);
    EXPECT_EQ(q.diameter, p.diameter);
    EXPECT_EQ(q.contacts, p.contacts);
    EXPECT_EQ(q.rattler, p.rattler);
    EXPECT_EQ(q.box.edges, p.box.edges);
    EXPECT_EQ(q.parameters.phi_j, p.parameters.phi_j);
    EXPECT_EQ(q.parameters.delta_phi, p.parameters.delta_phi);
    EXPECT_EQ(q.parameters.seed, p.parameters.seed);
}

TEST(PackingIO, ForeignFilesLoadIncludingTimeDependentGroups) {
    const std::vector<double> pos{0.5, 0.5, 1.6, 0.5, 0.5, 1.7, 1.6, 1.6};
    const std::vector<double> dia{1.0, 1.0, 1.4, 1.4};
    const std::string a = scratch("foreign.h5"), b = scratch("foreign-td.h5");
    write_foreign(a, pos, dia);
    write_foreign(b, pos, dia, {3.0, 3.0}, true);
    const Packing pa = read_packing(a), pb = read_packing(b);
    EXPECT_EQ(pa.position, pos);
    EXPECT_EQ(pb.position, pos);  // the last frame
    EXPECT_EQ(pa.mass, std::vector<double>(4, 1.0));
    EXPECT_FALSE(pa.contacts.empty());  // computed when absent
}

TEST(PackingIO, BadFilesAreInputErrorsNamingTheProblem) {
    const std::vector<double> pos{0.5, 0.5, 1.6, 0.5};
    EXPECT_NE(expect_input_error(scratch("missing.h5")).find("no such file"), std::string::npos);
    {
        std::ofstream(scratch("text.h5")) << "not hdf5";
        EXPECT_NE(expect_input_error(scratch("text.h5")).find("not an HDF5 file"), std::string::npos);
    }
    {
        const Packing p = small_packing();
        const std::string full = scratch("full.h5"), cut = scratch("cut.h5");
        write_packing(full, p);
        const auto size = fs::file_size(full);
        fs::copy_file(full, cut, fs::copy_options::overwrite_existing);
        fs::resize_file(cut, size / 2);
        expect_input_error(cut);
    }
    struct Case {
        std::string name;
        std::vector<double> pos, dia, edges;
        std::string message;
    };
    const double nan = std::nan("");
    const std::vector<Case> cases{
        {"nan.h5", {0.5, nan, 1.6, 0.5}, {1.0, 1.0}, {3.0, 3.0}, "NaN"},
        {"inf.h5", {0.5, 0.5, INFINITY, 0.5}, {1.0, 1.0}, {3.0, 3.0}, "NaN or infinite"},
        {"negdia.h5", pos, {1.0, -1.0}, {3.0, 3.0}, "diameter of particle 1"},
        {"zerobox.h5", pos, {1.0, 1.0}, {0.0, 3.0}, "box edge 0"},
        {"shape.h5", {0.5, 0.5, 1.6}, {1.0, 1.0, 1.0}, {3.0, 3.0}, "shape"},
        {"count.h5", pos, {1.0, 1.0, 1.0}, {3.0, 3.0}, "diameter"},
        {"coincident.h5", {0.5, 0.5, 0.5, 0.5}, {1.0, 1.0}, {3.0, 3.0}, "coincide"},
    };
    for (const Case& c : cases) {
        const std::string path = scratch(c.name);
        write_foreign(path, c.pos, c.dia, c.edges);
        EXPECT_NE(expect_input_error(path).find(c.message), std::string::npos) << c.name;
    }
    {
        const std::string path = scratch("nodia.h5");
        h5::File f = h5::File::create(path);
        f.write("/particles/all/position", pos, {2, 2});
        f.close();
        EXPECT_NE(expect_input_error(path).find("/particles/all/diameter"), std::string::npos);
    }
}

TEST(PackingIO, FailedWriteLeavesNothingAndKeepsTheOldFile) {
    const Packing p = small_packing();
    const std::string path = scratch("keep.h5");
    write_packing(path, p);
    const auto before = fs::file_size(path);
    Packing bad = p;
    bad.diameter[0] = -1.0;  // rejected by validation before anything is written
    EXPECT_THROW(write_packing(path, bad), Error);
    EXPECT_EQ(fs::file_size(path), before);
    for (const auto& e : fs::directory_iterator(fs::path(path).parent_path()))
        EXPECT_EQ(e.path().filename().string().find(".keep.h5.tmp"), std::string::npos);
    // Reading and writing the same path: the input survives until the new file is complete.
    const Packing q = read_packing(path);
    write_packing(path, q);
    EXPECT_EQ(read_packing(path).position, p.position);
}

// A write that fails inside a temporary names the output the user asked for, through a
// temporary of a temporary too (the CLI writes a file's extra attributes before one commit),
// never the hidden temporary's name.
TEST(PackingIO, FailedWriteInATemporaryNamesTheOutput) {
    const std::string path = scratch("named out.h5");
    AtomicOutput outer(path);
    AtomicOutput inner(outer.temporary_path());
    for (const std::string& temporary : {outer.temporary_path(), inner.temporary_path()}) {
        h5::File f = h5::File::create(temporary);
        f.write("/x", std::vector<double>{1.0}, {1});
        try {
            f.make_group("/x/y");  // a group below a dataset: HDF5 refuses it
            ADD_FAILURE() << "no error";
        } catch (const Error& e) {
            const std::string message = e.what();
            EXPECT_EQ(message.rfind(path + ": cannot create group /x/y", 0), 0u) << message;
            EXPECT_EQ(message.find(".tmp."), std::string::npos) << message;
        }
    }
}

namespace {
// Replaces (or creates) one dataset of an existing file, as an editing tool would.
template <class T>
void rewrite(const std::string& path, const std::string& dataset, const std::vector<T>& values,
             const std::vector<hsize_t>& dims) {
    h5::File f = h5::File::open_write(path);
    if (f.exists(dataset)) {
        hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        f.close();
        ASSERT_GE(H5Ldelete(id, dataset.c_str(), H5P_DEFAULT), 0);
        H5Fclose(id);
        f = h5::File::open_write(path);
    }
    f.write(dataset, values, dims);
    f.close();
}

std::vector<std::int64_t> flat(const std::vector<Contact>& contacts) {
    std::vector<std::int64_t> out;
    for (const Contact& c : contacts) out.insert(out.end(), {c[0], c[1]});
    return out;
}

void expect_refused(const std::string& path, const std::string& fragment) {
    const std::string message = expect_input_error(path);
    EXPECT_NE(message.find(fragment), std::string::npos) << message;
    EXPECT_NE(message.find(path), std::string::npos) << message;
}
}  // namespace

TEST(PackingIO, IdenticalDataGivesByteIdenticalFiles) {
    // HDF5 stamps objects with their creation time in seconds unless told not to: the two
    // writes straddle a second boundary, so a timestamp anywhere would differ.
    const Packing p = small_packing();
    const std::string a = scratch("same-a.h5"), b = scratch("same-b.h5");
    write_packing(a, p);
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));
    write_packing(b, p);
    auto bytes = [](const std::string& path) {
        std::ifstream in(path, std::ios::binary);
        return std::string(std::istreambuf_iterator<char>(in), {});
    };
    const std::string first = bytes(a), second = bytes(b);
    ASSERT_GT(first.size(), 1000u);
    EXPECT_TRUE(first == second) << "the files differ in "
                                 << std::inner_product(first.begin(), first.end(), second.begin(), 0, std::plus<>(),
                                                       std::not_equal_to<>())
                                 << " bytes";
}

TEST(PackingIO, ContactListsMustMatchTheGeometry) {
    const Packing p = small_packing();
    const std::string good = scratch("contacts.h5");
    write_packing(good, p);
    ASSERT_FALSE(p.contacts.empty());
    auto edited = [&](const std::string& name, std::vector<Contact> contacts) {
        const std::string path = scratch(name);
        fs::copy_file(good, path, fs::copy_options::overwrite_existing);
        rewrite(path, "/connectivity/contacts", flat(contacts), {hsize_t(contacts.size()), 2});
        return path;
    };
    std::vector<Contact> doubled = p.contacts;
    doubled.push_back(p.contacts[0]);
    expect_refused(edited("dup.h5", doubled), "more times than it has images in contact");
    std::vector<Contact> half;
    for (std::size_t k = 0; k < p.contacts.size(); k += 2) half.push_back(p.contacts[k]);
    expect_refused(edited("half.h5", half), "misses the contact");
    // A pair that does not touch, chosen by its distance (brute force over images).
    std::vector<Contact> extra = p.contacts;
    for (std::size_t j = 1; j < p.size(); ++j) {
        double dx, dy;
        p.separation(0, j, dx, dy);
        if (std::hypot(dx, dy) > 1.5 * p.sigma(0, j)) {
            extra.push_back({0, std::int64_t(j)});
            break;
        }
    }
    ASSERT_EQ(extra.size(), p.contacts.size() + 1);
    expect_refused(edited("far.h5", extra), "which do not touch");
    // Listed in reverse order and as (j, i): the same network, accepted.
    std::vector<Contact> reversed(p.contacts.rbegin(), p.contacts.rend());
    for (Contact& c : reversed) std::swap(c[0], c[1]);
    EXPECT_EQ(read_packing(edited("reversed.h5", reversed)).contacts.size(), p.contacts.size());
}

TEST(PackingIO, PairsInContactThroughTwoImagesAreListedTwice) {
    // Two unit disks 0.6 apart in x in a periodic 1.2 × 4 box: they touch through the images
    // at dx = +0.6 and dx = −0.6 (r = 0.6 < 1), and through no other (the next images are
    // 1.8 away in x or 4 in y). So the network lists (0, 1) exactly twice.
    const std::string path = scratch("two-images.h5");
    write_foreign(path, {0.3, 2.0, 0.9, 2.0}, {1.0, 1.0}, {1.2, 4.0});
    const Packing computed = read_packing(path);
    EXPECT_EQ(computed.contacts, (std::vector<Contact>{{0, 1}, {0, 1}}));
    rewrite(path, "/connectivity/contacts", std::vector<std::int64_t>{0, 1, 1, 0}, {2, 2});
    EXPECT_EQ(read_packing(path).contacts.size(), 2u);
    rewrite(path, "/connectivity/contacts", std::vector<std::int64_t>{0, 1}, {1, 2});
    expect_refused(path, "misses the contact (0, 1)");
    rewrite(path, "/connectivity/contacts", std::vector<std::int64_t>{0, 1, 0, 1, 0, 1}, {3, 2});
    expect_refused(path, "more times than it has images in contact");
}

TEST(PackingIO, RattlerFlagsMustBeThoseOfTheNetwork) {
    // Four disks: three in a chain of contacts and one alone. With fewer than 3 contacts
    // each, all four are rattlers (by hand: degrees 1, 2, 1, 0).
    const std::string path = scratch("rattlers.h5");
    write_foreign(path, {1.0, 1.0, 1.9, 1.0, 2.8, 1.0, 6.0, 6.0}, {1.0, 1.0, 1.0, 1.0}, {9.0, 9.0});
    EXPECT_EQ(read_packing(path).rattler, (std::vector<std::int8_t>{1, 1, 1, 1}));
    rewrite(path, "/particles/all/rattler", std::vector<std::int8_t>{1, 1, 1, 1}, {4});
    EXPECT_EQ(read_packing(path).rattler, (std::vector<std::int8_t>{1, 1, 1, 1}));
    rewrite(path, "/particles/all/rattler", std::vector<std::int8_t>{1, 0, 1, 1}, {4});
    expect_refused(path, "/particles/all/rattler of particle 1 is 0 but the contact network makes it a rattler");
    rewrite(path, "/particles/all/rattler", std::vector<std::int8_t>{1, 7, 1, 1}, {4});
    expect_refused(path, "/particles/all/rattler of particle 1 is 7, not 0 or 1");
    rewrite(path, "/particles/all/rattler", std::vector<std::int8_t>{-1, 1, 1, 1}, {4});
    expect_refused(path, "/particles/all/rattler of particle 0 is -1, not 0 or 1");
    // 256 must not wrap to 0 in the int8 flags.
    rewrite(path, "/particles/all/rattler", std::vector<std::int64_t>{1, 256, 1, 1}, {4});
    expect_refused(path, "/particles/all/rattler of particle 1 is 256");
    // A jammed packing has no rattler-only network: all ones contradicts it.
    const Packing p = small_packing();
    const std::string jammed = scratch("jammed-rattlers.h5");
    write_packing(jammed, p);
    rewrite(jammed, "/particles/all/rattler", std::vector<std::int8_t>(p.size(), 1), {hsize_t(p.size())});
    expect_refused(jammed, "but the contact network makes it no rattler");
}

TEST(PackingIO, GeometryOutsideWhatAPackingCanBeIsRefused) {
    const std::vector<double> pos{0.5, 0.5, 1.6, 0.5}, dia{1.0, 1.0};
    struct Case {
        std::string name;
        std::vector<double> pos, dia, edges;
        std::string message;
    };
    // 57 disks in a 0.5 × 0.5 box: φ = 57 · π/4 / 0.25 = 179 (a box edge of σ_max/2 is allowed).
    std::vector<double> crowded_pos, crowded_dia(57, 1.0);
    for (int i = 0; i < 57; ++i) crowded_pos.insert(crowded_pos.end(), {0.5 * (i % 8) / 8.0, 0.5 * (i / 8) / 8.0});
    // 3000 disks within 0.01 of each other in a box that would hold them at φ = 0.1.
    std::vector<double> pile_pos, pile_dia(3000, 1.0);
    for (int i = 0; i < 3000; ++i)
        pile_pos.insert(pile_pos.end(), {1.0 + 1e-2 * (i % 55) / 55.0, 1.0 + 1e-2 * (i / 55) / 55.0});
    const double pile_edge = std::sqrt(3000 * M_PI / 4 / 0.1);
    const std::vector<Case> cases{
        {"phi.h5", crowded_pos, crowded_dia, {0.5, 0.5}, "the disks cover phi = 179"},
        {"thinbox.h5", pos, dia, {0.3, 100.0}, "/particles/all/box/edges[0] is 0.3, below half the largest diameter 1"},
        {"tinybox.h5", pos, dia, {1e-3, 1e-3}, "the disks cover phi = 1.5708e+06"},
        {"tinydia.h5", pos, {1.0, 1e-300}, {3.0, 3.0}, "/particles/all/diameter of particle 1 is 1e-300"},
        {"ratio.h5", pos, {1.0, 11.0}, {30.0, 30.0}, "/particles/all/diameter ranges from 1 to 11"},
        {"far.h5",
         {0.5, 0.5, 1.6, 1e300},
         dia,
         {3.0, 3.0},
         "/particles/all/position of particle 1 has coordinate 1 = 1e+300"},
        {"bigbox.h5", pos, dia, {1e7, 3.0}, "/particles/all/box/edges[0] is 1e+07"},
        {"pile.h5", pile_pos, pile_dia, {pile_edge, pile_edge}, "piles disks on top of each other"},
    };
    for (const Case& c : cases) {
        const std::string path = scratch(c.name);
        write_foreign(path, c.pos, c.dia, c.edges);
        expect_refused(path, c.message);
    }
    // H5MD edge vectors with an off-diagonal entry: a sheared box, not silently rectangular.
    const std::string sheared = scratch("sheared.h5");
    write_foreign(sheared, pos, dia, {3.0, 0.5, 0.0, 3.0});
    rewrite(sheared, "/particles/all/box/edges", std::vector<double>{3.0, 0.5, 0.0, 3.0}, {2, 2});
    expect_refused(sheared, "off-diagonal entries 0.5, 0: a sheared box is not supported");
    rewrite(sheared, "/particles/all/box/edges", std::vector<double>{3.0, 0.0, 0.0, 3.0}, {2, 2});
    EXPECT_EQ(read_packing(sheared).box.edges, (std::array<double, 2>{3.0, 3.0}));
}

TEST(PackingIO, ParametersMustAgreeWithTheGeometry) {
    const Packing p = small_packing();
    const std::string good = scratch("params.h5");
    write_packing(good, p);
    auto with = [&](const std::string& name, const std::string& attribute, double value) {
        const std::string path = scratch(name);
        fs::copy_file(good, path, fs::copy_options::overwrite_existing);
        h5::File f = h5::File::open_write(path);
        f.write_attribute("/parameters", attribute, value);
        f.close();
        return path;
    };
    // φ from the diameters and the box by hand, independent of Packing::packing_fraction.
    double area = 0.0;
    for (double d : p.diameter) area += M_PI * d * d / 4.0;
    const double phi = area / (p.box.edges[0] * p.box.edges[1]);
    EXPECT_NEAR(read_packing(with("phi-ok.h5", "phi", phi)).packing_fraction(), phi, 1e-15);
    expect_refused(with("phi.h5", "phi", 0.5), "/parameters@phi is 0.5 but the disks cover phi");
    expect_refused(with("dphi.h5", "delta_phi", 0.05), "/parameters@delta_phi is 0.05 but phi - phi_j");
    expect_refused(with("ratio.h5", "diameter_ratio", 2.0),
                   "/parameters@diameter_ratio is 2 but the diameters are 1 and 1.4");
    expect_refused(with("seed.h5", "seed", -1.5), "/parameters@seed is -1.5, not a non-negative integer");
    expect_refused(with("phij.h5", "phi_j", -3.0), "/parameters@phi_j is -3");
    // A seed above 2^63 round-trips (stored as a negative int64).
    Packing big_seed = p;
    big_seed.parameters.seed = 18446744073709551557ull;
    write_packing(good, big_seed);
    EXPECT_EQ(read_packing(good).parameters.seed, 18446744073709551557ull);
}

TEST(PackingIO, DeclaredSizesMustBeStoredBeforeAnythingIsAllocated) {
    // 2e8 disks declared in chunked datasets with no chunk written: a few KB on disk, 4.8 GB
    // if read. Refused from the dataspace and storage sizes, before any allocation.
    const std::string path = scratch("claims.h5");
    write_foreign(path, {0.5, 0.5, 1.6, 0.5}, {1.0, 1.0});
    hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(file, 0);
    for (const char* name : {"/particles/all/position", "/particles/all/diameter"})
        ASSERT_GE(H5Ldelete(file, name, H5P_DEFAULT), 0);
    auto declare = [&](const char* name, std::vector<hsize_t> dims, std::vector<hsize_t> chunk) {
        hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
        hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
        H5Pset_chunk(dcpl, int(chunk.size()), chunk.data());
        hid_t d = H5Dcreate2(file, name, H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, dcpl, H5P_DEFAULT);
        ASSERT_GE(d, 0);
        H5Dclose(d);
        H5Pclose(dcpl);
        H5Sclose(space);
    };
    declare("/particles/all/position", {200000000, 2}, {65536, 2});
    declare("/particles/all/diameter", {200000000}, {65536});
    H5Fclose(file);
    ASSERT_LT(fs::file_size(path), 100000u);
    expect_refused(
        path, "/particles/all/position declares shape [200000000, 2] (3200000000 bytes) but the file stores 0 bytes");
}

TEST(PackingIO, NonRegularAndUnreadableFilesAreNamedForWhatTheyAre) {
    // A FIFO would block the reader forever if it were opened; a device streams bytes.
    const std::string fifo = scratch("fifo.h5");
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    expect_refused(fifo, "is a FIFO, not a regular file");
    expect_refused("/dev/null", "is a device, not a regular file");
    const std::string dir = scratch("dir.h5");
    fs::create_directories(dir);
    expect_refused(dir, "is a directory");
    // Permission denied is an errno, not "not an HDF5 file". Root reads any file, so the
    // check runs as nobody (effective uid only, restored afterwards).
    const std::string locked = scratch("locked.h5");
    write_packing(locked, small_packing());
    fs::permissions(locked, fs::perms::none);
    fs::permissions(fs::path(locked).parent_path(), fs::perms::all);
    const bool root = ::geteuid() == 0;
    if (root) ASSERT_EQ(::seteuid(65534), 0);
    std::string message;
    try {
        (void)read_packing(locked);
    } catch (const Error& e) {
        message = e.what();
    }
    if (root) ASSERT_EQ(::seteuid(0), 0);
    EXPECT_NE(message.find(locked + ": cannot open: Permission denied"), std::string::npos) << message;
}

// /parameters@phi against the geometry: the reader's φ is a compensated sum, a writer's is
// typically a plain one, off by up to ~N ε (1.2e-11 relative for the N = 1e6 quench of the
// benchmarks). That much passes; a claim 1e-9 off at N = 1e6 (or 1e-11 at N = 1e3) is refused.
TEST(PackingIO, PhiClaimsAllowAWritersPlainSum) {
    const std::string path = scratch("phi-claim.h5");
    auto claims = [&](double phi, double n, double claimed) {
        {
            h5::File f = h5::File::create(path);
            f.make_group("/parameters");
            f.write_attribute("/parameters", "phi", claimed);
            f.close();
        }
        const h5::File f = h5::File::open_read(path);
        detail::GeometrySummary g;
        g.min_diameter = 1.0;
        g.max_diameter = 1.4;
        g.phi = phi;
        g.disks = n;
        try {
            detail::check_parameters(path, PackingParameters{}, g, f);
            return true;
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("@phi is"), std::string::npos) << e.what();
            return false;
        }
    };
    const double phi = 0.8600000000117763;              // the N = 1e6 quench: compensated φ
    EXPECT_TRUE(claims(phi, 1e6, 0.8600000000013722));  // its file's plain sum
    EXPECT_FALSE(claims(phi, 1e6, phi * (1 - 1e-9)));
    EXPECT_TRUE(claims(phi, 1e3, phi * (1 + 5e-13)));
    EXPECT_FALSE(claims(phi, 1e3, phi * (1 + 1e-11)));
}
