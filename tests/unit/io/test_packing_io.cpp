// Packing files: round trips, files written by others, and rejection of bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/h5file.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"

using namespace jamvib;
namespace fs = std::filesystem;

namespace {
// This process's scratch directory, removed when the test process exits (ctest runs each
// test in a process of its own, so each leaves nothing behind in the temp directory).
struct ScratchDirectory {
    fs::path path = fs::temp_directory_path() / ("jamvib-io-test-" + std::to_string(::getpid()));
    ~ScratchDirectory() {
        std::error_code ignored;
        fs::remove_all(path, ignored);
    }
};

std::string scratch(const std::string& name) {
    static const ScratchDirectory dir;
    fs::create_directories(dir.path);
    return (dir.path / name).string();
}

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
