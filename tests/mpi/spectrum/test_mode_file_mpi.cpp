// Eigenvectors kept by disk intervals (VectorsLayout::distributed) and the collective mode-file
// writer (write_modes_collective) on 1 and 2 ranks, against the gathered route's vectors
// written by the serial writer, on a jammed packing with rattlers where the ranks' intervals
// meet.
#include <gtest/gtest.h>
#include <mpi.h>
#include <stdlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <numeric>
#include <string>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "unit/spectrum/spectrum_fixtures.hpp"

using namespace jamvib;

namespace {

/// \p p with its disks reordered so that rattlers lie at both ends of the disk order and in the
/// middle, where the two ranks' intervals meet: one rattler first, the others in two groups
/// after ⌊M/2⌋ and ⌈M/2⌉ of the M mobile disks, one last (their entries must stay 0 on
/// either side of the cut). The geometry is unchanged, so the network (and the set of
/// rattlers) is the same up to the renumbering.
Packing rattlers_at_the_cut(const Packing& p) {
    const std::size_t n = p.size();
    std::vector<std::size_t> mobile, rattlers;
    for (std::size_t i = 0; i < n; ++i) (p.rattler[i] ? rattlers : mobile).push_back(i);
    const std::size_t m = mobile.size(), r = rattlers.size();
    std::vector<std::size_t> order;  // new disk i is old disk order[i]
    std::size_t next_rattler = 0;
    auto put_rattlers = [&](std::size_t count) {
        for (std::size_t k = 0; k < count && next_rattler < r; ++k) order.push_back(rattlers[next_rattler++]);
    };
    put_rattlers(1);
    const std::size_t middle = (r - 2) / 2;
    for (std::size_t k = 0; k < m; ++k) {
        if (k == m / 2) put_rattlers(middle);
        if (k == (m + 1) / 2) put_rattlers(r - 1 - next_rattler);
        order.push_back(mobile[k]);
    }
    put_rattlers(r - next_rattler);
    Packing q = p;
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t o = order[i];
        q.position[2 * i] = p.position[2 * o];
        q.position[2 * i + 1] = p.position[2 * o + 1];
        q.diameter[i] = p.diameter[o];
        if (!p.mass.empty()) q.mass[i] = p.mass[o];
        if (!p.species.empty()) q.species[i] = p.species[o];
        if (!p.fixed.empty()) q.fixed[i] = p.fixed[o];
    }
    q.position_low.clear();
    refresh_network(q);
    return q;
}

const Packing& packing() {
    // Δφ = 1e-3: a jammed packing with rattlers; identical on every rank (deterministic).
    static const Packing p = rattlers_at_the_cut(spectrum_test::jammed(300, 1e-3, 7));
    return p;
}

/// A directory every rank sees by the same name (made by rank 0), removed at the end.
struct SharedDirectory {
    std::string path;
    SharedDirectory() {
        std::vector<char> name(4096, '\0');
        if (world_rank() == 0) {
            std::string pattern = (std::filesystem::temp_directory_path() / "jamvib-modes-mpi-XXXXXX").string();
            const char* made = mkdtemp(pattern.data());
            if (made) std::copy(pattern.begin(), pattern.end(), name.begin());
        }
        MPI_Bcast(name.data(), int(name.size()), MPI_CHAR, 0, MPI_COMM_WORLD);
        path = name.data();
    }
    ~SharedDirectory() {
        barrier();
        std::error_code ec;
        if (world_rank() == 0) std::filesystem::remove_all(path, ec);
    }
    /// The files in the directory (temporaries included).
    [[nodiscard]] std::vector<std::string> entries() const {
        std::vector<std::string> out;
        for (const auto& e : std::filesystem::directory_iterator(path)) out.push_back(e.path().filename().string());
        std::sort(out.begin(), out.end());
        return out;
    }
};

SpectrumRequest lowest(std::size_t count, Layout layout, VectorsLayout vectors) {
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = count;
    r.vectors = true;
    r.vectors_layout = vectors;
    r.tuning.layout = layout;
    return r;
}

const ModeFileMetadata meta{"p.h5", 1.0, Sides::single, true, true};

/// The distributed vectors of \p s gathered over the ranks into [K][2N] (MPI_Allgatherv of
/// the intervals: a route independent of the writer's hyperslabs).
std::vector<double> gather_intervals(const Spectrum& s) {
    const int P = world_size();
    const int mine = int(s.vector_length()), first = int(2 * s.vectors_first_disk);
    std::vector<int> counts(static_cast<std::size_t>(P)), displs(static_cast<std::size_t>(P));
    MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    MPI_Allgather(&first, 1, MPI_INT, displs.data(), 1, MPI_INT, MPI_COMM_WORLD);
    std::vector<double> all(s.size() * 2 * s.n);
    for (std::size_t k = 0; k < s.size(); ++k)
        MPI_Allgatherv(s.vector(k), mine, MPI_DOUBLE, all.data() + k * 2 * s.n, counts.data(), displs.data(),
                       MPI_DOUBLE, MPI_COMM_WORLD);
    return all;
}

}  // namespace

// The intervals: on 2 ranks each rank keeps one contiguous interval of disks, the intervals
// tile [0, N) in rank order and split it evenly (rattlers included, as read_packing_slab
// splits the file), whatever the rows of K each rank holds. On 1 rank the vectors stay
// gathered. Both layouts: row-split (replicated) and the distributed block route.
TEST(MpiModeFile, VectorsByDiskIntervalsTileThePacking) {
    const Packing& p = packing();
    const PairLaw law{1.0, Sides::single, 1.0};
    const std::size_t n = p.size();
    std::size_t rattlers = 0;
    for (auto f : p.rattler) rattlers += f ? 1 : 0;
    ASSERT_GE(rattlers, 4u) << "the packing needs rattlers (whose entries are 0)";
    for (Layout layout : {Layout::replicated, Layout::distributed}) {
        const Spectrum s =
            slepc_spectrum(p, law, lowest(20, layout, VectorsLayout::distributed), SolverKind::shift_invert);
        ASSERT_EQ(s.size(), 20u);
        if (world_size() == 1) {
            EXPECT_EQ(s.vectors_layout, VectorsLayout::gathered);
            EXPECT_EQ(s.eigenvectors.size(), 20 * 2 * n);
            continue;
        }
        ASSERT_EQ(s.vectors_layout, VectorsLayout::distributed) << to_string(layout);
        EXPECT_EQ(s.eigenvectors.size(), 20 * s.vector_length());
        const std::uint64_t mine[2] = {s.vectors_first_disk, s.vectors_end_disk};
        std::vector<std::uint64_t> all(2 * std::size_t(world_size()));
        MPI_Allgather(mine, 2, MPI_UINT64_T, all.data(), 2, MPI_UINT64_T, MPI_COMM_WORLD);
        EXPECT_EQ(all.front(), 0u);
        EXPECT_EQ(all.back(), n);
        const auto P = std::size_t(world_size());
        for (std::size_t q = 0; q < P; ++q) {
            if (q > 0) EXPECT_EQ(all[2 * q], all[2 * q - 1]);
            const std::size_t size = all[2 * q + 1] - all[2 * q];
            EXPECT_TRUE(size == n / P || size == n / P + 1) << "rank " << q << " holds " << size << " of " << n;
        }
        // This rank's rattler entries are 0.
        for (std::size_t k = 0; k < s.size(); ++k)
            for (std::size_t d = s.vectors_first_disk; d < s.vectors_end_disk; ++d)
                if (p.rattler[d]) {
                    EXPECT_EQ(s.vector(k)[2 * (d - s.vectors_first_disk)], 0.0);
                    EXPECT_EQ(s.vector(k)[2 * (d - s.vectors_first_disk) + 1], 0.0);
                }
    }
}

// The parallel-written file against the serially written one of the gathered route (the same
// request with VectorsLayout::gathered, written by write_modes on rank 0), both read back by
// read_modes on every rank. Two solves: eigenvalues to 1e-9 k_max (Krylov–Schur at tolerance
// 1e-12, as the MPI spectrum tests); eigenvectors up to sign per mode within the Davis–Kahan
// bound sin θ ≤ ‖r‖/δ of each solve's residual r and the mode's gap δ to the others (from the
// dense spectrum), twice for the two solves, plus 1e-12 for rounding of unit vectors. And the
// parallel file holds exactly (tolerance 0: the writer moves doubles, it computes nothing) the
// distributed Spectrum's entries, gathered here by MPI_Allgatherv.
TEST(MpiModeFile, ParallelFileMatchesTheSerialFileOfTheGatheredRoute) {
    const Packing& p = packing();
    const PairLaw law{1.0, Sides::single, 1.0};
    const std::size_t count = 20;
    const Spectrum d = dense_spectrum(p, law, {});
    const SharedDirectory dir;
    for (Layout layout : {Layout::replicated, Layout::distributed}) {
        const std::string serial = dir.path + "/serial " + to_string(layout) + ".h5";
        const std::string parallel = dir.path + "/parallel \"" + to_string(layout) + "\".h5";
        const Spectrum g =
            slepc_spectrum(p, law, lowest(count, layout, VectorsLayout::gathered), SolverKind::shift_invert);
        const Spectrum s =
            slepc_spectrum(p, law, lowest(count, layout, VectorsLayout::distributed), SolverKind::shift_invert);
        ASSERT_EQ(g.vectors_layout, VectorsLayout::gathered);
        if (world_rank() == 0) write_modes(serial, g, meta);
        barrier();
        write_modes_collective(parallel, s, meta);
        const Spectrum a = read_modes(serial), b = read_modes(parallel);
        ASSERT_EQ(a.size(), count);
        ASSERT_EQ(b.size(), count);
        ASSERT_EQ(b.eigenvectors.size(), count * 2 * p.size());
        EXPECT_EQ(b.n, p.size());
        EXPECT_EQ(b.n_rattlers, a.n_rattlers);
        EXPECT_EQ(b.n_dof, a.n_dof);
        EXPECT_EQ(b.solver, a.solver);
        EXPECT_EQ(b.certified, a.certified);
        for (std::size_t k = 0; k < count; ++k) {
            EXPECT_NEAR(b.eigenvalues[k], a.eigenvalues[k], 1e-9 * d.k_max) << k;
            EXPECT_EQ(b.eigenvalues[k], s.eigenvalues[k]);
            EXPECT_EQ(b.residuals[k], s.residuals[k]);
            EXPECT_EQ(b.participation[k], s.participation[k]);
            const double gap = std::min(k > 0 ? d.eigenvalues[k] - d.eigenvalues[k - 1] : 1e300,
                                        d.eigenvalues[k + 1] - d.eigenvalues[k]);
            const double bound = 2 * (a.residuals[k] + b.residuals[k]) / gap + 1e-12;
            double dot = 0;
            for (std::size_t q = 0; q < 2 * p.size(); ++q) dot += a.vector(k)[q] * b.vector(k)[q];
            const double sign = dot < 0 ? -1.0 : 1.0;
            double worst = 0;
            for (std::size_t q = 0; q < 2 * p.size(); ++q)
                worst = std::max(worst, std::abs(a.vector(k)[q] - sign * b.vector(k)[q]));
            EXPECT_LE(worst, bound) << "mode " << k << ", layout " << to_string(layout);
            for (std::size_t i = 0; i < p.size(); ++i)
                if (p.rattler[i]) {
                    EXPECT_EQ(b.vector(k)[2 * i], 0.0);
                    EXPECT_EQ(b.vector(k)[2 * i + 1], 0.0);
                }
        }
        const std::vector<double> whole =
            s.vectors_layout == VectorsLayout::distributed ? gather_intervals(s) : s.eigenvectors;
        EXPECT_EQ(b.eigenvectors, whole);
    }
    EXPECT_EQ(dir.entries().size(), 4u);  // the four files, no temporary left
}

// A route that cannot keep intervals (SLEPc's Krylov–Schur, block 0) gathers and says so;
// the collective writer writes a gathered spectrum too (each rank an equal share of the
// disks from its whole copy): the file holds exactly its vectors.
TEST(MpiModeFile, GatheredSpectrumWrittenCollectively) {
    const Packing& p = packing();
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r = lowest(12, Layout::distributed, VectorsLayout::distributed);
    r.tuning.block = 0;
    const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    EXPECT_EQ(s.vectors_layout, VectorsLayout::gathered);
    ASSERT_EQ(s.eigenvectors.size(), 12 * 2 * p.size());
    const SharedDirectory dir;
    const std::string path = dir.path + "/gathered.h5";
    write_modes_collective(path, s, meta);
    const Spectrum b = read_modes(path);
    EXPECT_EQ(b.eigenvalues, s.eigenvalues);
    EXPECT_EQ(b.eigenvectors, s.eigenvectors);
    EXPECT_EQ(dir.entries(), std::vector<std::string>{"gathered.h5"});
}

// A failure on one rank (here the last rank's spectrum has a vector entry missing, or
// intervals that do not tile [0, N)) is an input error on every rank, named by the file and
// rank, and leaves neither the file nor a temporary; no rank waits for another.
TEST(MpiModeFile, AFailureOnOneRankLeavesNoFile) {
    const Packing& p = packing();
    const PairLaw law{1.0, Sides::single, 1.0};
    const Spectrum s =
        slepc_spectrum(p, law, lowest(8, Layout::distributed, VectorsLayout::distributed), SolverKind::shift_invert);
    const SharedDirectory dir;
    const std::string path = dir.path + "/broken.h5";
    Spectrum short_vector = s;
    if (world_rank() == world_size() - 1) short_vector.eigenvectors.pop_back();
    try {
        write_modes_collective(path, short_vector, meta);
        ADD_FAILURE() << "a short vector was written";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        const std::string what = e.what();
        EXPECT_NE(what.find("broken.h5"), std::string::npos) << what;
        EXPECT_NE(what.find("rank " + std::to_string(world_size() - 1)), std::string::npos) << what;
    }
    if (world_size() > 1) {
        Spectrum gap = s;
        if (world_rank() == 1) {
            gap.vectors_first_disk += 1;
            gap.eigenvectors.resize(gap.size() * gap.vector_length());
        }
        try {
            write_modes_collective(path, gap, meta);
            ADD_FAILURE() << "intervals with a gap were written";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::input);
            EXPECT_NE(std::string(e.what()).find("tile"), std::string::npos) << e.what();
        }
    }
    EXPECT_TRUE(dir.entries().empty()) << dir.entries().front();
}
