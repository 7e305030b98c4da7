// H5MD 1.1 conformance of the files jamvib writes, read back through the plain HDF5 C API
// (not jamvib's reader): the /h5md group, the author option, unit attributes, the
// connectivity's object reference, and the growing trajectory datasets.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "io/trajectory.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/version.hpp"
#include "support/scratch_directory.hpp"

using namespace jamvib;
namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) { return testing_scratch::scratch_path(name); }

const Packing& packing() {
    static const Packing p = [] {
        JammingOptions o;
        o.n = 16;
        o.delta_phi = 1e-3;
        o.seed = 5;
        return make_jammed_packing(o);
    }();
    return p;
}

// A scalar string attribute through the C API.
std::string string_attribute(hid_t file, const std::string& object, const std::string& name) {
    hid_t a = H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
    if (a < 0) return "<missing>";
    hid_t type = H5Aget_type(a);
    std::string out;
    if (H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) <= 0) {
        out.assign(H5Tget_size(type), '\0');
        H5Aread(a, type, out.data());
        out.erase(out.find_last_not_of('\0') + 1);
    } else {
        out = "<not a fixed-length string>";
    }
    H5Tclose(type);
    H5Aclose(a);
    return out;
}

struct OpenFile {
    hid_t id;
    explicit OpenFile(const std::string& path) : id(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT)) {}
    ~OpenFile() {
        if (id >= 0) H5Fclose(id);
    }
};

void expect_h5md_header(const std::string& path, const std::string& author) {
    OpenFile f(path);
    ASSERT_GE(f.id, 0) << path;
    hid_t a = H5Aopen_by_name(f.id, "/h5md", "version", H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(a, 0) << path << ": no /h5md@version";
    hid_t space = H5Aget_space(a);
    EXPECT_EQ(H5Sget_simple_extent_npoints(space), 2);
    int version[2] = {0, 0};
    H5Aread(a, H5T_NATIVE_INT, version);
    H5Sclose(space);
    H5Aclose(a);
    EXPECT_EQ(version[0], 1);
    EXPECT_EQ(version[1], 1);
    EXPECT_EQ(string_attribute(f.id, "/h5md/author", "name"), author);
    EXPECT_EQ(string_attribute(f.id, "/h5md/creator", "name"), "jamvib");
    EXPECT_NE(string_attribute(f.id, "/h5md/creator", "version").find(git_commit()), std::string::npos);
    EXPECT_EQ(string_attribute(f.id, "/h5md/modules/units", "system"), h5md::unit_system);
}

}  // namespace

TEST(H5md, EveryWriterStartsWithTheH5mdGroupAndTheAuthorCanBeSet) {
    const std::string path = scratch("p.h5");
    write_packing(path, packing());
    expect_h5md_header(path, file_author());
    set_file_author("Ada O'Brien \"AOB\"", "--author");
    write_packing(path, packing());
    expect_h5md_header(path, "Ada O'Brien \"AOB\"");
    Spectrum s;
    s.n = 16;
    write_modes(scratch("m.h5"), s, {});
    expect_h5md_header(scratch("m.h5"), "Ada O'Brien \"AOB\"");
    set_file_author("");  // the default again: the login name, never empty
    EXPECT_FALSE(file_author().empty());
    EXPECT_NE(file_author(), "Ada O'Brien \"AOB\"");
}

TEST(H5md, HostileAuthorNamesAreInputErrorsNamingTheSource) {
    for (const std::string bad : {std::string("two\nlines"), std::string("tab\there"), std::string(300, 'a'),
                                  std::string("   "), std::string("nul\0inside", 10)}) {
        try {
            set_file_author(bad, "$JAMVIB_AUTHOR");
            ADD_FAILURE() << "accepted '" << bad << "'";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::input);
            EXPECT_NE(std::string(e.what()).find("$JAMVIB_AUTHOR"), std::string::npos) << e.what();
        }
    }
    EXPECT_NE(file_author(), "   ");
}

TEST(H5md, PackingQuantitiesCarryUnitsAndContactsReferTheParticlesGroup) {
    const std::string path = scratch("units.h5");
    write_packing(path, packing());
    OpenFile f(path);
    for (const char* ds : {"/particles/all/position", "/particles/all/diameter", "/particles/all/box/edges"})
        EXPECT_EQ(string_attribute(f.id, ds, "unit"), "sigma_s") << ds;
    EXPECT_EQ(string_attribute(f.id, "/particles/all/mass", "unit"), "m_s");
    hid_t a = H5Aopen_by_name(f.id, "/connectivity/contacts", "particles_group", H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(a, 0);
    hid_t type = H5Aget_type(a);
    EXPECT_EQ(H5Tget_class(type), H5T_REFERENCE);
    hobj_ref_t ref{};
    ASSERT_GE(H5Aread(a, H5T_STD_REF_OBJ, &ref), 0);
    hid_t target = H5Rdereference2(f.id, H5P_DEFAULT, H5R_OBJECT, &ref);
    ASSERT_GE(target, 0);
    char name[64] = {};
    H5Iget_name(target, name, sizeof name);
    EXPECT_STREQ(name, "/particles/all");
    H5Oclose(target);
    H5Tclose(type);
    H5Aclose(a);
}

TEST(H5md, OlderFilesWithAStringParticlesGroupStillLoadAndAWrongTargetIsRefused) {
    const Packing& p = packing();
    const std::string path = scratch("old.h5");
    write_packing(path, p);
    {
        h5::File f = h5::File::open_write(path);  // as jamvib wrote it before H5MD 1.1
        f.write_attribute("/connectivity/contacts", "particles_group", std::string("/particles/all"));
        f.close();
    }
    EXPECT_EQ(read_packing(path).contacts, p.contacts);
    {
        h5::File f = h5::File::open_write(path);
        f.write_reference_attribute("/connectivity/contacts", "particles_group", "/h5md");
        f.close();
    }
    try {
        (void)read_packing(path);
        ADD_FAILURE() << "a particles_group referring to /h5md was accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("particles_group names /h5md"), std::string::npos) << e.what();
    }
}

TEST(H5md, TrajectoryDatasetsGrowFrameByFrameChunkedAndCompressed) {
    const Packing& p = packing();
    const std::size_t n = p.size(), frames = 150;  // more frames than one chunk holds
    const std::string path = scratch("t.h5");
    {
        h5::File f = h5md::create_file(path);
        h5md::TrajectoryWriter w(f, p);
        std::vector<double> x(2 * n), v(2 * n);
        for (std::size_t k = 0; k < frames; ++k) {
            for (std::size_t d = 0; d < 2 * n; ++d) {
                x[d] = p.position[d] + 1e-3 * double(k);
                v[d] = double(k) + 1e-3 * double(d);
            }
            w.append(TrajectoryFrame{7 * k, 0.5 * double(7 * k), x, v});
        }
        EXPECT_EQ(w.frames(), frames);
        f.close();
    }
    OpenFile f(path);
    for (const std::string e : {"position", "velocity"}) {
        const std::string g = "/particles/all/" + e;
        hid_t d = H5Dopen2(f.id, (g + "/value").c_str(), H5P_DEFAULT);
        ASSERT_GE(d, 0);
        hid_t space = H5Dget_space(d);
        hsize_t dims[3] = {}, max_dims[3] = {};
        ASSERT_EQ(H5Sget_simple_extent_dims(space, dims, max_dims), 3);
        EXPECT_EQ(dims[0], frames);
        EXPECT_EQ(dims[1], n);
        EXPECT_EQ(dims[2], 2u);
        EXPECT_EQ(max_dims[0], H5S_UNLIMITED);
        hid_t dcpl = H5Dget_create_plist(d);
        EXPECT_EQ(H5Pget_layout(dcpl), H5D_CHUNKED);
        bool deflate = false;
        for (int k = 0; k < H5Pget_nfilters(dcpl); ++k) {
            unsigned flags = 0, config = 0;
            std::size_t nelem = 0;
            deflate = deflate
                      || H5Pget_filter2(dcpl, unsigned(k), &flags, &nelem, nullptr, 0, nullptr, &config)
                             == H5Z_FILTER_DEFLATE;
        }
        EXPECT_TRUE(deflate) << g;
        std::vector<double> all(frames * n * 2);
        H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, all.data());
        for (std::size_t k = 0; k < frames; k += 37)
            for (std::size_t dd = 0; dd < 2 * n; ++dd) {
                const double want = e == "position" ? p.position[dd] + 1e-3 * double(k) : double(k) + 1e-3 * double(dd);
                ASSERT_EQ(all[k * 2 * n + dd], want) << g << " frame " << k;
            }
        H5Pclose(dcpl);
        H5Sclose(space);
        H5Dclose(d);
        std::vector<std::int64_t> step(frames);
        std::vector<double> time(frames);
        hid_t s = H5Dopen2(f.id, (g + "/step").c_str(), H5P_DEFAULT),
              t = H5Dopen2(f.id, (g + "/time").c_str(), H5P_DEFAULT);
        H5Dread(s, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, step.data());
        H5Dread(t, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, time.data());
        H5Dclose(s);
        H5Dclose(t);
        for (std::size_t k = 0; k < frames; ++k) {
            EXPECT_EQ(step[k], std::int64_t(7 * k));
            EXPECT_EQ(time[k], 0.5 * double(7 * k));
        }
        EXPECT_EQ(string_attribute(f.id, g + "/time", "unit"), "tau");
        EXPECT_EQ(string_attribute(f.id, g + "/value", "unit"), e == "position" ? "sigma_s" : "sigma_s tau-1");
    }
    EXPECT_EQ(string_attribute(f.id, "/particles/all/box/edges", "unit"), "sigma_s");
    // The file is also a packing file: its last frame loads (the reader takes the last frame).
    const Packing back = read_packing(path);
    EXPECT_EQ(back.position[0], p.position[0] + 1e-3 * double(frames - 1));
}

TEST(H5md, TrajectoryFileAppearsOnlyWhenCommitted) {
    const Packing& p = packing();
    const std::string path = scratch("tf.h5");
    const std::vector<double> v(2 * p.size(), 0.25);
    {
        TrajectoryFile t(path, p);
        t.append(TrajectoryFrame{0, 0.0, p.position, v});
        EXPECT_FALSE(fs::exists(path));  // streaming under a temporary name
    }                                    // dropped without commit: a failed run
    EXPECT_FALSE(fs::exists(path));
    for (const auto& e : fs::directory_iterator(fs::path(path).parent_path()))
        EXPECT_EQ(e.path().filename().string().find(".tf.h5.tmp"), std::string::npos) << e.path();
    TrajectoryFile t(path, p);
    for (std::size_t k = 0; k < 3; ++k) t.append(TrajectoryFrame{10 * k, 0.1 * double(k), p.position, v});
    t.commit();
    EXPECT_EQ(t.frames(), 3u);
    EXPECT_THROW(t.append(TrajectoryFrame{40, 0.4, p.position, v}), Error);
    expect_h5md_header(path, file_author());
    h5::File f = h5::File::open_read(path);
    EXPECT_EQ(f.shape("/particles/all/velocity/value"), (std::vector<hsize_t>{3, p.size(), 2}));
    EXPECT_EQ(f.read_int64("/particles/all/position/step"), (std::vector<std::int64_t>{0, 10, 20}));
}
