// The layout plan: its count of K's entries against the assembled matrix, the choice by
// budget, and the cluster-size prediction docs/design.md states.
#include <gtest/gtest.h>

#include <cmath>

#include "hessian/hessian_petsc.hpp"
#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"
#include "spectrum/plan.hpp"
#include "spectrum_fixtures.hpp"

using namespace jamvib;

namespace {
const auto* session_env = ::testing::AddGlobalTestEnvironment(new spectrum_test::SessionEnvironment);

SpectrumRequest lowest(std::size_t k) {
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = k;
    r.solver = SolverKind::shift_invert;
    r.distributed = false;  // the plan of this rank alone: the same on every MPI layout
    return r;
}

/// A jammed-like problem of N disks as the model sees it: 2 % rattlers, 2.15 contacts a disk
/// (z ≈ 4.3, as the N = 1e5 packing of `jamvib pack --delta-phi 1e-2`).
detail::ProblemSize jammed_size(double n, double modes, int ranks) {
    detail::ProblemSize z;
    z.disks = n;
    z.rows = 2 * 0.98 * n;
    z.pairs = 2.15 * n;
    z.nonzeros = 2 * z.rows + 8 * z.pairs;
    z.modes = modes;
    z.ranks = ranks;
    return z;
}

}  // namespace

// The plan counts K's entries from the pair list without assembling; the assembled matrix
// (MatGetInfo) is the independent count. Exact: both count 2×2 blocks of distinct pairs (the
// quenched packing's box is large enough that no two images of a pair share a block).
TEST(SpectrumPlan, CountsTheEntriesOfTheAssembledMatrix) {
    const Packing& p = spectrum_test::quenched(256, 5);
    const PairLaw law{1.0, Sides::single, 1.0};
    const auto H = detail::assemble_hessian(p, law, {}, PETSC_COMM_SELF);
    const SpectrumPlan plan = plan_spectrum(p, law, lowest(10));
    EXPECT_EQ(plan.rows, std::size_t(2 * H.layout.n_blocks));
    EXPECT_EQ(plan.nonzeros, double(H.nonzeros));
    EXPECT_EQ(plan.solver, SolverKind::shift_invert);
    ASSERT_EQ(plan.candidates.size(), 1u);  // one rank: one layout
    EXPECT_EQ(plan.chosen.route, "row-split");
}

// With two ranks the budget decides: both fit — replicated (faster); only distributed fits —
// distributed; neither — the smaller; an explicit layout is kept whatever the budget.
TEST(SpectrumPlan, ChoosesTheFastestLayoutThatFits) {
    const detail::ProblemSize z = jammed_size(1e5, 50, 2);
    const double rep = detail::predicted_peak(z, SolverKind::shift_invert, Layout::replicated);
    const double dist = detail::predicted_peak(z, SolverKind::shift_invert, Layout::distributed);
    ASSERT_GT(rep, 0);
    ASSERT_GT(dist, 0);
    const double big = 2 * std::max(rep, dist), small = 0.5 * std::min(rep, dist);
    EXPECT_EQ(detail::make_plan(z, SolverKind::shift_invert, Layout::automatic, big).chosen.layout, Layout::replicated);
    const SpectrumPlan none = detail::make_plan(z, SolverKind::shift_invert, Layout::automatic, small);
    EXPECT_FALSE(none.chosen.fits);
    EXPECT_EQ(none.chosen.peak_bytes_per_rank, std::min(rep, dist));
    EXPECT_NE(none.reason.find("no layout fits"), std::string::npos) << none.reason;
    const SpectrumPlan forced = detail::make_plan(z, SolverKind::shift_invert, Layout::distributed, big);
    EXPECT_EQ(forced.chosen.layout, Layout::distributed);
    EXPECT_EQ(forced.chosen.route, "distributed-block");
    // Block 0 asks for SLEPc's Krylov–Schur on the one factor: its own line of the model.
    detail::ProblemSize slepc = z;
    slepc.block = 0;
    EXPECT_EQ(detail::make_plan(slepc, SolverKind::shift_invert, Layout::distributed, big).chosen.route, "one-factor");
    // At 64 ranks the distributed share is far below the replicated copy: a budget between.
    const detail::ProblemSize wide = jammed_size(1e6, 100, 64);
    const double wide_rep = detail::predicted_peak(wide, SolverKind::shift_invert, Layout::replicated);
    const double wide_dist = detail::predicted_peak(wide, SolverKind::shift_invert, Layout::distributed);
    ASSERT_LT(wide_dist, wide_rep);
    const SpectrumPlan between =
        detail::make_plan(wide, SolverKind::shift_invert, Layout::automatic, 0.5 * (wide_rep + wide_dist));
    EXPECT_EQ(between.chosen.layout, Layout::distributed);
    EXPECT_TRUE(between.chosen.fits);
}

// docs/design.md's cluster case: N = 1e7, the lowest 100, 64 ranks on 8 nodes of 64 GiB (8 GiB
// a rank). Replicated needs K and a factor whole on every rank and does not fit; distributed
// does. The model's terms are each O(N) or O(N log N), so a regression in one of them (a
// replicated object in the distributed route) moves this by gigabytes.
TEST(SpectrumPlan, ClusterCaseTakesTheDistributedLayout) {
    const detail::ProblemSize z = jammed_size(1e7, 100, 64);
    const double budget = 8.0 * 1024 * 1024 * 1024;
    const SpectrumPlan plan = detail::make_plan(z, SolverKind::shift_invert, Layout::automatic, budget);
    ASSERT_EQ(plan.candidates.size(), 2u);
    EXPECT_FALSE(plan.candidates[0].fits) << plan.candidates[0].peak_bytes_per_rank;
    EXPECT_EQ(plan.chosen.layout, Layout::distributed);
    EXPECT_TRUE(plan.chosen.fits) << plan.chosen.peak_bytes_per_rank;
    RecordProperty("replicated_bytes_per_rank", std::to_string(plan.candidates[0].peak_bytes_per_rank));
    RecordProperty("distributed_bytes_per_rank", std::to_string(plan.candidates[1].peak_bytes_per_rank));
}

// The cluster case read in parts (PackingSlab: `jamvib modes` under mpirun): a rank holds its
// own strips and the two beside them, not the whole packing and pair list, in the distributed
// layout only. ⌊L / 2σ_max⌋ strips: L = √(1.38 N) for a bidisperse packing near φ = 0.84
// (370.98 at the N = 1e5 packing, 132 strips). The share is 1/64 + 2/1326 of the 100 B a disk
// and 12 B a pair, 1.2 GB less a rank, and the replicated layout is unchanged.
TEST(SpectrumPlan, ThePackingInPartsIsARanksShare) {
    detail::ProblemSize z = jammed_size(1e7, 100, 64);
    const double whole = detail::predicted_peak(z, SolverKind::shift_invert, Layout::distributed);
    const double replicated = detail::predicted_peak(z, SolverKind::shift_invert, Layout::replicated);
    z.in_parts = true;
    z.strips = std::floor(std::sqrt(1.38e7) / 2.8);
    EXPECT_EQ(z.strips, 1326.0);
    const double share = 1.0 / 64 + 2.0 / 1326;
    EXPECT_DOUBLE_EQ(detail::disk_share(z, Layout::distributed), share);
    EXPECT_DOUBLE_EQ(detail::disk_share(z, Layout::replicated), 1.0);
    const double parts = detail::predicted_peak(z, SolverKind::shift_invert, Layout::distributed);
    EXPECT_NEAR(whole - parts, (1 - share) * (100 * 1e7 + 12 * 2.15e7), 1.0);
    EXPECT_DOUBLE_EQ(detail::predicted_peak(z, SolverKind::shift_invert, Layout::replicated), replicated);
    RecordProperty("distributed_in_parts_bytes_per_rank", std::to_string(parts));
    // A tiny packing on many ranks: every rank holds it all, never more.
    z = jammed_size(1e3, 10, 64);
    z.in_parts = true;
    z.strips = 2;
    EXPECT_DOUBLE_EQ(detail::disk_share(z, Layout::distributed), 1.0);
}

// The same cluster case with the lowest 100 eigenvectors: gathered, K × 2N doubles are 16 GB
// a rank (32 GB with the model's gathering copy) and nothing fits; kept by disk intervals
// (VectorsLayout::distributed) the block route adds 1/64 of one copy, 0.25 GB, and fits again.
// On the replicated layout the row-split route keeps intervals too, but its whole factor still
// does not fit; on one rank intervals change nothing.
TEST(SpectrumPlan, EigenvectorsByDiskIntervalsFitTheClusterCase) {
    detail::ProblemSize z = jammed_size(1e7, 100, 64);
    z.vectors = true;
    const double budget = 8.0 * 1024 * 1024 * 1024, result = 8.0 * 100 * 2e7;
    const double plain =
        detail::predicted_peak(jammed_size(1e7, 100, 64), SolverKind::shift_invert, Layout::distributed);
    const SpectrumPlan gathered = detail::make_plan(z, SolverKind::shift_invert, Layout::automatic, budget);
    EXPECT_FALSE(gathered.chosen.fits) << gathered.chosen.peak_bytes_per_rank;
    EXPECT_DOUBLE_EQ(gathered.candidates[1].peak_bytes_per_rank, plain + 2 * result);
    z.vectors_distributed = true;
    const SpectrumPlan kept = detail::make_plan(z, SolverKind::shift_invert, Layout::automatic, budget);
    EXPECT_EQ(kept.chosen.layout, Layout::distributed);
    EXPECT_TRUE(kept.chosen.fits) << kept.chosen.peak_bytes_per_rank;
    EXPECT_DOUBLE_EQ(kept.chosen.peak_bytes_per_rank, plain + result / 64);
    EXPECT_FALSE(kept.candidates[0].fits);
    // SLEPc's route (block 0) gathers whatever is asked.
    z.block = 0;
    EXPECT_DOUBLE_EQ(detail::predicted_peak(z, SolverKind::shift_invert, Layout::distributed),
                     detail::predicted_peak(
                         [&] {
                             detail::ProblemSize g = z;
                             g.vectors_distributed = false;
                             return g;
                         }(),
                         SolverKind::shift_invert, Layout::distributed));
    detail::ProblemSize one = jammed_size(1e5, 50, 1);
    one.vectors = true;
    const double one_gathered = detail::predicted_peak(one, SolverKind::shift_invert, Layout::replicated);
    one.vectors_distributed = true;
    EXPECT_DOUBLE_EQ(detail::predicted_peak(one, SolverKind::shift_invert, Layout::replicated), one_gathered);
}

// Bad library input: a budget that is not a finite number of bytes >= 0 names the option.
TEST(SpectrumPlan, RefusesABadBudget) {
    const Packing& p = spectrum_test::quenched(64, 1);
    const PairLaw law{1.0, Sides::single, 1.0};
    for (double bad : {-1.0, std::nan(""), double(INFINITY)}) {
        SpectrumRequest r = lowest(5);
        r.tuning.memory_per_rank = bad;
        try {
            (void)plan_spectrum(p, law, r);
            ADD_FAILURE() << "accepted " << bad;
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::input);
            EXPECT_NE(std::string(e.what()).find("memory per rank"), std::string::npos) << e.what();
        }
        // Also where the layout is explicit and no plan is made.
        r.tuning.layout = Layout::replicated;
        EXPECT_THROW((void)slepc_spectrum(p, law, r, SolverKind::shift_invert), Error) << bad;
    }
}

TEST(SpectrumPlan, ParsesLayouts) {
    EXPECT_EQ(parse_layout("auto"), Layout::automatic);
    EXPECT_EQ(parse_layout("replicated"), Layout::replicated);
    EXPECT_EQ(parse_layout("distributed"), Layout::distributed);
    EXPECT_EQ(to_string(Layout::distributed), "distributed");
    EXPECT_THROW(parse_layout("Distributed"), Error);
}
