// read_packing_slab: a packing file read in parts, one even range of particles and of the
// contact network a rank (HDF5 hyperslabs, each rank reading its own rows of the file).
#include "jamvib/packing_slab.hpp"

#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>
#include <optional>

#include "core/agreed.hpp"
#include "core/packing_checks.hpp"
#include "import.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "packing_file.hpp"

namespace jamvib {

using detail::agreed_over_ranks;

bool packing_file_splits(const std::string& path) {
    return detail::sniff_packing_format(path) == detail::ForeignFormat::none;
}

PackingSlab read_packing_slab(const std::string& path) {
    const std::size_t rank = std::size_t(world_rank()), ranks = std::size_t(world_size());
    const bool mpi = ranks > 1;
    PackingSlab slab;
    Packing part;  // this rank's rows, as a Packing for the per-disk checks
    std::size_t first = 0;
    std::optional<h5::File> file;
    detail::PackingFile h;
    agreed_over_ranks([&] {
        JAMVIB_VERIFY(packing_file_splits(path),
                      path + ": another tool's format (extended XYZ, LAMMPS data) is read whole, not in parts");
        file.emplace(h5::File::open_read(path));
        h = detail::read_packing_header(*file, path);
        first = detail::even_split_first(h.n, rank, ranks);
        const std::size_t count = detail::even_split_first(h.n, rank + 1, ranks) - first;
        part = detail::read_packing_rows(*file, h, path, first, count);
        if (h.has_contacts) {
            const std::size_t c0 = detail::even_split_first(h.n_contacts, rank, ranks);
            part.contacts =
                detail::read_contact_rows(*file, c0, detail::even_split_first(h.n_contacts, rank + 1, ranks) - c0);
        }
    });
    // The open box's extent and the diameters' range are the whole packing's.
    double extent[2] = {1.0, 1.0};  // nothing here can fail: no agreement needed
    double range[2] = {-std::numeric_limits<double>::infinity(),
                       -std::numeric_limits<double>::infinity()};  // −min, max
    if (!h.has_edges) {
        const auto e = detail::open_box_extent(part);
        extent[0] = e[0];
        extent[1] = e[1];
    }
    for (double d : part.diameter) {
        range[0] = std::max(range[0], -d);
        range[1] = std::max(range[1], d);
    }
    if (mpi) {
        MPI_Allreduce(MPI_IN_PLACE, extent, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        MPI_Allreduce(MPI_IN_PLACE, range, 2, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    }
    if (!h.has_edges) part.box.edges = {extent[0], extent[1]};
    detail::GeometrySummary g;
    g.min_diameter = -range[0];
    g.max_diameter = range[1];
    detail::CompensatedSum covered;  // Σ σ², as Packing::packing_fraction
    double off_two = 0.0;            // disks off the two diameters
    agreed_over_ranks([&] {
        // Packing::validate's checks, each disk named by its index in the file.
        const std::size_t n = part.size();
        for (int d = 0; d < 2; ++d)
            JAMVIB_VERIFY(std::isfinite(part.box.edges[d]) && part.box.edges[d] > 0.0,
                          path + ": /particles/all/box/edges: box edge " + std::to_string(d)
                              + " must be positive and finite, got " + format_number(part.box.edges[d]));
        if (part.mass.empty()) part.mass.assign(n, 1.0);
        if (part.fixed.empty()) part.fixed.assign(n, 0);
        if (part.rattler.empty()) part.rattler.assign(n, 0);
        detail::check_disk_values(part, path, first);
        detail::check_contact_indices(part.contacts, h.n, path);
        const double alpha = part.parameters.alpha;
        JAMVIB_VERIFY(std::isfinite(alpha) && alpha > 0.0,
                      path + ": /parameters alpha must be positive and finite, got " + format_number(alpha));
    });
    // Each kind of check agreed before the next, in read_packing's order, so that a file with
    // two faults is refused for the same one as when read whole.
    agreed_over_ranks([&] { detail::check_flag_values(path, part, first); });
    agreed_over_ranks([&] {
        detail::check_disk_diameters(path, part, first);
        for (double d : part.diameter) {
            covered.add(d * d);
            off_two += d == g.min_diameter || d == g.max_diameter ? 0.0 : 1.0;
        }
    });
    // Each rank's compensated part, added in rank order on every rank: φ to a few ulp.
    std::vector<double> parts(2 * ranks);
    const double mine[2] = {covered.sum, covered.compensation};
    if (mpi) MPI_Allgather(mine, 2, MPI_DOUBLE, parts.data(), 2, MPI_DOUBLE, MPI_COMM_WORLD);
    else std::copy(mine, mine + 2, parts.begin());
    detail::CompensatedSum whole;
    for (double x : parts) whole.add(x);
    if (mpi) MPI_Allreduce(MPI_IN_PLACE, &off_two, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    g.phi = whole.value() * std::numbers::pi / 4.0 / part.box.area();
    g.disks = double(h.n);
    g.two_values = off_two == 0.0;
    agreed_over_ranks([&] { detail::check_box_geometry(path, part.box, g); });
    agreed_over_ranks([&] {
        detail::check_disk_positions(path, part, first);
        detail::check_parameters(path, part.parameters, g, *file);
        file->close();
    });
    slab.box = part.box;
    slab.parameters = part.parameters;
    slab.total = h.n;
    slab.index.resize(part.size());
    for (std::size_t i = 0; i < part.size(); ++i) slab.index[i] = std::uint32_t(first + i);
    slab.position = std::move(part.position);
    slab.diameter = std::move(part.diameter);
    slab.mass = std::move(part.mass);
    slab.fixed = std::move(part.fixed);
    slab.rattler = std::move(part.rattler);
    slab.rattlers_given = h.has_rattler;
    slab.contacts = std::move(part.contacts);
    slab.contacts_given = h.has_contacts;
    return slab;
}

}  // namespace jamvib
