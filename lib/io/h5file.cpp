#include "h5file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>

#include "io/h5_driver.hpp"
#include "io/temporaries.hpp"

namespace jamvib::h5 {

namespace {

struct Quiet {
    Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
void quiet() { static Quiet q; }

std::string parent_of(const std::string& path) {
    const auto pos = path.find_last_of('/');
    if (pos == std::string::npos || pos == 0) return "/";
    return path.substr(0, pos);
}

std::string dims_text(const std::vector<hsize_t>& d) {
    std::ostringstream os;
    os << "[";
    for (std::size_t k = 0; k < d.size(); ++k) os << (k ? ", " : "") << d[k];
    os << "]";
    return os.str();
}

template <class T>
hid_t native_type();
template <>
hid_t native_type<double>() {
    return H5T_NATIVE_DOUBLE;
}
template <>
hid_t native_type<std::int64_t>() {
    return H5T_NATIVE_INT64;
}
template <>
hid_t native_type<std::int32_t>() {
    return H5T_NATIVE_INT32;
}
template <>
hid_t native_type<std::int8_t>() {
    return H5T_NATIVE_INT8;
}

}  // namespace

void File::fail(const std::string& what) const {
    if (for_read_) input_error(path_ + ": " + what);
    // The reason of a failed write, as " (write: No space left on device)".
    std::string reason;
    if (status_ && status_->error != 0)
        reason = " (" + std::string(status_->operation) + ": " + std::strerror(status_->error) + ")";
    throw Error(ErrorKind::external, detail::output_named_by(path_) + ": " + what + reason);
}

File File::open_read(const std::string& path) {
    quiet();
    File f;
    f.path_ = path;
    f.for_read_ = true;
    // Look before HDF5 opens anything: a FIFO or a device would block or stream forever,
    // and HDF5 reports every failure, a permission denied included, as "not HDF5".
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        const int err = errno;
        if (err == ENOENT) input_error(path + ": no such file");
        input_error(path + ": cannot read: " + std::strerror(err));
    }
    if (S_ISDIR(st.st_mode)) input_error(path + ": is a directory, not an HDF5 file");
    if (!S_ISREG(st.st_mode))
        input_error(path + ": is a "
                    + (S_ISFIFO(st.st_mode)   ? "FIFO"
                       : S_ISSOCK(st.st_mode) ? "socket"
                                              : "device")
                    + ", not a regular file");
    {
        const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
        if (fd < 0) {
            const int err = errno;
            input_error(path + ": cannot open: " + std::strerror(err));
        }
        ::close(fd);
    }
    f.file_size_ = hsize_t(st.st_size);
    if (H5Fis_hdf5(path.c_str()) <= 0) input_error(path + ": not an HDF5 file (or truncated)");
    hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (id < 0) input_error(path + ": cannot open as HDF5 (truncated or corrupt?)");
    f.file_ = Handle(id, H5Fclose);
    return f;
}

File File::create(const std::string& path) {
    quiet();
    File f;
    f.path_ = path;
    f.for_read_ = false;
    // No object timestamps (the root group's come from the file creation list), so that
    // identical data gives byte-identical files.
    Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    H5Pset_obj_track_times(fcpl.get(), false);
    f.status_ = std::make_shared<posix::WriteStatus>();
    const Handle fapl = posix::writing_access(f.status_);
    hid_t id = fapl.valid() ? H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()) : H5I_INVALID_HID;
    if (id < 0) throw Error(ErrorKind::external, detail::output_named_by(path) + ": cannot create HDF5 file");
    f.file_ = Handle(id, H5Fclose);
    return f;
}

File File::open_write(const std::string& path) {
    quiet();
    File f;
    f.path_ = path;
    f.for_read_ = false;
    f.status_ = std::make_shared<posix::WriteStatus>();
    const Handle fapl = posix::writing_access(f.status_);
    hid_t id = fapl.valid() ? H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get()) : H5I_INVALID_HID;
    if (id < 0) throw Error(ErrorKind::external, detail::output_named_by(path) + ": cannot open HDF5 file for writing");
    f.file_ = Handle(id, H5Fclose);
    return f;
}

File File::open_write_parallel(const std::string& path, MPI_Comm comm) {
    quiet();
    File f;
    f.path_ = path;
    f.for_read_ = false;
    f.comm_ = comm;
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    if (H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL) < 0)
        throw Error(ErrorKind::external, detail::output_named_by(path) + ": cannot set up MPI-IO access");
    hid_t id = H5Fopen(path.c_str(), H5F_ACC_RDWR, fapl.get());
    if (id < 0)
        throw Error(ErrorKind::external,
                    detail::output_named_by(path) + ": cannot open HDF5 file for parallel writing");
    f.file_ = Handle(id, H5Fclose);
    return f;
}

void File::close() {
    if (!file_.valid()) return;
    if (H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) < 0) fail("flush failed");
    const hid_t id = file_.release();  // closed below with a checked call
    if (H5Fclose(id) < 0) fail("close failed");
    check_written("cannot write");  // the I/O failures of the flush and close (h5_driver.hpp)
}

void File::check_written(const std::string& what) const {
    if (status_ && status_->error != 0) fail(what);
}

bool File::exists(const std::string& object) const {
    // Check each component, since H5Lexists fails on a missing intermediate group.
    std::string partial;
    std::size_t start = 1;
    while (start <= object.size()) {
        const auto end = object.find('/', start);
        partial = object.substr(0, end == std::string::npos ? object.size() : end);
        if (partial.empty() || partial == "/") break;
        if (H5Lexists(file_.get(), partial.c_str(), H5P_DEFAULT) <= 0) return false;
        // An external or user-defined link would open another file (any path) on read.
        H5L_info_t link{};
        if (H5Lget_info(file_.get(), partial.c_str(), &link, H5P_DEFAULT) < 0
            || (link.type != H5L_TYPE_HARD && link.type != H5L_TYPE_SOFT))
            fail(partial + " is a link to another file: not supported");
        if (end == std::string::npos) break;
        start = end + 1;
    }
    return H5Oexists_by_name(file_.get(), object.c_str(), H5P_DEFAULT) > 0;
}

bool File::is_group(const std::string& object) const {
    if (!exists(object)) return false;
    H5O_info_t info;
    if (H5Oget_info_by_name2(file_.get(), object.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return false;
    return info.type == H5O_TYPE_GROUP;
}

void File::copy_from(const File& source, const std::string& object, const std::string& destination) {
    if (!source.exists(object)) source.fail("no " + object + " to copy");
    make_group(parent_of(destination));
    if (H5Ocopy(source.file_.get(), object.c_str(), file_.get(), destination.c_str(), H5P_DEFAULT, H5P_DEFAULT) < 0)
        fail("cannot copy " + object + " of " + source.path() + " to " + destination);
    check_written("cannot copy " + object + " of " + source.path() + " to " + destination);
}

void File::make_group(const std::string& group) {
    if (group.empty() || group == "/" || exists(group)) return;
    make_group(parent_of(group));
    Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
    H5Pset_obj_track_times(gcpl.get(), false);  // byte-identical files for identical data
    hid_t g = H5Gcreate2(file_.get(), group.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT);
    if (g < 0) fail("cannot create group " + group);
    H5Gclose(g);
    check_written("cannot create group " + group);
}

namespace {

// Deflate, the strongest filter HDF5 ships, expands a stored byte into at most 1032: a
// filtered dataset that claims more is a decompression bomb, not data.
constexpr hsize_t kMaxFilterExpansion = 1032;

// The product of \p dims, or false if it overflows.
bool element_count(const std::vector<hsize_t>& dims, hsize_t& count) {
    count = 1;
    for (hsize_t v : dims) {
        if (v != 0 && count > std::numeric_limits<hsize_t>::max() / v) return false;
        count *= v;
    }
    return true;
}

}  // namespace

Handle File::open_numeric(const std::string& dataset, std::vector<hsize_t>& dims) const {
    if (!exists(dataset)) fail("missing dataset " + dataset);
    Handle d(H5Dopen2(file_.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.valid()) fail(dataset + " is not a dataset");
    Handle s(H5Dget_space(d.get()), H5Sclose);
    const int rank = H5Sget_simple_extent_ndims(s.get());
    if (!s.valid() || rank < 0) fail("cannot read the shape of " + dataset);
    dims.assign(std::size_t(rank), 0);
    if (rank > 0) H5Sget_simple_extent_dims(s.get(), dims.data(), nullptr);
    hsize_t count = 0;
    if (H5Sget_simple_extent_type(s.get()) == H5S_NULL) dims = {0};
    if (!element_count(dims, count)) fail(dataset + " has an impossible shape " + dims_text(dims));
    Handle type(H5Dget_type(d.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if (cls != H5T_INTEGER && cls != H5T_FLOAT) fail(dataset + " is not numeric");
    const hsize_t size = H5Tget_size(type.get());
    if (size == 0 || count > std::numeric_limits<hsize_t>::max() / size)
        fail(dataset + " has an impossible shape " + dims_text(dims));
    const hsize_t bytes = count * size;
    // Check that the values the dataspace declares are stored in this file before anything
    // of that size is allocated: unallocated chunks read as a fill value, so a few bytes can
    // claim any shape, and external or virtual storage reads other files.
    Handle dcpl(H5Dget_create_plist(d.get()), H5Pclose);
    if (!dcpl.valid()) fail("cannot read the storage of " + dataset);
    if (H5Pget_layout(dcpl.get()) == H5D_VIRTUAL)
        fail(dataset + " is a virtual dataset (data in other files): not supported");
    if (H5Pget_external_count(dcpl.get()) > 0) fail(dataset + " is stored in external files: not supported");
    const hsize_t stored = H5Dget_storage_size(d.get());
    const bool filtered = H5Pget_nfilters(dcpl.get()) > 0;
    const bool too_large = filtered ? bytes / kMaxFilterExpansion > stored : bytes > stored;
    if (count > 0 && (too_large || stored > file_size_))
        fail(dataset + " declares shape " + dims_text(dims) + " (" + std::to_string(bytes)
             + " bytes) but the file stores " + std::to_string(stored) + " bytes of it"
             + (filtered ? " (compressed)" : ""));
    return d;
}

std::vector<hsize_t> File::shape(const std::string& dataset) const {
    std::vector<hsize_t> dims;
    (void)open_numeric(dataset, dims);
    return dims;
}

namespace {
// Reads a numeric dataset opened by File::open_numeric; with \p last_frame only the last
// index of its first dimension (an H5MD time-dependent element), so memory scales with one
// frame; of that (frame) shape only rows [first_row, first_row + rows) of its first
// dimension where \p rows is not `all_rows`. \p dims: the dataset's shape on entry, the
// frame's on return (the whole frame's, not the rows'). Returns false if HDF5 fails.
constexpr hsize_t all_rows = std::numeric_limits<hsize_t>::max();
template <class T>
bool read_values(hid_t d, std::vector<hsize_t>& dims, bool last_frame, std::vector<T>& out, hsize_t first_row = 0,
                 hsize_t rows = all_rows) {
    if (!last_frame && rows == all_rows) {
        hsize_t count = 1;
        for (hsize_t v : dims) count *= v;
        out.assign(std::size_t(count), T{});
        return count == 0 || H5Dread(d, native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0;
    }
    std::vector<hsize_t> start(dims.size(), 0), frame = dims;
    if (last_frame) {
        start[0] = dims[0] - 1;
        frame[0] = 1;
        dims.erase(dims.begin());
    }
    if (rows != all_rows) {
        const std::size_t axis = last_frame ? 1 : 0;
        if (frame.size() <= axis) return false;
        start[axis] = first_row;
        frame[axis] = rows;
    }
    hsize_t count = 1;
    for (hsize_t v : frame) count *= v;
    out.assign(std::size_t(count), T{});
    if (count == 0) return true;
    Handle file_space(H5Dget_space(d), H5Sclose);
    if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, frame.data(), nullptr) < 0)
        return false;
    Handle memory(H5Screate_simple(int(frame.size()), frame.data(), nullptr), H5Sclose);
    return H5Dread(d, native_type<T>(), memory.get(), file_space.get(), H5P_DEFAULT, out.data()) >= 0;
}
}  // namespace

#define JAMVIB_H5_READ(T, NAME, ELEMENT, ROWS)                                                                         \
    std::vector<T> File::NAME(const std::string& dataset, std::vector<hsize_t>* dims) const {                          \
        std::vector<hsize_t> sh;                                                                                       \
        Handle d = open_numeric(dataset, sh);                                                                          \
        std::vector<T> out;                                                                                            \
        if (!read_values(d.get(), sh, false, out)) fail("cannot read " + dataset + " (truncated file?)");              \
        if (dims) *dims = sh;                                                                                          \
        return out;                                                                                                    \
    }                                                                                                                  \
    std::vector<T> File::ELEMENT(const std::string& element, std::vector<hsize_t>* dims) const {                       \
        return ROWS(element, 0, all_rows, dims);                                                                       \
    }                                                                                                                  \
    std::vector<T> File::ROWS(const std::string& element, hsize_t first_row, hsize_t rows, std::vector<hsize_t>* dims) \
        const {                                                                                                        \
        const bool time_dependent = is_group(element);                                                                 \
        const std::string dataset = time_dependent ? element + "/value" : element;                                     \
        std::vector<hsize_t> sh;                                                                                       \
        Handle d = open_numeric(dataset, sh);                                                                          \
        if (time_dependent && (sh.empty() || sh[0] == 0)) fail(dataset + " has no frames");                            \
        const std::size_t axis = time_dependent ? 1 : 0;                                                               \
        if (rows != all_rows && (sh.size() <= axis || first_row > sh[axis] || rows > sh[axis] - first_row))            \
            fail("cannot read rows " + std::to_string(first_row) + " + " + std::to_string(rows) + " of " + dataset     \
                 + " of shape " + dims_text(sh));                                                                      \
        std::vector<T> out;                                                                                            \
        if (!read_values(d.get(), sh, time_dependent, out, first_row, rows))                                           \
            fail("cannot read " + dataset + " (truncated file?)");                                                     \
        if (dims) *dims = sh;                                                                                          \
        return out;                                                                                                    \
    }
JAMVIB_H5_READ(double, read_double, read_element_double, read_element_rows_double)
JAMVIB_H5_READ(std::int64_t, read_int64, read_element_int64, read_element_rows_int64)
#undef JAMVIB_H5_READ

std::vector<hsize_t> File::element_shape(const std::string& element) const {
    const bool time_dependent = is_group(element);
    auto dims = shape(time_dependent ? element + "/value" : element);
    if (time_dependent) {
        if (dims.empty() || dims[0] == 0) fail(element + "/value has no frames");
        dims.erase(dims.begin());
    }
    return dims;
}

bool File::element_exists(const std::string& element) const {
    if (!exists(element)) return false;
    if (is_group(element)) return exists(element + "/value");
    return true;
}

namespace {
template <class T>
void write_impl(File& f, hid_t file, const std::string& dataset, const std::vector<T>& data,
                const std::vector<hsize_t>& dims, const std::string& path) {
    hsize_t count = 1;
    for (hsize_t v : dims) count *= v;
    if (count != data.size())
        throw Error(ErrorKind::internal, path + ": " + dataset + " has " + std::to_string(data.size())
                                             + " values for shape " + dims_text(dims));
    f.make_group(parent_of(dataset));
    Handle space(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose);
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), false);  // byte-identical files for identical data
    Handle d(H5Dcreate2(file, dataset.c_str(), native_type<T>(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
             H5Dclose);
    if (!d.valid())
        throw Error(ErrorKind::external, detail::output_named_by(path) + ": cannot create dataset " + dataset);
    if (count && H5Dwrite(d.get(), native_type<T>(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) < 0)
        throw Error(ErrorKind::external, detail::output_named_by(path) + ": cannot write dataset " + dataset);
    f.check_written("cannot write dataset " + dataset);
}
}  // namespace

void File::create_matrix(const std::string& dataset, hsize_t rows, hsize_t columns, const std::string& unit) {
    make_group(parent_of(dataset));
    const hsize_t dims[2] = {rows, columns};
    Handle space(H5Screate_simple(2, dims, nullptr), H5Sclose);
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), false);  // byte-identical files for identical data
    // Allocated at creation (as parallel HDF5 requires) and not filled: a fill would write the
    // whole dataset once more before the data.
    if (H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS) < 0 || H5Pset_alloc_time(dcpl.get(), H5D_ALLOC_TIME_EARLY) < 0
        || H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER) < 0)
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot set up dataset " + dataset);
    Handle d(
        H5Dcreate2(file_.get(), dataset.c_str(), H5T_NATIVE_DOUBLE, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
        H5Dclose);
    if (!d.valid())
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot create dataset " + dataset);
    d.reset();
    check_written("cannot create dataset " + dataset);
    if (!unit.empty()) write_attribute(dataset, "unit", unit);
}

void File::write_columns(const std::string& dataset, const double* data, hsize_t stride, hsize_t first_column,
                         hsize_t columns) {
    Handle d(H5Dopen2(file_.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
    if (!d.valid()) fail("cannot open dataset " + dataset);
    Handle file_space(H5Dget_space(d.get()), H5Sclose);
    hsize_t dims[2] = {0, 0};
    if (H5Sget_simple_extent_ndims(file_space.get()) != 2
        || H5Sget_simple_extent_dims(file_space.get(), dims, nullptr) < 0)
        fail(dataset + " is not a 2-D dataset");
    if (first_column + columns > dims[1] || (columns > 0 && stride < columns))
        throw Error(ErrorKind::internal, path_ + ": columns [" + std::to_string(first_column) + ", "
                                             + std::to_string(first_column + columns) + ") of " + dataset + " with "
                                             + std::to_string(dims[1]) + " columns (row stride "
                                             + std::to_string(stride) + ")");
    // Rows a call: at most 2^27 values (1 GiB) from any rank, below MPI-IO's 2^31-byte counts;
    // every rank of a parallel file makes the same number of calls.
    hsize_t widest = columns;
    Handle dxpl(H5Pcreate(H5P_DATASET_XFER), H5Pclose);
    if (comm_ != MPI_COMM_NULL) {
        unsigned long long mine = columns, all = 0;
        MPI_Allreduce(&mine, &all, 1, MPI_UNSIGNED_LONG_LONG, MPI_MAX, comm_);
        widest = hsize_t(all);
        if (H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE) < 0)
            throw Error(ErrorKind::external,
                        detail::output_named_by(path_) + ": cannot set up a collective write of " + dataset);
    }
    const hsize_t per_call = std::max<hsize_t>(1, (hsize_t(1) << 27) / std::max<hsize_t>(widest, 1));
    for (hsize_t row = 0; row < dims[0]; row += per_call) {
        const hsize_t rows = std::min(per_call, dims[0] - row);
        const hsize_t mem_dims[2] = {rows, std::max<hsize_t>(stride, 1)};
        Handle mem(H5Screate_simple(2, mem_dims, nullptr), H5Sclose);
        const hsize_t file_start[2] = {row, first_column}, mem_start[2] = {0, 0}, count[2] = {rows, columns};
        herr_t ok = 0;
        if (columns == 0) {
            ok = std::min(H5Sselect_none(file_space.get()), H5Sselect_none(mem.get()));
        } else {
            ok = std::min(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, file_start, nullptr, count, nullptr),
                          H5Sselect_hyperslab(mem.get(), H5S_SELECT_SET, mem_start, nullptr, count, nullptr));
        }
        if (ok < 0)
            throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot select columns of " + dataset);
        static const double nothing = 0;  // a rank with no columns still joins the collective write
        const double* at = columns ? data + row * stride : &nothing;
        if (H5Dwrite(d.get(), H5T_NATIVE_DOUBLE, mem.get(), file_space.get(), dxpl.get(), at) < 0)
            fail("cannot write dataset " + dataset);
        check_written("cannot write dataset " + dataset);
    }
}

void File::write(const std::string& ds, const std::vector<double>& v, const std::vector<hsize_t>& d) {
    write_impl(*this, file_.get(), ds, v, d, path_);
}
void File::write(const std::string& ds, const std::vector<double>& v, const std::vector<hsize_t>& d,
                 const std::string& unit) {
    write_impl(*this, file_.get(), ds, v, d, path_);
    if (!unit.empty()) write_attribute(ds, "unit", unit);
}
void File::write(const std::string& ds, const std::vector<std::int64_t>& v, const std::vector<hsize_t>& d) {
    write_impl(*this, file_.get(), ds, v, d, path_);
}
void File::write(const std::string& ds, const std::vector<std::int32_t>& v, const std::vector<hsize_t>& d) {
    write_impl(*this, file_.get(), ds, v, d, path_);
}
void File::write(const std::string& ds, const std::vector<std::int8_t>& v, const std::vector<hsize_t>& d) {
    write_impl(*this, file_.get(), ds, v, d, path_);
}

bool File::has_attribute(const std::string& object, const std::string& name) const {
    if (!exists(object)) return false;
    return H5Aexists_by_name(file_.get(), object.c_str(), name.c_str(), H5P_DEFAULT) > 0;
}

namespace {
Handle open_attribute(const File& f, hid_t file, const std::string& object, const std::string& name) {
    if (!f.has_attribute(object, name)) input_error(f.path() + ": missing attribute " + object + "@" + name);
    return Handle(H5Aopen_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
}
}  // namespace

bool File::attribute_is_integer(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    return H5Tget_class(type.get()) == H5T_INTEGER;
}

double File::read_attribute_double(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle space(H5Aget_space(a.get()), H5Sclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    const H5T_class_t cls = H5Tget_class(type.get());
    if ((cls != H5T_FLOAT && cls != H5T_INTEGER) || H5Sget_simple_extent_npoints(space.get()) != 1)
        fail("attribute " + object + "@" + name + " is not a numeric scalar");
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0) fail("cannot read attribute " + object + "@" + name);
    return v;
}

std::int64_t File::read_attribute_int64(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle space(H5Aget_space(a.get()), H5Sclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_INTEGER || H5Sget_simple_extent_npoints(space.get()) != 1)
        fail("attribute " + object + "@" + name + " is not an integer scalar");
    std::int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) fail("cannot read attribute " + object + "@" + name);
    return v;
}

std::vector<std::string> File::read_attribute_strings(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle space(H5Aget_space(a.get()), H5Sclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING) fail("attribute " + object + "@" + name + " is not a string");
    const hssize_t count = H5Sget_simple_extent_npoints(space.get());
    std::vector<std::string> out;
    if (count <= 0) return out;
    // An attribute's values are stored in the file: a declared size beyond it is not data.
    const hsize_t element = H5Tis_variable_str(type.get()) > 0 ? 1 : H5Tget_size(type.get());
    if (element == 0 || hsize_t(count) > file_size_ / element)
        fail("attribute " + object + "@" + name + " declares " + std::to_string(count)
             + " strings, more than the file holds");
    if (H5Tis_variable_str(type.get()) > 0) {
        std::vector<char*> raw(std::size_t(count), nullptr);
        Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
        H5Tset_size(mem.get(), H5T_VARIABLE);
        H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
        if (H5Aread(a.get(), mem.get(), raw.data()) < 0) fail("cannot read attribute " + object + "@" + name);
        for (char* s : raw) out.emplace_back(s ? s : "");
        H5Dvlen_reclaim(mem.get(), space.get(), H5P_DEFAULT, raw.data());
    } else {
        const std::size_t size = H5Tget_size(type.get());
        std::vector<char> raw(size * std::size_t(count) + 1, '\0');
        Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
        H5Tset_size(mem.get(), size);
        H5Tset_strpad(mem.get(), H5T_STR_NULLPAD);  // keep every character; trailing NULs stripped below
        if (H5Aread(a.get(), mem.get(), raw.data()) < 0) fail("cannot read attribute " + object + "@" + name);
        for (hssize_t k = 0; k < count; ++k) {
            std::string s(raw.data() + std::size_t(k) * size, size);
            s.erase(s.find_last_not_of(std::string("\0 ", 2)) + 1);
            out.push_back(s);
        }
    }
    return out;
}

std::string File::read_attribute_string(const std::string& object, const std::string& name) const {
    const auto v = read_attribute_strings(object, name);
    if (v.size() != 1) fail("attribute " + object + "@" + name + " is not a single string");
    return v[0];
}

namespace {
void put_attribute(File& f, hid_t file, const std::string& object, const std::string& name, hid_t type, hid_t space,
                   const void* data, const std::string& path) {
    if (!f.exists(object)) f.make_group(object);
    if (H5Aexists_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT) > 0)
        H5Adelete_by_name(file, object.c_str(), name.c_str(), H5P_DEFAULT);
    Handle a(H5Acreate_by_name(file, object.c_str(), name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
             H5Aclose);
    if (!a.valid() || H5Awrite(a.get(), type, data) < 0)
        throw Error(ErrorKind::external,
                    detail::output_named_by(path) + ": cannot write attribute " + object + "@" + name);
    f.check_written("cannot write attribute " + object + "@" + name);
}
}  // namespace

void File::write_attribute(const std::string& object, const std::string& name, double value) {
    Handle s(H5Screate(H5S_SCALAR), H5Sclose);
    put_attribute(*this, file_.get(), object, name, H5T_NATIVE_DOUBLE, s.get(), &value, path_);
}
void File::write_attribute(const std::string& object, const std::string& name, std::int64_t value) {
    Handle s(H5Screate(H5S_SCALAR), H5Sclose);
    put_attribute(*this, file_.get(), object, name, H5T_NATIVE_INT64, s.get(), &value, path_);
}
void File::write_attribute(const std::string& object, const std::string& name, const std::string& value) {
    Handle s(H5Screate(H5S_SCALAR), H5Sclose);
    Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(t.get(), std::max<std::size_t>(1, value.size()));
    H5Tset_strpad(t.get(), H5T_STR_NULLPAD);
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    put_attribute(*this, file_.get(), object, name, t.get(), s.get(), padded.data(), path_);
}
void File::write_attribute(const std::string& object, const std::string& name, const std::vector<std::string>& values) {
    std::size_t width = 1;
    for (const auto& v : values) width = std::max(width, v.size());
    std::vector<char> raw(width * values.size(), '\0');
    for (std::size_t k = 0; k < values.size(); ++k)
        std::copy(values[k].begin(), values[k].end(), raw.begin() + std::ptrdiff_t(k * width));
    const hsize_t n = values.size();
    Handle s(H5Screate_simple(1, &n, nullptr), H5Sclose);
    Handle t(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(t.get(), width);
    H5Tset_strpad(t.get(), H5T_STR_NULLPAD);
    put_attribute(*this, file_.get(), object, name, t.get(), s.get(), raw.data(), path_);
}
void File::write_attribute(const std::string& object, const std::string& name,
                           const std::vector<std::int32_t>& values) {
    const hsize_t n = values.size();
    Handle s(H5Screate_simple(1, &n, nullptr), H5Sclose);
    put_attribute(*this, file_.get(), object, name, H5T_NATIVE_INT32, s.get(), values.data(), path_);
}

void File::write_reference_attribute(const std::string& object, const std::string& name, const std::string& target) {
    hobj_ref_t ref{};
    if (H5Rcreate(&ref, file_.get(), target.c_str(), H5R_OBJECT, -1) < 0)
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot make a reference to " + target);
    Handle s(H5Screate(H5S_SCALAR), H5Sclose);
    put_attribute(*this, file_.get(), object, name, H5T_STD_REF_OBJ, s.get(), &ref, path_);
}

bool File::attribute_is_reference(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    return H5Tget_class(type.get()) == H5T_REFERENCE;
}

std::string File::read_reference_attribute(const std::string& object, const std::string& name) const {
    Handle a = open_attribute(*this, file_.get(), object, name);
    Handle space(H5Aget_space(a.get()), H5Sclose);
    Handle type(H5Aget_type(a.get()), H5Tclose);
    const std::string what = "attribute " + object + "@" + name;
    if (H5Tget_class(type.get()) != H5T_REFERENCE || H5Tequal(type.get(), H5T_STD_REF_OBJ) <= 0
        || H5Sget_simple_extent_npoints(space.get()) != 1)
        fail(what + " is not a single object reference");
    hobj_ref_t ref{};
    if (H5Aread(a.get(), H5T_STD_REF_OBJ, &ref) < 0) fail("cannot read " + what);
    Handle target(H5Rdereference2(file_.get(), H5P_DEFAULT, H5R_OBJECT, &ref), H5Oclose);
    if (!target.valid()) fail(what + " refers to no object of the file");
    const ssize_t size = H5Iget_name(target.get(), nullptr, 0);
    if (size <= 0) fail(what + " refers to an object without a name");
    std::string out(std::size_t(size) + 1, '\0');
    H5Iget_name(target.get(), out.data(), out.size());
    out.resize(std::size_t(size));
    return out;
}

namespace {
// Chunks of at most this many bytes: below HDF5's default chunk cache (1 MiB), so a chunk
// being filled frame by frame stays cached and is compressed once, when it is evicted.
constexpr hsize_t kChunkBytes = hsize_t(1) << 18;
constexpr hsize_t kMaxChunkFrames = 64;
}  // namespace

Series File::create_series(const std::string& dataset, const std::vector<hsize_t>& frame, bool integer,
                           const std::string& unit) {
    make_group(parent_of(dataset));
    std::vector<hsize_t> dims{0}, max_dims{H5S_UNLIMITED}, chunk{1};
    hsize_t frame_values = 1;
    for (hsize_t v : frame) {
        dims.push_back(v);
        max_dims.push_back(v);
        chunk.push_back(std::max<hsize_t>(1, v));
        frame_values *= std::max<hsize_t>(1, v);
    }
    // A frame above the chunk size is cut along its first axis; smaller frames are grouped.
    const hsize_t value_bytes = 8;
    if (!frame.empty() && frame_values * value_bytes > kChunkBytes) {
        const hsize_t rest = frame_values / chunk[1];
        chunk[1] = std::max<hsize_t>(1, kChunkBytes / (rest * value_bytes));
    } else {
        chunk[0] = std::clamp<hsize_t>(kChunkBytes / (frame_values * value_bytes), 1, kMaxChunkFrames);
    }
    Handle space(H5Screate_simple(int(dims.size()), dims.data(), max_dims.data()), H5Sclose);
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), false);  // byte-identical files for identical data
    if (H5Pset_chunk(dcpl.get(), int(chunk.size()), chunk.data()) < 0)
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot chunk " + dataset);
    if (H5Zfilter_avail(H5Z_FILTER_SHUFFLE) > 0) H5Pset_shuffle(dcpl.get());
    if (H5Zfilter_avail(H5Z_FILTER_DEFLATE) > 0) H5Pset_deflate(dcpl.get(), 4);
    const hid_t type = integer ? H5T_NATIVE_INT64 : H5T_NATIVE_DOUBLE;
    Handle d(H5Dcreate2(file_.get(), dataset.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
             H5Dclose);
    if (!d.valid())
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot create dataset " + dataset);
    check_written("cannot create dataset " + dataset);
    if (!unit.empty()) write_attribute(dataset, "unit", unit);
    return Series(std::move(d), dataset, path_, frame, integer, status_);
}

void Series::append_raw(const void* data, std::size_t values, hid_t type) {
    auto failed = [&](const std::string& what) {
        throw Error(ErrorKind::external, detail::output_named_by(path_) + ": cannot append to " + name_ + ": " + what);
    };
    hsize_t expected = 1;
    for (hsize_t v : frame_) expected *= v;
    if (values != expected)
        throw Error(ErrorKind::internal, path_ + ": a frame of " + name_ + " has " + std::to_string(expected)
                                             + " values, got " + std::to_string(values));
    std::vector<hsize_t> dims{frames_ + 1}, start{frames_}, count{1};
    for (hsize_t v : frame_) {
        dims.push_back(v);
        start.push_back(0);
        count.push_back(v);
    }
    if (H5Dset_extent(dataset_.get(), dims.data()) < 0) failed("cannot extend");
    Handle file_space(H5Dget_space(dataset_.get()), H5Sclose);
    if (H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr) < 0)
        failed("cannot select the new frame");
    Handle memory(H5Screate_simple(int(count.size()), count.data(), nullptr), H5Sclose);
    if (H5Dwrite(dataset_.get(), type, memory.get(), file_space.get(), H5P_DEFAULT, data) < 0)
        failed("write failed (disk full?)");
    if (status_ && status_->error != 0)
        failed(std::string(status_->operation) + " failed: " + std::strerror(status_->error));
    ++frames_;
}

void Series::append(const std::vector<double>& frame) {
    JAMVIB_ASSERT(!integer_);
    append_raw(frame.data(), frame.size(), H5T_NATIVE_DOUBLE);
}
void Series::append(const std::vector<std::int64_t>& frame) {
    JAMVIB_ASSERT(integer_);
    append_raw(frame.data(), frame.size(), H5T_NATIVE_INT64);
}

}  // namespace jamvib::h5
