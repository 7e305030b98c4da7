// A packing held in slabs (PackingSlab), placed in space by place_slab, on 1 and 2 ranks:
// the dynamical matrix assembled from the placed disks against the one assembled from the
// whole packing on every rank (the independent route: make_dof_layout and the whole pair
// list), the rattlers found by distributed peeling against find_rattlers, the spectrum
// against the whole packing's, and files that lie about their neighbours refused on every
// rank with the whole reader's diagnosis.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <mpi.h>
#include <petscmat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "hessian/slab_placement.hpp"
#include "io/packing_file.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/packing_slab.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "support/packing_slabs.hpp"
#include "unit/spectrum/spectrum_fixtures.hpp"

using namespace jamvib;

namespace {

/// max |A − B| / max |B| over the entries (collective).
double relative_difference(Mat a, Mat b) {
    Mat d = nullptr;
    MatDuplicate(a, MAT_COPY_VALUES, &d);
    MatAXPY(d, -1.0, b, DIFFERENT_NONZERO_PATTERN);
    PetscReal diff = 0, scale = 0;
    MatNorm(d, NORM_INFINITY, &diff);
    MatNorm(b, NORM_INFINITY, &scale);
    MatDestroy(&d);
    return double(diff / scale);
}

detail::DistributedHessian from_slab(const PackingSlab& slab, const PairLaw& law) {
    return detail::assemble_placed(detail::place_slab(slab, "slab", PETSC_COMM_WORLD), law, {}, PETSC_COMM_WORLD);
}

/// Expects the same layout and (to rounding) the same K from \p slab as from \p whole. The
/// pair blocks are the same numbers; only the order in which a row's contributions are
/// added differs, so K agrees to a few ulp of its largest row sum: 1e-14.
void expect_same_matrix(const PackingSlab& slab, const Packing& whole, const PairLaw& law) {
    const detail::DistributedHessian a = from_slab(slab, law);
    const detail::DistributedHessian b = detail::assemble_hessian(whole, law, {}, PETSC_COMM_WORLD);
    ASSERT_EQ(a.layout.n, b.layout.n);
    EXPECT_EQ(a.layout.n_rattlers, b.layout.n_rattlers);
    EXPECT_EQ(a.layout.n_fixed, b.layout.n_fixed);
    ASSERT_EQ(a.layout.n_blocks, b.layout.n_blocks);
    EXPECT_EQ(a.layout.first_block, b.layout.first_block);
    EXPECT_EQ(a.layout.owned_disks, b.layout.owned_disks) << "the blocks are numbered as make_dof_layout does";
    EXPECT_TRUE(a.layout.disk_of_block.empty());
    EXPECT_EQ(a.layout.translations, b.layout.translations);
    EXPECT_EQ(a.nonzeros, b.nonzeros);
    EXPECT_LE(relative_difference(a.matrix.get(), b.matrix.get()), 1e-14);
}

const Packing& jammed_packing() {
    // Δφ = 1e-3: rattlers, some of them in chains that peel over several rounds.
    static const Packing p = spectrum_test::jammed(300, 1e-3, 7);
    return p;
}

/// The whole-packing message of an input error, or "" (collective: every rank throws or none).
std::string input_error_of(const PackingSlab& slab) {
    try {
        (void)detail::place_slab(slab, "slab", PETSC_COMM_WORLD);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input) << e.what();
        return e.what();
    }
    return "";
}

}  // namespace

TEST(SlabPlacement, AssemblesTheMatrixOfTheWholePacking) {
    const Packing& p = jammed_packing();
    std::size_t rattlers = 0;
    for (auto f : p.rattler) rattlers += f ? 1 : 0;
    ASSERT_GE(rattlers, 4u);
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        SCOPED_TRACE(to_string(sides));
        const PairLaw law{1.0, sides, 1.0};
        expect_same_matrix(testing_slabs::scrambled_slab(p, true, true), p, law);
    }
    // Hertz: the same positions, another law (its stiffness differs per pair).
    expect_same_matrix(testing_slabs::scrambled_slab(p, true, true), p, PairLaw{1.5, Sides::single, 1.0});
}

// Without flags or network in the slab: the network is the pairs at r < σ_ij and the rattlers
// are found by peeling over the ranks; both as find_contacts and find_rattlers on the whole.
TEST(SlabPlacement, FindsTheRattlersOfTheWholePacking) {
    const Packing& p = jammed_packing();
    ASSERT_EQ(find_rattlers(p, find_contacts(p)), p.rattler);
    expect_same_matrix(testing_slabs::scrambled_slab(p, false, false), p, PairLaw{1.0, Sides::single, 1.0});
    expect_same_matrix(testing_slabs::scrambled_slab(p, true, false), p, PairLaw{1.0, Sides::double_sided, 1.0});
}

// Fixed disks (no rows, no translations): a fixed partner still stiffens its neighbours.
TEST(SlabPlacement, FixedDisksStiffenTheirNeighbours) {
    Packing p = jammed_packing();
    for (std::size_t i = 0; i < p.size(); i += 7) p.fixed[i] = 1;
    p.rattler = find_rattlers(p, p.contacts);
    expect_same_matrix(testing_slabs::scrambled_slab(p, true, true), p, PairLaw{1.0, Sides::single, 1.0});
}

// A box too small for three strips: every rank holds every disk as its halo.
TEST(SlabPlacement, ASmallBoxIsOneStrip) {
    const Packing& p = spectrum_test::quenched(24, 3);
    expect_same_matrix(testing_slabs::scrambled_slab(p, true, true), p, PairLaw{1.0, Sides::single, 1.0});
}

// The lowest modes from the slab against those from the whole packing, both by the SLEPc
// routes at tolerance 1e-12: eigenvalues to 1e-9 relative (as the other MPI spectrum tests).
TEST(SlabPlacement, SpectrumOfTheWholePacking) {
    const Packing& p = jammed_packing();
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = 12;
    r.solver = SolverKind::shift_invert;
    r.tuning.layout = world_size() > 1 ? Layout::distributed : Layout::replicated;
    const Spectrum a = compute_spectrum(testing_slabs::scrambled_slab(p, true, true), law, r, "slab");
    const Spectrum b = compute_spectrum(p, law, r);
    ASSERT_EQ(a.size(), 12u);
    ASSERT_EQ(b.size(), 12u);
    EXPECT_EQ(a.n_rattlers, b.n_rattlers);
    for (std::size_t k = 0; k < 12; ++k)
        EXPECT_NEAR(a.eigenvalues[k], b.eigenvalues[k], 1e-9 * b.eigenvalues[k]) << "mode " << k + 1;
    if (world_size() > 1) EXPECT_EQ(a.layout, Layout::distributed);
}

// Lies about neighbours, each refused on every rank with the whole reader's diagnosis.
TEST(SlabPlacement, RefusesWhatTheGeometryContradicts) {
    const Packing& p = jammed_packing();
    std::size_t mobile = 0;
    while (p.rattler[mobile]) ++mobile;
    {  // a mobile disk flagged rattler
        Packing q = p;
        q.rattler[mobile] = 1;
        const std::string m = input_error_of(testing_slabs::scrambled_slab(q, true, true));
        EXPECT_NE(m.find("rattler of particle " + std::to_string(mobile) + " is 1"), std::string::npos) << m;
    }
    {  // a contact left out of a single-sided network
        Packing q = p;
        const Contact gone = q.contacts[q.contacts.size() / 2];
        q.contacts.erase(q.contacts.begin() + std::ptrdiff_t(q.contacts.size() / 2));
        const std::string m = input_error_of(testing_slabs::scrambled_slab(q, true, true));
        EXPECT_NE(m.find("misses the contact (" + std::to_string(gone[0]) + ", " + std::to_string(gone[1]) + ")"),
                  std::string::npos)
            << m;
    }
    {  // a pair listed that lies across the box
        Packing q = p;
        std::size_t far = 1;
        double dx = 0, dy = 0;
        for (; far < q.size(); ++far) {
            q.separation(0, far, dx, dy);
            if (std::hypot(dx, dy) > 5.0) break;
        }
        q.contacts.push_back({0, std::int64_t(far)});
        const std::string m = input_error_of(testing_slabs::scrambled_slab(q, true, true));
        EXPECT_NE(m.find("(0, " + std::to_string(far) + ")"), std::string::npos) << m;
        // The whole reader's message, distance included, whether or not a halo holds both.
        std::string whole;
        try {
            detail::check_contacts("slab", q, nullptr, {});
        } catch (const Error& e) {
            whole = e.what();
        }
        EXPECT_EQ(m, whole);
    }
    {  // two disks on top of each other
        Packing q = p;
        q.position[2] = q.position[0];
        q.position[3] = q.position[1];
        const std::string m = input_error_of(testing_slabs::scrambled_slab(q, false, false));
        EXPECT_NE(m.find("particles 0 and 1 coincide"), std::string::npos) << m;
    }
    {  // a slab split that holds a disk twice, or none
        PackingSlab s = testing_slabs::scrambled_slab(p, true, true);
        if (world_rank() == 0) s.index[1] = s.index[0];
        const std::string m = input_error_of(s);
        EXPECT_NE(m.find("disk 0 is in two ranks' parts"), std::string::npos) << m;
    }
}

// read_packing_slab against read_packing: each rank an even index range; the parts together
// are the file's packing, and the matrix from them is the whole one's.
TEST(SlabPlacement, ReadsAFileInEvenParts) {
    const Packing& p = jammed_packing();
    std::string path;
    if (world_rank() == 0) {
        path =
            (std::filesystem::temp_directory_path() / ("jamvib-slab-" + std::to_string(::getpid()) + ".h5")).string();
        write_packing(path, p);
    }
    int length = int(path.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
    path.resize(std::size_t(length));
    MPI_Bcast(path.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
    const PackingSlab s = read_packing_slab(path);
    const Packing whole = read_packing(path);
    ASSERT_EQ(s.total, p.size());
    std::size_t count = s.size();
    MPI_Allreduce(MPI_IN_PLACE, &count, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(count, p.size());
    for (std::size_t k = 0; k < s.size(); ++k) {
        const std::uint32_t i = s.index[k];
        EXPECT_EQ(s.position[2 * k], whole.position[2 * i]);
        EXPECT_EQ(s.diameter[k], whole.diameter[i]);
        EXPECT_EQ(s.rattler[k], whole.rattler[i]);
    }
    std::size_t pairs = s.contacts.size();
    MPI_Allreduce(MPI_IN_PLACE, &pairs, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
    EXPECT_EQ(pairs, whole.contacts.size());
    expect_same_matrix(s, whole, PairLaw{1.0, Sides::single, 1.0});
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() == 0) std::filesystem::remove(path);
}

// The reader's hostile corpus (tests/fuzz/corpus) read in parts and placed: what read_packing
// refuses is refused on every rank with its message up to which instance it names (the parts
// judge their pairs side by side; the lowest failing rank reports), and what it accepts is
// accepted.
TEST(SlabPlacement, RefusesTheHostileCorpusAsTheWholeReader) {
    auto shape = [](std::string m) {  // digits and number runs collapsed to #
        std::string out;
        for (std::size_t k = 0; k < m.size();) {
            if (std::isdigit(static_cast<unsigned char>(m[k]))) {
                while (k < m.size()
                       && (std::isdigit(static_cast<unsigned char>(m[k])) || m[k] == '.' || m[k] == 'e' || m[k] == '+'
                           || m[k] == '-'))
                    ++k;
                out += '#';
            } else {
                out += m[k++];
            }
        }
        return out;
    };
    std::size_t files = 0, refused = 0;
    for (const auto& entry : std::filesystem::directory_iterator(JAMVIB_FUZZ_CORPUS)) {
        const std::string path = entry.path().string();
        if (entry.path().extension() != ".h5" || !packing_file_splits(path)) continue;
        SCOPED_TRACE(path);
        ++files;
        std::string whole, parts;
        try {
            (void)read_packing(path);
        } catch (const Error& e) {
            ASSERT_EQ(e.kind(), ErrorKind::input) << e.what();
            whole = e.what();
        }
        try {
            (void)detail::place_slab(read_packing_slab(path), path, PETSC_COMM_WORLD);
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::input) << e.what();
            parts = e.what();
        }
        EXPECT_EQ(shape(parts), shape(whole));
        refused += whole.empty() ? 0 : 1;
    }
    EXPECT_GE(files, 25u);
    EXPECT_GE(refused, 20u);
}

// A sparse box of tiny disks: ⌊L / 2σ_max⌋ would be 5e8 strips, each with a count on every
// rank; the strips are capped at 4√N, and the matrix is still the whole packing's.
TEST(SlabPlacement, ASparseBoxHasFewStrips) {
    Packing p;
    p.box.edges = {1e6, 1e6};
    for (int i = 0; i < 4; ++i) {
        p.position.insert(p.position.end(), {1e5 * (i + 1), 2e5 * (i + 1)});
        p.diameter.push_back(1e-3);
    }
    p.validate("sparse");
    p.contacts = find_contacts(p);
    p.rattler = find_rattlers(p, p.contacts);
    const detail::PlacedDisks placed =
        detail::place_slab(testing_slabs::scrambled_slab(p, true, true), "sparse", PETSC_COMM_WORLD);
    EXPECT_LE(placed.strips, 8);
    EXPECT_EQ(detail::make_strips(p.box, 1e-3, 4).count, placed.strips);
    EXPECT_EQ(placed.layout.n_rattlers, 4u);  // no contacts: every disk a rattler
}

namespace {
/// Overwrites the whole of dataset \p name of \p path with \p values (native type \p type).
void overwrite(const std::string& path, const char* name, hid_t type, const void* values) {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
    ASSERT_GE(H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values), 0);
    H5Dclose(d);
    H5Fclose(f);
}
}  // namespace

// A file with two faults, a flag on the first rank's part and a NaN on the last rank's: the
// parts refuse it for the fault the whole reader names first (values before flags).
TEST(SlabPlacement, TwoFaultsAreRefusedInTheWholeReadersOrder) {
    Packing p = jammed_packing();
    std::string path;
    if (world_rank() == 0) {
        path =
            (std::filesystem::temp_directory_path() / ("jamvib-faults-" + std::to_string(::getpid()) + ".h5")).string();
        write_packing(path, p);
        std::vector<std::int8_t> rattler(p.rattler.begin(), p.rattler.end());
        rattler[0] = 7;
        overwrite(path, "/particles/all/rattler", H5T_NATIVE_INT8, rattler.data());
        p.position[2 * (p.size() - 1)] = std::numeric_limits<double>::quiet_NaN();
        overwrite(path, "/particles/all/position", H5T_NATIVE_DOUBLE, p.position.data());
    }
    int length = int(path.size());
    MPI_Bcast(&length, 1, MPI_INT, 0, MPI_COMM_WORLD);
    path.resize(std::size_t(length));
    MPI_Bcast(path.data(), length, MPI_CHAR, 0, MPI_COMM_WORLD);
    std::string whole, parts;
    try {
        (void)read_packing(path);
    } catch (const Error& e) {
        whole = e.what();
    }
    try {
        (void)read_packing_slab(path);
    } catch (const Error& e) {
        parts = e.what();
    }
    EXPECT_NE(whole.find("position of particle " + std::to_string(p.size() - 1) + " is NaN"), std::string::npos)
        << whole;
    EXPECT_EQ(parts, whole);
    MPI_Barrier(MPI_COMM_WORLD);
    if (world_rank() == 0) std::filesystem::remove(path);
}
