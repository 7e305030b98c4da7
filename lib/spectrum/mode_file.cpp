// Mode files: /modes/{eigenvalues, frequencies, residuals, participation[, eigenvectors]}.
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

namespace {

/// The 1-D arrays of /modes (one value a mode), written by both writers.
void write_mode_arrays(h5::File& f, const Spectrum& s) {
    f.make_group("/modes");
    const std::vector<hsize_t> dims{hsize_t(s.size())};
    f.write("/modes/eigenvalues", s.eigenvalues, dims, h5md::unit::eigenvalue);
    f.write("/modes/frequencies", s.frequencies, dims, h5md::unit::frequency);
    f.write("/modes/residuals", s.residuals, dims, h5md::unit::eigenvalue);
    f.write("/modes/participation", s.participation, dims, h5md::unit::dimensionless);
}

/// The attributes of /modes, written by both writers.
void write_mode_attributes(h5::File& f, const Spectrum& s, const ModeFileMetadata& meta) {
    f.write_attribute("/modes", "n_zero_removed", std::int64_t(s.n_zero_removed));
    f.write_attribute("/modes", "n_rattlers", std::int64_t(s.n_rattlers));
    f.write_attribute("/modes", "n_zero_unexpected", std::int64_t(s.n_zero_unexpected));
    f.write_attribute("/modes", "n_negative", std::int64_t(s.n_negative));
    f.write_attribute("/modes", "n_particles", std::int64_t(s.n));
    f.write_attribute("/modes", "n_dof", std::int64_t(s.n_dof));
    f.write_attribute("/modes", "zero_threshold", s.zero_threshold);
    f.write_attribute("/modes", "k_max", s.k_max);
    f.write_attribute("/modes", "certified", std::int64_t(s.certified ? 1 : 0));
    f.write_attribute("/modes", "inertia_below", std::int64_t(s.inertia_below));
    f.write_attribute("/modes", "inertia_shift", s.inertia_shift);
    f.write_attribute("/modes", "residual_bound", s.residual_bound);
    f.write_attribute("/modes", "tolerance", s.tolerance);
    f.write_attribute("/modes", "seconds", s.seconds);
    f.write_attribute("/modes", "solver", s.solver);
    f.write_attribute("/modes", "packing", meta.packing);
    f.write_attribute("/modes", "alpha", meta.alpha);
    f.write_attribute("/modes", "sides", to_string(meta.sides));
    f.write_attribute("/modes", "stressed", std::int64_t(meta.stressed ? 1 : 0));
    f.write_attribute("/modes", "mass_weighted", std::int64_t(meta.mass_weighted ? 1 : 0));
}

/// What every rank states of its Spectrum before a collective write, so that each can check
/// the others' against its own without a collective going astray.
struct RankShape {
    std::uint64_t modes, n, first_disk, end_disk, distributed, vectors, arrays_ok;
};

/// The columns of /modes/eigenvectors this rank writes: [2 first, 2 end) from rows of
/// \p stride doubles at \p data (its interval distributed; an equal share of the disks, from
/// its whole copy, gathered).
struct ColumnRange {
    bool written = false;  ///< the dataset is written (some rank holds vectors)
    std::size_t first = 0, end = 0, stride = 0;
    const double* data = nullptr;
};

/// Checks every rank's shape (the same table on every rank, so the same verdict) and returns
/// this rank's columns; input error naming what does not match.
ColumnRange columns_to_write(const Spectrum& s, const std::vector<RankShape>& shapes, int rank,
                             const std::string& path) {
    const RankShape& zero = shapes.front();
    const std::size_t P = shapes.size();
    // Vectors are written if any rank holds some (a rank whose interval is empty holds none
    // and still takes part); then every rank with disks must hold them.
    const bool any_vectors = std::any_of(shapes.begin(), shapes.end(), [](const RankShape& r) { return r.vectors; });
    for (std::size_t q = 0; q < P; ++q) {
        const RankShape& r = shapes[q];
        const std::string who = path + ": rank " + std::to_string(q) + "'s spectrum ";
        JAMVIB_VERIFY(r.arrays_ok, who + "has arrays of different lengths or eigenvectors of the wrong size");
        JAMVIB_VERIFY(r.modes == zero.modes && r.n == zero.n && r.distributed == zero.distributed,
                      who + "(" + std::to_string(r.modes) + " modes of N = " + std::to_string(r.n) + ", "
                          + (r.distributed ? "distributed" : "gathered") + " vectors) differs from rank 0's ("
                          + std::to_string(zero.modes) + " modes of N = " + std::to_string(zero.n) + ", "
                          + (zero.distributed ? "distributed" : "gathered") + ")");
        JAMVIB_VERIFY(!any_vectors || r.vectors || r.modes == 0 || r.end_disk == r.first_disk,
                      who + "holds no eigenvectors, but other ranks do");
        if (!zero.distributed) continue;
        const std::uint64_t expected_first = q == 0 ? 0 : shapes[q - 1].end_disk;
        JAMVIB_VERIFY(r.first_disk == expected_first && r.first_disk <= r.end_disk && r.end_disk <= r.n
                          && (q + 1 < P || r.end_disk == r.n),
                      who + "holds disks [" + std::to_string(r.first_disk) + ", " + std::to_string(r.end_disk)
                          + "): the ranks' intervals must tile [0, " + std::to_string(r.n) + ") in rank order");
    }
    ColumnRange c;
    if (!any_vectors) return c;
    c.written = true;
    if (s.vectors_layout == VectorsLayout::distributed) {
        c.first = 2 * s.vectors_first_disk;
        c.end = 2 * s.vectors_end_disk;
        c.stride = c.end - c.first;
        c.data = s.eigenvectors.data();
    } else {
        const auto q = std::size_t(rank);
        c.first = 2 * (s.n * q / P);
        c.end = 2 * (s.n * (q + 1) / P);
        c.stride = 2 * s.n;
        c.data = s.eigenvectors.data() + c.first;
    }
    return c;
}

}  // namespace

void write_modes(const std::string& path, const Spectrum& s, const ModeFileMetadata& meta) {
    const std::size_t k = s.size();
    JAMVIB_ASSERT(s.frequencies.size() == k && s.residuals.size() == k && s.participation.size() == k);
    // A distributed spectrum of one rank holds every disk: the same [K][2N] array.
    JAMVIB_VERIFY(
        s.vectors_layout == VectorsLayout::gathered || (s.vectors_first_disk == 0 && s.vectors_end_disk == s.n),
        path + ": this rank's eigenvectors hold disks [" + std::to_string(s.vectors_first_disk) + ", "
            + std::to_string(s.vectors_end_disk) + ") of " + std::to_string(s.n)
            + "; write a distributed spectrum with write_modes_collective");
    JAMVIB_ASSERT(s.eigenvectors.empty() || s.eigenvectors.size() == k * 2 * s.n);
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        write_mode_arrays(f, s);
        if (!s.eigenvectors.empty())
            f.write("/modes/eigenvectors", s.eigenvectors, {hsize_t(k), hsize_t(2 * s.n)}, h5md::unit::dimensionless);
        write_mode_attributes(f, s, meta);
        f.close();
    }
    out.commit();
}

void write_modes_collective(const std::string& path, const Spectrum& s, const ModeFileMetadata& meta) {
    const int P = world_size(), rank = world_rank();
    const std::size_t k = s.size();
    const bool distributed = s.vectors_layout == VectorsLayout::distributed;
    const std::size_t width = s.vector_length();
    const RankShape mine{k,
                         s.n,
                         distributed ? s.vectors_first_disk : 0,
                         distributed ? s.vectors_end_disk : s.n,
                         distributed ? 1u : 0u,
                         s.eigenvectors.empty() ? 0u : 1u,
                         s.frequencies.size() == k && s.residuals.size() == k && s.participation.size() == k
                             && (s.eigenvectors.empty() || s.eigenvectors.size() == k * width)
                             && (!distributed || s.vectors_first_disk <= s.vectors_end_disk)};
    std::vector<RankShape> shapes(std::size_t(std::max(P, 1)));
    static_assert(sizeof(RankShape) == 7 * sizeof(std::uint64_t));
    if (P > 1) MPI_Allgather(&mine, 7, MPI_UINT64_T, shapes.data(), 7, MPI_UINT64_T, MPI_COMM_WORLD);
    else shapes[0] = mine;
    const ColumnRange columns = columns_to_write(s, shapes, rank, path);  // the same verdict on every rank
    if (P <= 1) {
        write_modes(path, s, meta);
        return;
    }
    const bool vectors = columns.written;
    CollectiveOutput out(path);
    // 1. Rank 0 alone writes what is not a vector and creates the vectors' dataset (so no
    //    metadata depends on values that differ between ranks, such as s.seconds).
    std::exception_ptr failure;
    if (rank == 0) {
        try {
            h5::File f = h5md::create_file(out.temporary_path());
            write_mode_arrays(f, s);
            if (vectors) f.create_matrix("/modes/eigenvectors", k, 2 * s.n, h5md::unit::dimensionless);
            write_mode_attributes(f, s, meta);
            f.close();
        } catch (...) {
            failure = std::current_exception();
        }
    }
    throw_if_any_rank_failed(failure);
    // 2. Every rank writes its columns in one collective write. The file is closed (collective)
    //    only after every rank's write has been agreed on, so that no rank closes alone.
    if (vectors) {
        std::optional<h5::File> f;
        try {
            f.emplace(h5::File::open_write_parallel(out.temporary_path(), MPI_COMM_WORLD));
        } catch (...) {
            failure = std::current_exception();
        }
        throw_if_any_rank_failed(failure);
        try {
            f->write_columns("/modes/eigenvectors", columns.data, columns.stride, columns.first,
                             columns.end - columns.first);
        } catch (...) {
            failure = std::current_exception();
        }
        throw_if_any_rank_failed(failure);
        try {
            f->close();
        } catch (...) {
            failure = std::current_exception();
        }
        throw_if_any_rank_failed(failure);
    }
    out.commit();
}

Spectrum read_modes(const std::string& path, ModeFileMetadata* meta) {
    const h5::File f = h5::File::open_read(path);
    JAMVIB_VERIFY(f.is_group("/modes"), path + ": no /modes group (not a mode file)");
    Spectrum s;
    auto read_1d = [&](const char* name) {
        std::vector<hsize_t> dims;
        auto v = f.read_double(std::string("/modes/") + name, &dims);
        JAMVIB_VERIFY(dims.size() == 1, path + ": /modes/" + name + " must be 1-D");
        for (double x : v) JAMVIB_VERIFY(std::isfinite(x), path + ": /modes/" + name + " holds NaN or Inf");
        return v;
    };
    s.eigenvalues = read_1d("eigenvalues");
    s.frequencies = read_1d("frequencies");
    s.residuals = read_1d("residuals");
    s.participation = read_1d("participation");
    const std::size_t k = s.eigenvalues.size();
    JAMVIB_VERIFY(s.frequencies.size() == k && s.residuals.size() == k && s.participation.size() == k,
                  path + ": /modes datasets have different lengths");
    for (std::size_t i = 1; i < k; ++i)
        JAMVIB_VERIFY(s.eigenvalues[i] >= s.eigenvalues[i - 1], path + ": /modes/eigenvalues are not ascending");
    auto attr_int = [&](const char* name, std::int64_t fallback) {
        return f.has_attribute("/modes", name) ? f.read_attribute_int64("/modes", name) : fallback;
    };
    JAMVIB_VERIFY(f.has_attribute("/modes", "n_zero_removed") && f.has_attribute("/modes", "n_rattlers")
                      && f.has_attribute("/modes", "solver"),
                  path + ": /modes needs attributes n_zero_removed, n_rattlers and solver");
    s.n_zero_removed = std::size_t(attr_int("n_zero_removed", 0));
    s.n_rattlers = std::size_t(attr_int("n_rattlers", 0));
    s.n_zero_unexpected = std::size_t(attr_int("n_zero_unexpected", 0));
    s.n_negative = std::size_t(attr_int("n_negative", 0));
    s.n_dof = std::size_t(attr_int("n_dof", 0));
    s.solver = f.read_attribute_string("/modes", "solver");
    if (f.has_attribute("/modes", "zero_threshold"))
        s.zero_threshold = f.read_attribute_double("/modes", "zero_threshold");
    if (f.has_attribute("/modes", "k_max")) s.k_max = f.read_attribute_double("/modes", "k_max");
    s.certified = attr_int("certified", 0) != 0;
    s.inertia_below = attr_int("inertia_below", -1);
    for (const char* name : {"inertia_shift", "residual_bound", "tolerance"}) {
        if (!f.has_attribute("/modes", name)) continue;
        const double x = f.read_attribute_double("/modes", name);
        JAMVIB_VERIFY(std::isfinite(x), path + ": /modes attribute " + std::string(name) + " is " + format_number(x));
        (std::string(name) == "inertia_shift"    ? s.inertia_shift
         : std::string(name) == "residual_bound" ? s.residual_bound
                                                 : s.tolerance) = x;
    }
    if (f.has_attribute("/modes", "seconds")) s.seconds = f.read_attribute_double("/modes", "seconds");
    std::int64_t n = attr_int("n_particles", -1);
    if (f.exists("/modes/eigenvectors")) {
        std::vector<hsize_t> dims;
        s.eigenvectors = f.read_double("/modes/eigenvectors", &dims);
        JAMVIB_VERIFY(dims.size() == 2 && dims[0] == k && dims[1] % 2 == 0,
                      path + ": /modes/eigenvectors must be [K, 2N] with K = " + std::to_string(k));
        JAMVIB_VERIFY(n < 0 || dims[1] == hsize_t(2 * n), path + ": /modes/eigenvectors has " + std::to_string(dims[1])
                                                              + " columns, expected 2N = " + std::to_string(2 * n));
        n = std::int64_t(dims[1] / 2);
        for (double x : s.eigenvectors)
            JAMVIB_VERIFY(std::isfinite(x), path + ": /modes/eigenvectors holds NaN or Inf");
    }
    JAMVIB_VERIFY(n >= 0, path + ": /modes needs attribute n_particles (or /modes/eigenvectors)");
    s.n = std::size_t(n);
    if (meta) {
        meta->packing = f.has_attribute("/modes", "packing") ? f.read_attribute_string("/modes", "packing") : "";
        meta->alpha = f.has_attribute("/modes", "alpha") ? f.read_attribute_double("/modes", "alpha") : 1.0;
        meta->sides = f.has_attribute("/modes", "sides")
                          ? parse_sides(f.read_attribute_string("/modes", "sides"), path + ": /modes attribute sides")
                          : Sides::single;
        meta->stressed = attr_int("stressed", 1) != 0;
        meta->mass_weighted = attr_int("mass_weighted", 1) != 0;
    }
    return s;
}

}  // namespace jamvib
