#pragma once
// Internal: the HDF5 file driver of every file jamvib writes on one rank. It does what
// HDF5's default POSIX driver (sec2) does, except that a failed write, truncation or close
// (disk full, a file-size limit, EIO) is recorded in a WriteStatus and not returned to HDF5:
// File checks the status after each call that writes and throws, naming the output and the
// reason. HDF5 1.10 is left in a state it cannot recover from by an I/O failure: a failed
// flush leaves its metadata cache half-prepared, so that the close fails too; a failed close
// frees the file but keeps its identifier, and HDF5's shutdown (at MPI_Finalize, or at exit)
// closes that identifier again and crashes (docs/design.md, "Files that fail to write").
#include <hdf5.h>

#include <memory>

#include "io/h5file.hpp"

namespace jamvib::h5::posix {

/// The first I/O error of a file written through writing_access(), shared by the File (and
/// its Series) and the driver.
struct WriteStatus {
    int error = 0;            ///< errno of the first failed write, truncation or close (0: none)
    const char* operation{};  ///< "write", "truncate" or "close" (null: none)
};

/// A file-access property list selecting the writing driver, reporting to \p status (an
/// invalid Handle if HDF5 refuses it). Where HDF5's driver class has another layout than
/// 1.10's and 1.12's, HDF5's default driver, whose errors HDF5 sees as before.
Handle writing_access(const std::shared_ptr<WriteStatus>& status);

}  // namespace jamvib::h5::posix
