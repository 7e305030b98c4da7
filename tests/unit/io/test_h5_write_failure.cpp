// Writes that fail for want of space (here a file-size limit, as under `ulimit -f`) through
// h5::File: the error names the file and the system's reason, and HDF5 is left with no open
// file, so that its shutdown and a later file work. With HDF5 1.10's default driver a failed
// close left a freed file under a live identifier, and the shutdown crashed on it.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "io/h5file.hpp"
#include "jamvib/error.hpp"
#include "support/scratch_directory.hpp"

using namespace jamvib;
namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) { return testing_scratch::scratch_path(name); }

// A file-size limit of \p bytes for this process while it lives; SIGXFSZ ignored, so that a
// write beyond it fails (EFBIG) instead of ending the process.
class FileSizeLimit {
public:
    explicit FileSizeLimit(rlim_t bytes) {
        old_handler_ = std::signal(SIGXFSZ, SIG_IGN);
        getrlimit(RLIMIT_FSIZE, &saved_);
        rlimit limited = saved_;
        limited.rlim_cur = bytes;
        EXPECT_EQ(setrlimit(RLIMIT_FSIZE, &limited), 0);
    }
    ~FileSizeLimit() {
        setrlimit(RLIMIT_FSIZE, &saved_);
        std::signal(SIGXFSZ, old_handler_);
    }
    FileSizeLimit(const FileSizeLimit&) = delete;
    FileSizeLimit& operator=(const FileSizeLimit&) = delete;

private:
    rlimit saved_{};
    void (*old_handler_)(int) = nullptr;
};

constexpr rlim_t limit_bytes = 64 * 1024;

// Runs \p write on a new file under the limit and expects it to fail as a system error that
// names the file and "File too large", leaving HDF5 without an open file.
void expect_failed_write(const std::string& name, const std::function<void(h5::File&)>& write) {
    const std::string path = scratch(name);
    {
        const FileSizeLimit limit(limit_bytes);
        try {
            h5::File f = h5::File::create(path);
            write(f);
            f.close();
            ADD_FAILURE() << name << ": no error";
        } catch (const Error& e) {
            const std::string message = e.what();
            EXPECT_EQ(e.kind(), ErrorKind::external) << message;
            EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << message;
            EXPECT_NE(message.find("File too large"), std::string::npos) << message;
        }
    }
    EXPECT_EQ(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL), 0) << name << ": an HDF5 object is still open";
}

}  // namespace

TEST(H5WriteFailure, FileSizeLimitIsReportedAndLeavesNoOpenFile) {
    // The raw data of one dataset beyond the limit (128 KiB of doubles).
    expect_failed_write("dataset.h5", [](h5::File& f) { f.write("/x", std::vector<double>(16384, 1.0), {16384}); });
    // Space allocated beyond the limit and never written: the close extends the file.
    expect_failed_write("matrix.h5", [](h5::File& f) { f.create_matrix("/m", 64, 256, "1"); });
    // Only metadata: groups and attributes, flushed at the close.
    expect_failed_write("metadata.h5", [](h5::File& f) {
        for (int g = 0; g < 400; ++g)
            f.write_attribute("/g" + std::to_string(g), "label", std::string(200, 'a' + g % 26));
    });
    // A growing dataset, frame by frame (values deflate does not shrink much: 512 KiB raw).
    expect_failed_write("series.h5", [](h5::File& f) {
        h5::Series s = f.create_series("/frames", {1024}, false);
        std::vector<double> frame(1024);
        for (int k = 0; k < 64; ++k) {
            for (std::size_t i = 0; i < frame.size(); ++i) frame[i] = std::sin(double(k * 1024 + int(i)));
            s.append(frame);
        }
    });
    // HDF5's shutdown and restart (where a file left half-closed crashed), then a file that fits.
    EXPECT_GE(H5close(), 0);
    EXPECT_GE(H5open(), 0);
    const std::string path = scratch("after.h5");
    {
        h5::File f = h5::File::create(path);
        f.write("/x", std::vector<double>{1.0, 2.0}, {2});
        f.close();
    }
    EXPECT_EQ(h5::File::open_read(path).read_double("/x"), (std::vector<double>{1.0, 2.0}));
}

TEST(H5WriteFailure, FilesBelowTheLimitAreWritten) {
    // The same writers under the limit succeed: the limit, not the driver, fails them above.
    const std::string path = scratch("small.h5");
    {
        const FileSizeLimit limit(limit_bytes);
        h5::File f = h5::File::create(path);
        f.write("/x", std::vector<double>(512, 3.0), {512});
        f.create_matrix("/m", 4, 8, "1");
        f.write_attribute("/g", "label", std::string("ok"));
        f.close();
    }
    const h5::File f = h5::File::open_read(path);
    EXPECT_EQ(f.read_double("/x"), std::vector<double>(512, 3.0));
    EXPECT_EQ(f.read_attribute_string("/g", "label"), "ok");
}
