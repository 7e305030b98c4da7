#pragma once
/// \file scene.hpp
/// Scenes: a small declarative TOML file naming a system, the effects it has (law,
/// sidedness, fixed disks) and the observables wanted; the planner derives the least work
/// that produces them and reuses every intermediate result already computed.
///
/// Schema: data/README.md, "Scene files". Every value is validated when the file is read:
/// an unknown key, a wrong type or an out-of-range value is an input error whose message
/// starts with "FILE:LINE:COLUMN:" and names the key.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "jamvib/accuracy.hpp"
#include "jamvib/law.hpp"

namespace jamvib {

/// Which system a scene studies.
enum class SystemKind { generate, files, three_disk };

struct SceneSystem {
    SystemKind kind = SystemKind::generate;
    // generate
    std::size_t n = 32;
    std::vector<double> delta_phi{1e-4};
    std::size_t count = 1;         ///< packings per Δφ
    std::uint64_t first_seed = 1;  ///< seeds first_seed .. first_seed + count − 1
    /// With several laws: further seeds per Δφ that replace pairs whose contact networks
    /// differ, so the statistics use the first `count` identical pairs in seed order.
    std::size_t spare_seeds = 0;
    double diameter_ratio = 1.4;
    // files (absolute paths after loading; relative entries are relative to the scene file)
    std::vector<std::string> files;
    // three-disk
    std::array<double, 3> angles{108.0, 115.2, 136.8};
    double compression = 1e-4;
};

/// The pair laws: every (alpha, sides) combination is one law. Packings are made for
/// alpha[0] and re-minimized from its positions for the others at the same φ; ensemble
/// statistics use only the pairs whose contact networks stayed identical, unless
/// identical_networks is false.
struct SceneLaws {
    std::vector<double> alpha{1.0};
    std::vector<Sides> sides{Sides::single};
    /// `networks = "identical"` (the paper's rule, true) or `"all"` (false): every converged
    /// pair enters the statistics, and the result file records the fraction of contacts
    /// re-minimization changed. Large packings almost never keep every contact.
    bool identical_networks = true;
};

struct SceneDos {
    std::size_t bins = 40;
    bool scaled = true;  ///< also ω̄ = ω/(⟨ω⟩_α/⟨ω⟩_{α=1}) (paper Fig. 1 a)
    /// "exact": every mode of every packing; "kpm": the kernel polynomial method, "slq":
    /// stochastic Lanczos quadrature (kpm.hpp), no eigenpairs, for packings too large for a
    /// dense spectrum.
    std::string method = "exact";
    std::size_t moments = 256, probes = 16;  ///< kpm and slq only (KpmOptions' defaults)
};
struct SceneForceDistribution {
    std::size_t bins = 40;
    double max = 4.0;  ///< histogram of F/⟨F⟩ over [0, max]
};

/// One MD request: a list of energies (vibrate) or a log-spaced sweep.
struct SceneMd {
    std::string perturbation = "mode";  ///< "mode", "all" or "random"
    std::size_t mode = 12;
    std::vector<double> energies;  ///< E/N per mobile disk
    /// [vibrate] instead of energies: target time-averaged fractions of MS contacts
    /// missing, each solved per law by bisection (0 → E_c/10, E_c the energy of the
    /// first broken contact; f > 0 → the energy whose fraction is f ± missing_tolerance).
    std::vector<double> missing_contacts;
    std::vector<std::string> observe{"vacf", "contacts"};
    double periods = 64;  ///< observation window in t₁ = 2π/ω₁
    double segment_periods = 16;
    /// periods / segment_periods were written in the scene (they then win over [accuracy]).
    bool periods_given = false, segment_given = false;
    std::uint64_t seed = 1;
};

/// [validate]: at large N, the D(ω^v) of an equipartition kick against D(ω^d) from KPM or
/// SLQ of the same packing (linear_response.hpp, validate_dos), per packing and law.
struct SceneValidate {
    std::vector<double> energies{1e-14};  ///< E/N per mobile disk of the kicks
    std::size_t bins = 40;                ///< comparison bins over [0, ω_top]
    std::string method = "kpm";           ///< "kpm" or "slq"
    std::size_t moments = 256, probes = 16;
    std::uint64_t seed = 1;  ///< of the kick (the probes use KpmOptions' seed)
};

struct SceneForceMap {
    std::size_t grid = 201;
    double half_width = 0;  ///< σ; 0 = 3Δσ
};

struct ScenePeaks {
    double tolerance = 1.5;   ///< × combined half widths of the lines (LabelOptions)
    double max_shift = 0.05;  ///< relative shift of a fundamental line from its ω_l
    int max_harmonic = 4;
    int max_beat_order = 3;
    double min_prominence = 1.0;  ///< decades
};

struct SceneOutput {
    std::string figure = "auto";  ///< plot layout: fig1 .. fig6 or auto
    bool figures = true;
    std::vector<std::string> formats{"png", "pdf"};
};

/// [accuracy]: a preset, or a target from which the planner picks the cheapest preset.
struct SceneAccuracy {
    std::optional<Accuracy> preset;  ///< preset = "fast" | "default" | "paper"
    /// target: relative error of the scene's headline quantity (scene_headline); NaN: none.
    double target = std::numeric_limits<double>::quiet_NaN();
    /// Where it came from, for messages: "[accuracy]" or a command-line flag.
    std::string source = "[accuracy]";
};

/// A validated scene.
struct Scene {
    std::string path;       ///< the file it was read from
    std::string directory;  ///< its directory (relative paths resolve against it)
    std::string name, description;
    bool full = false;  ///< the [full] overrides were applied
    SceneSystem system;
    SceneLaws laws;
    bool modes_requested = false;  ///< [modes]: write the spectra
    std::optional<SceneDos> dos;
    std::optional<SceneForceDistribution> force_distribution;
    bool gamma = false;
    std::optional<SceneMd> vibrate, sweep;
    std::optional<SceneValidate> validate;
    std::optional<SceneForceMap> force_map;
    std::optional<ScenePeaks> peaks;
    SceneOutput output;
    std::optional<SceneAccuracy> accuracy;

    /// All (alpha, sides) pairs, alpha-major.
    [[nodiscard]] std::vector<PairLaw> law_list() const;
};

/// Reads and validates a scene; with \p full the [full] table's values replace the
/// defaults first (the paper's statistics). The [full] table is validated either way.
Scene read_scene(const std::string& path, bool full = false);
/// Parses scene text (\p source names it in messages; relative files resolve against
/// \p directory).
Scene parse_scene(const std::string& text, const std::string& source, const std::string& directory, bool full = false);

/// One unit of work of a plan.
struct Stage {
    enum class Kind {
        packing,
        reminimize,
        three_disk,
        modes,
        energy_search,
        md,
        force_map,
        dos_validation,
        assemble,
        figures
    };
    Kind kind = Kind::packing;
    std::string label;                ///< e.g. "packing n=32 dphi=1e-4 seed=1 alpha=1"
    std::string reason;               ///< why it runs ("needed by dos, sweep")
    std::string key;                  ///< content hash of everything its result depends on (16 hex)
    std::string cache_path;           ///< where its result lives
    std::vector<std::size_t> inputs;  ///< indices of the stages it reads
    bool cached = false;              ///< its result already exists with this key
    double predicted_seconds = 0;     ///< the cost model's wall time of this stage
    // what the stage does (fields used by its kind)
    std::size_t packing_index = 0;  ///< index into the packing list of the plan
    PairLaw law;
    double delta_phi = 0, energy = 0;
    std::uint64_t seed = 0;
    std::string source_file;  ///< files: the packing file read
    bool vectors = false;     ///< modes: eigenvectors needed (MD)
    bool is_sweep = false;    ///< md, energy_search: part of the sweep (else vibrate)
    /// md: index into the search's energies when the energy comes from an energy_search
    /// stage (its last input); energy is then NaN until that stage has run. -1: given.
    int search_target = -1;
    bool covariance = false, vacf = false, contacts = false;  ///< md: observers
};
std::string to_string(Stage::Kind kind);

/// The quantity a scene's figure is about, whose relative error [accuracy] target bounds:
/// E_c for a sweep, D(ω^v) for vibrate, the frequencies for dos / modes / gamma, force
/// balance for force distributions and maps (three-disk model), else the pressure.
AccuracyOutput scene_headline(const Scene& scene);

/// The accuracy a plan runs at and why.
struct PlanAccuracy {
    Accuracy level = Accuracy::standard;
    std::string reason;  ///< "[accuracy] target = 0.001 on critical_energy", "library defaults", ...
    AccuracyOutput headline = AccuracyOutput::pressure;
    /// Of the headline at this level; with generated packings at least twice the level's Δφ
    /// tolerance (every headline scales with Δφ at most as Δφ²).
    double expected_error = 0;
    double target = std::numeric_limits<double>::quiet_NaN();
};

/// The stages of a scene, in an order that runs every input before its users.
struct Plan {
    std::vector<Stage> stages;
    std::string output_dir, cache_dir, result_path;
    PlanAccuracy accuracy;
    /// Predicted wall seconds of the stages still to run (a cost model of each stage kind at
    /// the plan's settings, calibrated on the quick scenes; CPU seconds of one idle core).
    double predicted_seconds = 0;
    [[nodiscard]] std::size_t count(Stage::Kind kind) const;
    [[nodiscard]] std::size_t cached_count() const;
};

/// Derives the stages for \p scene with results under \p output_dir (cache in
/// output_dir/cache) and marks those already cached. Pure: computes no physics.
Plan make_plan(const Scene& scene, const std::string& output_dir);

struct RunOptions {
    /// Directory holding the figure scripts (apps/plot); empty: figures are skipped.
    std::string plot_dir;
    /// Interpreter that runs plot_dir/jamvib_plot.py (needs numpy, h5py, matplotlib).
    std::string python = "python3";
    /// Called with (stage index, stage count, label) before each stage that runs.
    std::function<void(std::size_t, std::size_t, const std::string&)> progress;
    /// Called once on every rank together, after the stages that compute and before the
    /// first stage that writes the result file or the figures (not at all when both are
    /// cached). What it throws ends the run before either is written (the cache files of
    /// the stages that ran stay: they are valid for a rerun).
    std::function<void()> before_results;
};

struct RunReport {
    std::size_t stages_run = 0, stages_cached = 0;
    /// Generated packings of an ensemble whose jamming protocol did not converge in this run
    /// (each replaced by a spare seed; the result file counts them all per delta_phi).
    std::size_t seeds_failed = 0;
    double seconds = 0;
    std::vector<std::string> outputs;  ///< result file and figures
};

/// Runs every stage that is not cached, in order, and rewrites nothing that is.
RunReport run_plan(const Scene& scene, Plan& plan, const RunOptions& options = {});

/// 64-bit FNV-1a of \p text as 16 hex digits (the cache key function).
std::string content_hash(const std::string& text);

}  // namespace jamvib
