// The writing driver of lib/io/h5_driver.hpp: POSIX pread/pwrite on one descriptor, as
// HDF5's sec2 driver, except that a failed write, truncation or close is recorded for the
// File rather than returned to HDF5.
#include "io/h5_driver.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <limits>
#include <type_traits>

namespace jamvib::h5::posix {

#if H5_VERS_MAJOR == 1 && H5_VERS_MINOR <= 12  // the driver class layout of HDF5 1.10 and 1.12

namespace {

// Driver information in a file-access list: the status the files opened with it report to.
struct Info {
    std::shared_ptr<WriteStatus> status;
};

struct PosixFile {
    H5FD_t pub{};  // first: HDF5 sees a PosixFile* as an H5FD_t*
    int fd = -1;
    haddr_t eoa = 0, eof = 0;
    dev_t device{};
    ino_t inode{};
    std::shared_ptr<WriteStatus>* status = nullptr;  // owned (a pointer keeps PosixFile standard-layout)
};

static_assert(std::is_standard_layout_v<PosixFile>, "a PosixFile* must convert to its H5FD_t*");

PosixFile* as_file(H5FD_t* f) { return reinterpret_cast<PosixFile*>(f); }
const PosixFile* as_file(const H5FD_t* f) { return reinterpret_cast<const PosixFile*>(f); }

// The largest address an off_t reaches (sec2's bound).
constexpr haddr_t max_address = (haddr_t(1) << (8 * sizeof(off_t) - 1)) - 1;

// A failure of \p what with errno \p err: recorded in the status (the first one) and
// not returned to HDF5 (see h5_driver.hpp).
herr_t failed(PosixFile* f, const char* what, int err) {
    if (f->status && *f->status && (*f->status)->error == 0) {
        (*f->status)->error = err;
        (*f->status)->operation = what;
    }
    return 0;
}

void* info_copy(const void* info) { return new Info(*static_cast<const Info*>(info)); }

herr_t info_free(void* info) {
    delete static_cast<Info*>(info);
    return 0;
}

void* info_get(H5FD_t* file) {
    const PosixFile* f = as_file(file);
    return new Info{f->status ? *f->status : nullptr};
}

H5FD_t* open_file(const char* name, unsigned flags, hid_t fapl, haddr_t maxaddr) {
    if (name == nullptr || *name == '\0' || maxaddr == 0 || maxaddr == HADDR_UNDEF || maxaddr > max_address)
        return nullptr;
    int o_flags = (flags & H5F_ACC_RDWR) ? O_RDWR : O_RDONLY;
    if (flags & H5F_ACC_TRUNC) o_flags |= O_TRUNC;
    if (flags & H5F_ACC_CREAT) o_flags |= O_CREAT;
    if (flags & H5F_ACC_EXCL) o_flags |= O_EXCL;
    const int fd = ::open(name, o_flags | O_CLOEXEC, 0666);
    if (fd < 0) return nullptr;
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        ::close(fd);
        return nullptr;
    }
    auto* f = new PosixFile;
    f->fd = fd;
    f->eof = haddr_t(st.st_size);
    f->device = st.st_dev;
    f->inode = st.st_ino;
    if (const auto* info = static_cast<const Info*>(H5Pget_driver_info(fapl)))
        f->status = new std::shared_ptr<WriteStatus>(info->status);
    return &f->pub;
}

herr_t close_file(H5FD_t* file) {
    PosixFile* f = as_file(file);
    const int rc = ::close(f->fd);
    const int err = errno;
    herr_t out = 0;
    if (rc != 0) out = failed(f, "close", err);
    delete f->status;
    delete f;
    return out;
}

int compare(const H5FD_t* a, const H5FD_t* b) {
    const PosixFile *x = as_file(a), *y = as_file(b);
    if (x->device != y->device) return x->device < y->device ? -1 : 1;
    if (x->inode != y->inode) return x->inode < y->inode ? -1 : 1;
    return 0;
}

herr_t query(const H5FD_t*, unsigned long* flags) {
    // What sec2 declares: HDF5 may aggregate and cache small writes, and the files are
    // ordinary HDF5 files that any driver reads.
    if (flags)
        *flags = H5FD_FEAT_AGGREGATE_METADATA | H5FD_FEAT_ACCUMULATE_METADATA | H5FD_FEAT_DATA_SIEVE
                 | H5FD_FEAT_AGGREGATE_SMALLDATA | H5FD_FEAT_POSIX_COMPAT_HANDLE | H5FD_FEAT_DEFAULT_VFD_COMPATIBLE;
    return 0;
}

haddr_t get_eoa(const H5FD_t* file, H5FD_mem_t) { return as_file(file)->eoa; }

herr_t set_eoa(H5FD_t* file, H5FD_mem_t, haddr_t addr) {
    as_file(file)->eoa = addr;
    return 0;
}

haddr_t get_eof(const H5FD_t* file, H5FD_mem_t) { return as_file(file)->eof; }

// The descriptor, as sec2 gives it.
herr_t get_handle(H5FD_t* file, hid_t, void** handle) {
    if (handle == nullptr) return -1;
    *handle = &as_file(file)->fd;
    return 0;
}

herr_t read_file(H5FD_t* file, H5FD_mem_t, hid_t, haddr_t addr, size_t size, void* buffer) {
    PosixFile* f = as_file(file);
    if (addr == HADDR_UNDEF || addr > max_address || size > max_address - addr) return -1;
    auto* out = static_cast<unsigned char*>(buffer);
    while (size > 0) {
        const size_t chunk = std::min<size_t>(size, std::numeric_limits<int>::max());
        const ssize_t n = ::pread(f->fd, out, chunk, off_t(addr));
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) return -1;
        if (n == 0) {  // past the end of the file: zeros, as sec2
            std::memset(out, 0, size);
            break;
        }
        out += n;
        addr += haddr_t(n);
        size -= size_t(n);
    }
    return 0;
}

herr_t write_file(H5FD_t* file, H5FD_mem_t, hid_t, haddr_t addr, size_t size, const void* buffer) {
    PosixFile* f = as_file(file);
    if (addr == HADDR_UNDEF || addr > max_address || size > max_address - addr) return -1;
    const haddr_t end = addr + size;
    const auto* in = static_cast<const unsigned char*>(buffer);
    while (size > 0) {
        const size_t chunk = std::min<size_t>(size, std::numeric_limits<int>::max());
        const ssize_t n = ::pwrite(f->fd, in, chunk, off_t(addr));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return failed(f, "write", n < 0 ? errno : ENOSPC);
        in += n;
        addr += haddr_t(n);
        size -= size_t(n);
    }
    f->eof = std::max(f->eof, end);
    return 0;
}

herr_t truncate_file(H5FD_t* file, hid_t, hbool_t) {
    PosixFile* f = as_file(file);
    if (f->eoa == f->eof) return 0;
    if (::ftruncate(f->fd, off_t(f->eoa)) != 0) return failed(f, "truncate", errno);
    f->eof = f->eoa;
    return 0;
}

// No lock callbacks (sec2 takes flock): the outputs are temporaries (AtomicOutput) that no
// other program opens before they are renamed, and flock fails on some network file systems.
H5FD_class_t make_class() {
    H5FD_class_t c{};
    c.name = "jamvib_posix";
    c.maxaddr = max_address;
    c.fc_degree = H5F_CLOSE_WEAK;
    c.fapl_size = sizeof(Info);
    c.fapl_get = info_get;
    c.fapl_copy = info_copy;
    c.fapl_free = info_free;
    c.open = open_file;
    c.close = close_file;
    c.cmp = compare;
    c.query = query;
    c.get_eoa = get_eoa;
    c.set_eoa = set_eoa;
    c.get_eof = get_eof;
    c.get_handle = get_handle;
    c.read = read_file;
    c.write = write_file;
    c.truncate = truncate_file;
    const H5FD_mem_t map[H5FD_MEM_NTYPES] = H5FD_FLMAP_DICHOTOMY;
    for (int k = 0; k < H5FD_MEM_NTYPES; ++k) c.fl_map[k] = map[k];
    return c;
}

// The driver's identifier, registered again if HDF5 was shut down and restarted (H5close).
hid_t driver() {
    static const H5FD_class_t cls = make_class();
    static hid_t id = H5I_INVALID_HID;
    if (id < 0 || H5Iget_type(id) != H5I_VFL) id = H5FDregister(&cls);
    return id;
}

}  // namespace

Handle writing_access(const std::shared_ptr<WriteStatus>& status) {
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    const hid_t id = driver();
    const Info info{status};
    if (!fapl.valid() || id < 0 || H5Pset_driver(fapl.get(), id, &info) < 0) return Handle();
    return fapl;
}

#else  // a driver class of another layout: HDF5's default driver

Handle writing_access(const std::shared_ptr<WriteStatus>&) { return Handle(H5Pcreate(H5P_FILE_ACCESS), H5Pclose); }

#endif

}  // namespace jamvib::h5::posix
