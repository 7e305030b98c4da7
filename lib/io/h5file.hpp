#pragma once
// Internal: a small checked, RAII layer over the HDF5 C API used by every jamvib file
// format. Every failing call throws jamvib::Error naming the file and object (STYLE rule 2);
// HDF5's own error stack printing is switched off.
#include <hdf5.h>
#include <mpi.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "jamvib/error.hpp"

namespace jamvib::h5 {

namespace posix {
struct WriteStatus;
}

/// Move-only owner of an hid_t with the matching close function.
class Handle {
public:
    Handle() = default;
    Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
    ~Handle() { reset(); }
    Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
    Handle& operator=(Handle&& o) noexcept {
        if (this != &o) {
            reset();
            id_ = std::exchange(o.id_, H5I_INVALID_HID);
            close_ = o.close_;
        }
        return *this;
    }
    Handle(const Handle&) = delete;
    Handle& operator=(const Handle&) = delete;
    [[nodiscard]] hid_t get() const noexcept { return id_; }
    [[nodiscard]] bool valid() const noexcept { return id_ >= 0; }
    /// Gives up ownership without closing.
    hid_t release() noexcept { return std::exchange(id_, H5I_INVALID_HID); }
    void reset() noexcept {
        if (id_ >= 0 && close_) close_(id_);  // never throws
        id_ = H5I_INVALID_HID;
    }

private:
    hid_t id_ = H5I_INVALID_HID;
    herr_t (*close_)(hid_t) = nullptr;
};

/// An open HDF5 file. Errors are input errors for readers (a bad file is bad input) and
/// external errors for writers.
class File {
public:
    /// Opens \p path read-only; throws an input error if it is missing or not HDF5.
    static File open_read(const std::string& path);
    /// Creates (truncates) \p path for writing.
    static File create(const std::string& path);
    /// Opens an existing file read-write.
    static File open_write(const std::string& path);
    /// Opens an existing file read-write on every rank of \p comm through MPI-IO (parallel
    /// HDF5). Collective, as are every later call on the file and close(): the ranks make the
    /// same calls in the same order (write_columns with each rank's own columns).
    static File open_write_parallel(const std::string& path, MPI_Comm comm);

    [[nodiscard]] const std::string& path() const noexcept { return path_; }
    [[nodiscard]] bool exists(const std::string& object) const;
    [[nodiscard]] bool is_group(const std::string& object) const;
    /// Creates the group and its parents if missing.
    void make_group(const std::string& group);
    /// Copies \p object of \p source (a group with everything in it, or a dataset) to
    /// \p destination in this file (its parent groups are created).
    void copy_from(const File& source, const std::string& object, const std::string& destination);

    /// Shape of a numeric dataset; input error if it is missing, not numeric, or declares
    /// more values than the file stores (see open_numeric).
    [[nodiscard]] std::vector<hsize_t> shape(const std::string& dataset) const;
    /// Shape of one frame of an element (read_element_*) without reading it.
    [[nodiscard]] std::vector<hsize_t> element_shape(const std::string& element) const;
    /// Reads a whole dataset converted to the requested type.
    [[nodiscard]] std::vector<double> read_double(const std::string& dataset,
                                                  std::vector<hsize_t>* dims = nullptr) const;
    [[nodiscard]] std::vector<std::int64_t> read_int64(const std::string& dataset,
                                                       std::vector<hsize_t>* dims = nullptr) const;
    /// Reads the last frame of an H5MD time-dependent element (group with `value`) or a
    /// plain dataset, so both layouts load. Only that frame is read.
    [[nodiscard]] std::vector<double> read_element_double(const std::string& element, std::vector<hsize_t>* dims) const;
    [[nodiscard]] std::vector<std::int64_t> read_element_int64(const std::string& element,
                                                               std::vector<hsize_t>* dims) const;
    /// Rows [first_row, first_row + rows) of the first dimension of an element's (last) frame;
    /// \p dims receives the whole frame's shape. Input error if the rows are not all there.
    [[nodiscard]] std::vector<double> read_element_rows_double(const std::string& element, hsize_t first_row,
                                                               hsize_t rows, std::vector<hsize_t>* dims) const;
    [[nodiscard]] std::vector<std::int64_t> read_element_rows_int64(const std::string& element, hsize_t first_row,
                                                                    hsize_t rows, std::vector<hsize_t>* dims) const;
    [[nodiscard]] bool element_exists(const std::string& element) const;

    void write(const std::string& dataset, const std::vector<double>& data, const std::vector<hsize_t>& dims);
    /// Writes a physical quantity with its H5MD `unit` attribute (a unit string of lib/io/h5md.hpp).
    void write(const std::string& dataset, const std::vector<double>& data, const std::vector<hsize_t>& dims,
               const std::string& unit);
    void write(const std::string& dataset, const std::vector<std::int64_t>& data, const std::vector<hsize_t>& dims);
    void write(const std::string& dataset, const std::vector<std::int32_t>& data, const std::vector<hsize_t>& dims);
    void write(const std::string& dataset, const std::vector<std::int8_t>& data, const std::vector<hsize_t>& dims);

    /// Creates a 2-D double dataset [rows][columns] (contiguous, its storage allocated now and
    /// never filled: every entry is to be written, by write_columns) with its H5MD unit.
    void create_matrix(const std::string& dataset, hsize_t rows, hsize_t columns, const std::string& unit);
    /// Writes columns [first_column, first_column + columns) of every row of the 2-D double
    /// dataset \p dataset: row r's values at data[r · stride], …, data[r · stride + columns − 1].
    /// In a parallel file collective (one MPI-IO collective write a call, split in calls of at
    /// most 1 GiB a rank), each rank with its own range, possibly empty.
    void write_columns(const std::string& dataset, const double* data, hsize_t stride, hsize_t first_column,
                       hsize_t columns);

    [[nodiscard]] bool has_attribute(const std::string& object, const std::string& name) const;
    /// Whether the attribute is stored with an integer type.
    [[nodiscard]] bool attribute_is_integer(const std::string& object, const std::string& name) const;
    [[nodiscard]] double read_attribute_double(const std::string& object, const std::string& name) const;
    [[nodiscard]] std::int64_t read_attribute_int64(const std::string& object, const std::string& name) const;
    [[nodiscard]] std::string read_attribute_string(const std::string& object, const std::string& name) const;
    /// A string attribute that is a scalar or a 1-D array of fixed or variable length strings.
    [[nodiscard]] std::vector<std::string> read_attribute_strings(const std::string& object,
                                                                  const std::string& name) const;
    void write_attribute(const std::string& object, const std::string& name, double value);
    void write_attribute(const std::string& object, const std::string& name, std::int64_t value);
    void write_attribute(const std::string& object, const std::string& name, const std::string& value);
    void write_attribute(const std::string& object, const std::string& name, const std::vector<std::string>& values);
    void write_attribute(const std::string& object, const std::string& name, const std::vector<std::int32_t>& values);

    /// Writes an HDF5 object reference (H5R_OBJECT) to the existing object \p target.
    void write_reference_attribute(const std::string& object, const std::string& name, const std::string& target);
    /// Whether the attribute is an object reference.
    [[nodiscard]] bool attribute_is_reference(const std::string& object, const std::string& name) const;
    /// The path of the object a reference attribute points to; input error if it points nowhere.
    [[nodiscard]] std::string read_reference_attribute(const std::string& object, const std::string& name) const;

    /// Creates an empty growing dataset of frames of shape \p frame (a leading unlimited
    /// time dimension), chunked a few frames at a time and, where HDF5 has the filters,
    /// compressed (shuffle + deflate). Chunks stay below HDF5's chunk cache and the returned
    /// Series keeps the dataset open, so appending a frame never rereads a chunk.
    /// \p unit: the H5MD unit string, "" for none.
    class Series create_series(const std::string& dataset, const std::vector<hsize_t>& frame, bool integer,
                               const std::string& unit = "");

    /// Flushes and closes; errors are reported (the destructor closes silently).
    void close();
    /// Throws "PATH: \p what (write: REASON)" if a write to this file has failed (h5_driver.hpp:
    /// HDF5 itself is not told). Every call of File that writes checks it.
    void check_written(const std::string& what) const;

private:
    std::string path_;
    Handle file_;
    bool for_read_ = true;
    /// The first I/O error of a file opened for writing (h5_driver.hpp), named by fail().
    std::shared_ptr<posix::WriteStatus> status_;
    MPI_Comm comm_ = MPI_COMM_NULL;  ///< the ranks of a parallel file (open_write_parallel)
    /// Bytes of the file on disk when opened for reading (no bound for files being written).
    hsize_t file_size_ = std::numeric_limits<hsize_t>::max();
    [[noreturn]] void fail(const std::string& what) const;
    /// Opens a numeric dataset and its shape, and checks before anything is allocated that
    /// the file really stores the values its dataspace declares: unfiltered storage covering
    /// every byte, filtered storage at most deflate's maximum expansion, and no external,
    /// virtual or fill-only data.
    Handle open_numeric(const std::string& dataset, std::vector<hsize_t>& dims) const;
};

/// An open growing dataset of File::create_series; must not outlive its File.
class Series {
public:
    Series(Handle dataset, std::string name, std::string path, std::vector<hsize_t> frame, bool integer,
           std::shared_ptr<posix::WriteStatus> status = nullptr)
        : dataset_(std::move(dataset)),
          name_(std::move(name)),
          path_(std::move(path)),
          frame_(std::move(frame)),
          integer_(integer),
          status_(std::move(status)) {}
    /// Appends one frame (its values in row-major order).
    void append(const std::vector<double>& frame);
    void append(const std::vector<std::int64_t>& frame);
    [[nodiscard]] hsize_t frames() const noexcept { return frames_; }

private:
    Handle dataset_;
    std::string name_, path_;
    std::vector<hsize_t> frame_;
    bool integer_ = false;
    std::shared_ptr<posix::WriteStatus> status_;  ///< its File's (h5_driver.hpp)
    hsize_t frames_ = 0;
    void append_raw(const void* data, std::size_t values, hid_t type);
};

}  // namespace jamvib::h5
