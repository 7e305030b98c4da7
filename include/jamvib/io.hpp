#pragma once
/// \file io.hpp
/// Packing files: HDF5 conforming to H5MD 1.1 (layout in data/README.md).
#include <memory>
#include <string>

#include "jamvib/packing.hpp"

namespace jamvib {

/// Reads a packing. Accepts time-independent datasets or H5MD time-dependent groups
/// (`value` with a leading time dimension; the last frame is used). Every array is
/// validated; an input error names the file and dataset.
Packing read_packing(const std::string& path);

/// Writes a packing atomically: to a temporary file beside \p path, renamed on success,
/// so a failed write leaves nothing behind and never truncates an existing file.
void write_packing(const std::string& path, const Packing& packing);

/// The author every output file records (H5MD /h5md/author@name): the name given to
/// set_file_author(), else the login name of the effective user (the account database, not
/// the environment), else "unknown". The library reads no environment variable for it
/// ($JAMVIB_AUTHOR is the command-line tool's).
std::string file_author();

/// Sets the author of the files written from now on; "" restores the default. Input error,
/// naming \p source (a flag or variable), for a name with control characters, a blank one,
/// or one above 256 bytes.
void set_file_author(const std::string& name, const std::string& source = "author");

/// True if \p path exists and is an HDF5 file.
bool is_hdf5_file(const std::string& path);

/// Writes through a temporary file and renames on commit(); the temporary is removed
/// if the object dies without commit (e.g. on an exception). The constructor checks that
/// the path names a file in an existing, writable directory (input error otherwise) and
/// creates the temporary `.NAME.tmp.HOST.PID.RANDOM` beside it. The jamvib CLI removes pending
/// temporaries when SIGINT, SIGTERM or SIGHUP ends it; temporaries of NAME left by a process
/// killed otherwise (kill -9; same host, PID no longer running) are removed by the next writer
/// of NAME.
class AtomicOutput {
public:
    explicit AtomicOutput(std::string path);
    ~AtomicOutput();
    AtomicOutput(const AtomicOutput&) = delete;
    AtomicOutput& operator=(const AtomicOutput&) = delete;
    /// The temporary path to write to.
    [[nodiscard]] const std::string& temporary_path() const noexcept { return temporary_; }
    [[nodiscard]] const std::string& path() const noexcept { return path_; }
    /// Renames the temporary onto the final path.
    void commit();

private:
    std::string path_, temporary_;
    bool committed_ = false;
};

/// AtomicOutput for a file that every rank of MPI_COMM_WORLD writes together (parallel HDF5).
/// Collective: every rank constructs it with the same \p path; rank 0 checks the path and
/// creates the one temporary (AtomicOutput), and every rank gets its name (an error on rank 0
/// is thrown on every rank). Every rank registers the temporary for the CLI's signal clean-up.
/// commit() is collective: rank 0 renames once every rank has called it (so has closed the
/// file). Destroyed without commit, the temporary is removed (by rank 0). On one rank (or
/// without MPI) it is an AtomicOutput.
class CollectiveOutput {
public:
    explicit CollectiveOutput(const std::string& path);
    ~CollectiveOutput();
    CollectiveOutput(const CollectiveOutput&) = delete;
    CollectiveOutput& operator=(const CollectiveOutput&) = delete;
    /// The temporary path every rank writes to (the same on every rank).
    [[nodiscard]] const std::string& temporary_path() const noexcept { return temporary_; }
    [[nodiscard]] const std::string& path() const noexcept { return path_; }
    /// Collective: renames the temporary onto the final path (on rank 0, after every rank got
    /// here); a failure of the rename is thrown on every rank.
    void commit();

private:
    std::string path_, temporary_;
    std::unique_ptr<AtomicOutput> owner_;  ///< rank 0's (creates, removes, renames)
    bool committed_ = false;
};

struct TrajectoryFrame;

/// An H5MD 1.1 trajectory file (data/README.md, "Trajectories") for MdOptions::trajectory:
/// the /h5md group, /particles/all with the box, diameters, masses and species of
/// \p packing, and the position and velocity elements, each frame appended as it comes
/// (memory O(N) for any number of frames). Written under a temporary name and renamed by
/// commit(); dropped without commit (an exception, a failed run), it leaves nothing at
/// \p path. \p path: as AtomicOutput (input error for a missing or unwritable directory).
class TrajectoryFile {
public:
    TrajectoryFile(const std::string& path, const Packing& packing);
    ~TrajectoryFile();
    TrajectoryFile(const TrajectoryFile&) = delete;
    TrajectoryFile& operator=(const TrajectoryFile&) = delete;
    /// Appends one frame; pass it as MdOptions::trajectory (e.g. a lambda calling append).
    void append(const TrajectoryFrame& frame);
    /// Frames appended so far.
    [[nodiscard]] std::size_t frames() const noexcept;
    /// Closes the file and renames it onto the path.
    void commit();

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace jamvib
