// The planner: which stages a scene needs, why, and which are cached.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include "io/h5file.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/scene.hpp"
#include "jamvib/version.hpp"
#include "scene/scene_internal.hpp"

namespace jamvib {

std::string content_hash(const std::string& text) {
    std::uint64_t h = 1469598103934665603ULL;
    for (unsigned char c : text) {
        h ^= c;
        h *= 1099511628211ULL;
    }
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

std::string to_string(Stage::Kind kind) {
    switch (kind) {
        case Stage::Kind::packing:
            return "packing";
        case Stage::Kind::reminimize:
            return "reminimize";
        case Stage::Kind::three_disk:
            return "three-disk";
        case Stage::Kind::modes:
            return "modes";
        case Stage::Kind::energy_search:
            return "energy-search";
        case Stage::Kind::md:
            return "md";
        case Stage::Kind::force_map:
            return "force-map";
        case Stage::Kind::dos_validation:
            return "dos-validation";
        case Stage::Kind::assemble:
            return "assemble";
        case Stage::Kind::figures:
            return "figures";
    }
    return "?";
}

std::size_t Plan::count(Stage::Kind kind) const {
    std::size_t c = 0;
    for (const auto& s : stages) c += s.kind == kind;
    return c;
}
std::size_t Plan::cached_count() const {
    std::size_t c = 0;
    for (const auto& s : stages) c += s.cached;
    return c;
}

namespace scene_detail {

std::string num(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}
std::string short_num(double v) {
    char b[40];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}
std::string law_tag(const PairLaw& law) { return "alpha" + short_num(law.alpha) + "_" + to_string(law.sides); }

std::string packing_hash(const std::string& path) {
    // What the stages compute from: the packing's arrays and the law it is balanced for, not
    // the file's bytes (which also hold HDF5 timestamps and layout details that change when
    // an identical packing is written again).
    const Packing p = read_packing(path);
    std::string bytes;
    auto add = [&bytes](const auto& v) {
        bytes += std::to_string(v.size()) + ":";
        bytes.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
    };
    add(p.box.edges);
    bytes += p.box.periodic ? "p" : "o";
    add(p.position);
    add(p.position_low);
    add(p.diameter);
    add(p.mass);
    add(p.species);
    add(p.fixed);
    add(p.rattler);
    add(p.contacts);
    bytes += "|" + num(p.parameters.alpha) + "|" + to_string(p.parameters.sides) + "|" + num(p.parameters.phi_j) + "|"
             + num(p.parameters.delta_phi) + "|" + std::to_string(p.parameters.seed) + "|"
             + num(p.parameters.diameter_ratio);
    return content_hash(bytes);
}

bool stored_key_matches(const std::string& path, const std::string& key) {
    if (!std::filesystem::exists(path)) return false;
    try {
        const h5::File f = h5::File::open_read(path);
        return f.has_attribute("/", "jamvib_key") && f.read_attribute_string("/", "jamvib_key") == key;
    } catch (const Error&) {
        return false;
    }
}

std::string figures_stamp(const Plan& plan, const Scene& scene) {
    return (std::filesystem::path(plan.output_dir) / ("." + scene.name + "-figures.key")).string();
}

std::vector<std::string> figure_files(const Plan& plan, const Scene& scene) {
    std::vector<std::string> out;
    for (const auto& f : scene.output.formats)
        out.push_back((std::filesystem::path(plan.output_dir) / (scene.name + "." + f)).string());
    return out;
}

std::vector<double> searched_energies(const std::string& path, const std::string& key, std::size_t count) {
    std::vector<double> out(count, std::numeric_limits<double>::quiet_NaN());
    if (!stored_key_matches(path, key)) return out;
    const h5::File f = h5::File::open_read(path);
    const std::vector<double> e = f.read_double("/energy_per_particle");
    for (std::size_t k = 0; k < count && k < e.size(); ++k) out[k] = e[k];
    return out;
}

}  // namespace scene_detail

using namespace scene_detail;

namespace {

// Every stage is at least a minimization or an eigensolve, so a plan beyond this is not work
// anyone means to run (the paper's statistics need about 1e4); refusing it before listing
// keeps the planner's memory and time bounded (a stage takes about 0.6 kB and 13 us to list).
constexpr double kMaxStages = 1e5;

void check_plan_size(const Scene& scene) {
    const double entries =
        scene.system.kind == SystemKind::three_disk ? 1.0
        : scene.system.kind == SystemKind::generate
            ? double(scene.system.delta_phi.size()) * (double(scene.system.count) + double(scene.system.spare_seeds))
            : double(scene.system.files.size());
    const double laws = double(scene.laws.alpha.size()) * double(scene.laws.sides.size());
    double energies = 0, searches = 0;
    for (const auto* m : {&scene.vibrate, &scene.sweep})
        if (*m) {
            energies += double((*m)->energies.size() + (*m)->missing_contacts.size());
            searches += (*m)->missing_contacts.empty() ? 0.0 : 1.0;
        }
    // At most: packings and re-minimizations, modes (counted even when none are needed),
    // energy searches and MD runs, force maps, result and figures.
    const double validations = scene.validate ? 1.0 : 0.0;
    const double stages =
        entries * (double(scene.laws.alpha.size()) + laws * (1.0 + searches + energies + validations)) + laws + 2.0;
    if (stages > kMaxStages)
        input_error(scene.path + ": the scene needs " + short_num(stages) + " stages (" + short_num(entries)
                    + " packings x " + short_num(laws) + " laws x " + short_num(energies) + " MD energies), more than "
                    + short_num(kMaxStages) + "; reduce [system] count or delta_phi, [law], or the energies");
}

// The expected error of the scene's headline at \p level. Generated packings add the Δφ
// tolerance's share: every headline scales with Δφ at most as Δφ² (E_c/N ∝ Δφ², P ∝ Δφ^α with
// α ≤ 1.5, ω* ∝ Δφ^½), so a relative Δφ error tol moves it by at most 2·tol.
double scene_expected_error(const Scene& scene, AccuracyOutput headline, Accuracy level) {
    const AccuracySettings& acc = accuracy_settings(level);
    const double own = acc.expected_error(headline);
    return scene.system.kind == SystemKind::generate ? std::max(own, 2 * acc.delta_phi_tolerance) : own;
}

PlanAccuracy choose_accuracy(const Scene& scene) {
    PlanAccuracy a;
    a.headline = scene_headline(scene);
    if (!scene.accuracy) {
        a.reason = "no [accuracy] table: the library defaults";
    } else if (scene.accuracy->preset) {
        a.level = *scene.accuracy->preset;
        a.reason = scene.accuracy->source == "[accuracy]" ? "[accuracy] preset = \"" + to_string(a.level) + "\""
                                                          : scene.accuracy->source + " " + to_string(a.level);
    } else {
        a.target = scene.accuracy->target;
        const std::string where = scene.path + ": [accuracy] target";
        JAMVIB_VERIFY(std::isfinite(a.target) && a.target > 0,
                      where + ": expected a relative error > 0, got " + format_number(a.target));
        bool found = false;
        for (Accuracy level : {Accuracy::fast, Accuracy::standard, Accuracy::paper})
            if (!found && scene_expected_error(scene, a.headline, level) <= a.target) a.level = level, found = true;
        if (!found)
            input_error(where + ": " + format_number(a.target) + " is below what the paper accuracy reaches ("
                        + to_string(a.headline) + " "
                        + format_number(scene_expected_error(scene, a.headline, Accuracy::paper)) + ")");
        a.reason = "[accuracy] target = " + short_num(a.target) + " on " + to_string(a.headline)
                   + ": the cheapest preset whose expected error is within it";
    }
    a.expected_error = scene_expected_error(scene, a.headline, a.level);
    if (scene.system.kind == SystemKind::generate)
        a.reason += " (generated packings: at least twice the delta_phi tolerance)";
    return a;
}

// The cost model of one stage (wall seconds on one core), from the stage kind, N and the
// plan's settings. Calibrated on the quick scenes and the pack / md benchmarks
// (docs/benchmarks.md): a jamming protocol ~5e-5 N^1.5 s, a dense spectrum ~5e-10 (2N)^3 s,
// MD ~(1e-8 + 2.5e-7/N) s per particle-step, steps = (1 + periods) (omega_max/omega_1) /
// dt_fraction with omega_max/omega_1 ~ 6.5 sqrt(N) for these packings. CPU seconds of one
// idle core: a loaded machine's wall time is longer.
struct CostModel {
    const Scene& scene;
    const AccuracySettings& acc;
    std::vector<std::size_t> n_of_entry;  ///< disks of each system entry

    [[nodiscard]] double md_run(std::size_t n, const SceneMd& req) const {
        const double periods = req.periods_given ? req.periods : acc.periods;
        const double steps = (1 + periods) * 6.5 * std::sqrt(double(n)) / acc.dt_fraction;
        return 5e-3 + steps * double(n) * (1e-8 + 2.5e-7 / double(n));
    }
    [[nodiscard]] static double bisection_runs(double ratio, double tol) {
        return std::ceil(std::log2(std::max(2.0, std::log(ratio) / std::log1p(tol))));
    }
    [[nodiscard]] double seconds(const Stage& s) const {
        const double n = double(n_of_entry.empty() ? 3 : n_of_entry[std::min(s.packing_index, n_of_entry.size() - 1)]);
        switch (s.kind) {
            case Stage::Kind::packing:
                return (s.source_file.empty() ? 5e-5 * std::pow(n, 1.5) : 1e-5 * std::pow(n, 1.5))
                       * (acc.extended_precision ? 1.15 : 1.0);
            case Stage::Kind::reminimize:
                return 1e-5 * std::pow(n, 1.5) * (acc.extended_precision ? 1.15 : 1.0);
            case Stage::Kind::three_disk:
                return 0.01;
            case Stage::Kind::modes:
                if (scene.dos && scene.dos->method != "exact")
                    return 2e-8 * double(scene.dos->moments) * double(scene.dos->probes) * n * 6;
                return 1e-3 + 5e-10 * std::pow(2 * n, 3);
            case Stage::Kind::md:
                return md_run(std::size_t(n), s.is_sweep ? *scene.sweep : *scene.vibrate);
            case Stage::Kind::energy_search: {
                const SceneMd& req = s.is_sweep ? *scene.sweep : *scene.vibrate;
                double runs = 0;
                if (s.is_sweep) {
                    const auto& e = req.energies;
                    const double ratio = e.size() > 1 ? e[1] / e[0] : 10.0;
                    runs = 2 * bisection_runs(ratio, acc.bisection_tolerance);  // E_c and E_1
                } else {
                    runs = bisection_runs(1e12, acc.bisection_tolerance)
                           + double(req.missing_contacts.size()) * bisection_runs(100, acc.bisection_tolerance);
                }
                return runs * md_run(std::size_t(n), req);
            }
            case Stage::Kind::force_map:
                return 1e-6 * std::pow(double(scene.force_map->grid), 2);
            case Stage::Kind::assemble:
                return 0.05;
            case Stage::Kind::figures:
                return 3.0;
            case Stage::Kind::dos_validation: {
                // The stochastic DOS (moments/2 products per probe) and, per energy, one kick run
                // of at most 2 × 9π/Δω (a segment resolving a quarter bin, and its lead-in):
                // 9 bins / dt_fraction steps.
                const SceneValidate& v = *scene.validate;
                const double dos = 2e-8 * double(v.moments) * double(v.probes) * n * 6;
                const double steps = 9.0 * double(v.bins) / acc.dt_fraction;
                return dos + double(v.energies.size()) * (5e-3 + steps * n * (1e-8 + 2.5e-7 / n));
            }
        }
        return 0;
    }
};

}  // namespace

AccuracyOutput scene_headline(const Scene& scene) {
    if (scene.sweep) return AccuracyOutput::critical_energy;
    if (scene.vibrate) return AccuracyOutput::vacf_dos;
    if (scene.dos || scene.modes_requested || scene.gamma) return AccuracyOutput::frequencies;
    if (scene.force_distribution || scene.force_map) return AccuracyOutput::force_balance;
    return AccuracyOutput::pressure;
}

Plan make_plan(const Scene& scene, const std::string& output_dir) {
    check_plan_size(scene);
    Plan plan;
    plan.accuracy = choose_accuracy(scene);
    const AccuracySettings& acc = accuracy_settings(plan.accuracy.level);
    // What the settings change enters the keys of the stages they change (packings: the
    // minimizer and Δφ tolerance; MD and searches: timestep, window, bisection). The library
    // defaults add nothing, so caches from before [accuracy] stay valid.
    const bool non_default = plan.accuracy.level != Accuracy::standard;
    const std::string pack_key = non_default
                                     ? "|acc:" + num(acc.delta_phi_tolerance) + "," + num(acc.relative_force_tolerance)
                                           + "," + (acc.extended_precision ? "x" : "d")
                                     : std::string();
    const std::string md_key = non_default ? "|acc:" + num(acc.dt_fraction) + "," + num(acc.periods) + ","
                                                 + num(acc.segment_periods) + "," + num(acc.bisection_tolerance)
                                           : std::string();
    plan.output_dir = output_dir;
    plan.cache_dir = (std::filesystem::path(output_dir) / "cache").string();
    plan.result_path = (std::filesystem::path(output_dir) / (scene.name + ".h5")).string();
    // Salt: a new library version invalidates every cached result.
    const std::string salt = std::string("jamvib ") + version() + "|";
    const std::vector<PairLaw> laws = scene.law_list();
    const bool md = scene.vibrate || scene.sweep;
    const bool need_modes = scene.dos || scene.gamma || scene.modes_requested || md;
    auto add = [&](Stage s) {
        plan.stages.push_back(std::move(s));
        return plan.stages.size() - 1;
    };
    auto cache_file = [&](const std::string& sub, const std::string& key) {
        return (std::filesystem::path(plan.cache_dir) / sub / (key + ".h5")).string();
    };
    std::string reasons;
    {
        std::vector<std::string> r;
        if (scene.dos) r.push_back("dos");
        if (scene.force_distribution) r.push_back("force_distribution");
        if (scene.gamma) r.push_back("gamma");
        if (scene.modes_requested) r.push_back("modes");
        if (scene.vibrate) r.push_back("vibrate");
        if (scene.sweep) r.push_back("sweep");
        if (scene.force_map) r.push_back("force_map");
        if (scene.validate) r.push_back("validate");
        for (const auto& x : r) reasons += (reasons.empty() ? "" : ", ") + x;
        if (reasons.empty()) reasons = "the system itself";
    }

    // 1. Packings: one per (system entry, law alpha); double-sided laws reuse the packing
    // of their alpha and act on its reference network.
    struct PackingRef {
        std::size_t stage;
        double alpha;
        Sides sides;  // the three-disk model differs per sidedness
        std::size_t entry;
    };
    std::vector<PackingRef> packings;
    std::vector<double> alphas = scene.laws.alpha;
    if (scene.system.kind == SystemKind::three_disk) {
        for (const PairLaw& law : laws) {
            Stage s;
            s.kind = Stage::Kind::three_disk;
            s.law = law;
            s.key = content_hash(salt + "three-disk|" + num(scene.system.angles[0]) + "," + num(scene.system.angles[1])
                                 + "," + num(scene.system.angles[2]) + "|" + num(scene.system.compression) + "|"
                                 + num(law.alpha) + "|" + to_string(law.sides));
            s.label = "three-disk model Delta=" + short_num(scene.system.compression) + " " + law_tag(law);
            s.reason = "the system of " + reasons;
            s.cache_path = cache_file("packings", s.key);
            s.delta_phi = scene.system.compression;
            packings.push_back({add(s), law.alpha, law.sides, 0});
        }
    } else {
        std::vector<Stage> bases;
        if (scene.system.kind == SystemKind::generate) {
            for (double dphi : scene.system.delta_phi)
                for (std::size_t c = 0; c < scene.system.count + scene.system.spare_seeds; ++c) {
                    Stage s;
                    s.kind = Stage::Kind::packing;
                    s.delta_phi = dphi;
                    s.seed = scene.system.first_seed + c;
                    s.law = PairLaw{alphas[0], Sides::single, 1.0};
                    s.key = content_hash(salt + "generate|" + std::to_string(scene.system.n) + "|" + num(dphi) + "|"
                                         + std::to_string(s.seed) + "|" + num(scene.system.diameter_ratio) + "|"
                                         + num(alphas[0]) + pack_key);
                    s.label = "packing N=" + std::to_string(scene.system.n) + " dphi=" + short_num(dphi)
                              + " seed=" + std::to_string(s.seed) + " alpha=" + short_num(alphas[0]);
                    s.cache_path = cache_file("packings", s.key);
                    bases.push_back(s);
                }
        } else {
            for (const std::string& f : scene.system.files) {
                Stage s;
                s.kind = Stage::Kind::packing;
                s.source_file = f;
                s.law = PairLaw{alphas[0], Sides::single, 1.0};
                s.key = content_hash(salt + "file|" + packing_hash(f) + "|" + num(alphas[0]) + pack_key);
                s.label =
                    "packing " + std::filesystem::path(f).filename().string() + " at alpha=" + short_num(alphas[0]);
                s.cache_path = cache_file("packings", s.key);
                bases.push_back(s);
            }
        }
        for (std::size_t e = 0; e < bases.size(); ++e) {
            Stage base = bases[e];
            base.packing_index = e;
            base.reason = "the system of " + reasons;
            const std::size_t bi = add(base);
            for (std::size_t a = 0; a < alphas.size(); ++a) {
                if (a == 0) {
                    packings.push_back({bi, alphas[0], Sides::single, e});
                    continue;
                }
                Stage r;
                r.kind = Stage::Kind::reminimize;
                r.law = PairLaw{alphas[a], Sides::single, 1.0};
                r.delta_phi = base.delta_phi;
                r.seed = base.seed;
                r.packing_index = e;
                r.key = content_hash(salt + "reminimize|" + base.key + "|" + num(alphas[a]) + pack_key);
                r.label = base.label + " -> re-minimized at alpha=" + short_num(alphas[a]);
                r.reason = "alpha=" + short_num(alphas[a]) + " minimized from alpha=" + short_num(alphas[0])
                           + "'s positions at the same phi; "
                           + (scene.laws.identical_networks
                                  ? "a pair whose contact network changes is left out of the ensemble statistics "
                                    "(dos, force_distribution, gamma) and counted in the result file"
                                  : "every pair enters the ensemble statistics (networks = \"all\"), the fraction "
                                    "of contacts that changed recorded in the result file");
                r.cache_path = cache_file("packings", r.key);
                r.inputs = {bi};
                packings.push_back({add(r), alphas[a], Sides::single, e});
            }
        }
    }
    auto packing_for = [&](const PairLaw& law, std::size_t entry) -> std::size_t {
        for (const auto& p : packings)
            if (p.entry == entry && p.alpha == law.alpha
                && (scene.system.kind != SystemKind::three_disk || p.sides == law.sides))
                return p.stage;
        throw Error(ErrorKind::internal, "planner: no packing for law");
    };
    const std::size_t entries = scene.system.kind == SystemKind::three_disk ? 1
                                : scene.system.kind == SystemKind::generate
                                    ? scene.system.delta_phi.size() * (scene.system.count + scene.system.spare_seeds)
                                    : scene.system.files.size();
    std::vector<std::size_t> finals;
    for (const auto& p : packings) finals.push_back(p.stage);

    // 2. Modes per (packing, law), eigenvectors only when an MD perturbation needs them.
    bool vectors = false;
    for (const auto* m : {&scene.vibrate, &scene.sweep})
        if (*m && (*m)->perturbation != "random") vectors = true;
    std::vector<std::size_t> mode_stages;
    for (const PairLaw& law : laws)
        for (std::size_t e = 0; need_modes && e < entries; ++e) {
            const std::size_t pi = packing_for(law, e);
            Stage s;
            s.kind = Stage::Kind::modes;
            s.law = law;
            s.vectors = vectors;
            s.packing_index = e;
            s.delta_phi = plan.stages[pi].delta_phi;
            s.inputs = {pi};
            const bool kpm = scene.dos && scene.dos->method != "exact";
            s.key = content_hash(salt + "modes|" + plan.stages[pi].key + "|" + num(law.alpha) + "|"
                                 + to_string(law.sides) + "|" + (vectors ? "vectors" : "values")
                                 + (kpm ? "|" + scene.dos->method + "," + std::to_string(scene.dos->moments) + ","
                                              + std::to_string(scene.dos->probes)
                                        : std::string()));
            s.label = kpm ? (scene.dos->method == "slq" ? "SLQ quadrature (" : "KPM moments (")
                                + std::to_string(scene.dos->moments) + " moments, " + std::to_string(scene.dos->probes)
                                + " probes) of " + plan.stages[pi].label + " under " + law_tag(law)
                          : "modes of " + plan.stages[pi].label + " under " + law_tag(law)
                                + (vectors ? " (with vectors)" : "");
            std::vector<std::string> users;
            if (scene.dos) users.push_back("dos");
            if (scene.gamma) users.push_back("gamma");
            if (scene.modes_requested) users.push_back("modes");
            if (md) users.push_back(vectors ? "MD perturbation along eigenvectors" : "MD time scale t1");
            for (const auto& u : users) s.reason += (s.reason.empty() ? "needed by " : ", ") + u;
            s.cache_path = cache_file("modes", s.key);
            mode_stages.push_back(add(s));
            finals.push_back(mode_stages.back());
        }

    // 3. MD runs: one per (packing, law, energy) of vibrate and sweep.
    for (int which = 0; which < 2; ++which) {
        const auto& req = which == 0 ? scene.vibrate : scene.sweep;
        if (!req) continue;
        std::set<std::string> obs(req->observe.begin(), req->observe.end());
        std::size_t li = 0;
        const std::string md_params = req->perturbation + "|" + std::to_string(req->mode) + "|"
                                      + std::to_string(req->seed) + "|" + num(req->periods) + "|"
                                      + num(req->segment_periods) + md_key;
        for (const PairLaw& law : laws) {
            for (std::size_t e = 0; e < entries; ++e) {
                const std::size_t mi = mode_stages[li * entries + e];
                const std::size_t pi = plan.stages[mi].inputs[0];
                // Energies solved per law: one search before the runs that use its energies.
                std::size_t search = plan.stages.size();
                std::vector<double> searched;
                if (!req->missing_contacts.empty()) {
                    Stage s;
                    s.kind = Stage::Kind::energy_search;
                    s.law = law;
                    s.packing_index = e;
                    s.delta_phi = plan.stages[mi].delta_phi;
                    s.inputs = {pi, mi};
                    std::string k = salt + "search|" + plan.stages[mi].key + "|" + md_params + "|";
                    std::string t;
                    for (double f : req->missing_contacts) {
                        k += num(f) + ",";
                        t += (t.empty() ? "" : ", ") + short_num(100 * f) + "%";
                    }
                    s.key = content_hash(k);
                    s.label = "energies of " + t + " contacts missing, " + law_tag(law) + " packing "
                              + std::to_string(e) + " " + req->perturbation;
                    s.reason = "[vibrate] missing_contacts: E/N per law by bisection (0% at E_c/10)";
                    s.cache_path = cache_file("md", s.key);
                    searched = searched_energies(s.cache_path, s.key, req->missing_contacts.size());
                    search = add(s);
                    finals.push_back(search);
                }
                const std::size_t runs =
                    req->missing_contacts.empty() ? req->energies.size() : req->missing_contacts.size();
                std::vector<std::size_t> md_of_entry;
                for (std::size_t target = 0; target < runs; ++target) {
                    const bool from_search = !req->missing_contacts.empty();
                    const double energy = from_search ? searched[target] : req->energies[target];
                    Stage s;
                    s.kind = Stage::Kind::md;
                    s.law = law;
                    s.energy = energy;
                    s.search_target = from_search ? int(target) : -1;
                    s.is_sweep = which == 1;
                    s.packing_index = e;
                    s.delta_phi = plan.stages[mi].delta_phi;
                    s.vacf = obs.count("vacf") > 0;
                    s.covariance = obs.count("covariance") > 0;
                    s.contacts = obs.count("contacts") > 0;
                    s.seed = req->seed;
                    s.inputs = {pi, mi};
                    // A searched energy is keyed by its search (which fixes it) and its target.
                    const std::string energy_key =
                        from_search ? "search:" + plan.stages[search].key + ":" + std::to_string(target) : num(energy);
                    if (from_search) s.inputs.push_back(search);
                    s.key = content_hash(salt + "md|" + plan.stages[mi].key + "|" + req->perturbation + "|"
                                         + std::to_string(req->mode) + "|" + energy_key + "|"
                                         + std::to_string(req->seed) + "|" + num(req->periods) + "|"
                                         + num(req->segment_periods) + "|" + (s.vacf ? "v" : "")
                                         + (s.covariance ? "c" : "") + (s.contacts ? "n" : "") + md_key);
                    const std::string energy_text =
                        from_search ? short_num(100 * req->missing_contacts[target]) + "% missing, E/N="
                                          + (std::isnan(energy) ? std::string("(after the search)") : short_num(energy))
                                    : "E/N=" + short_num(energy);
                    s.label = std::string(which ? "sweep" : "vibrate") + " " + law_tag(law) + " packing "
                              + std::to_string(e) + " " + req->perturbation
                              + (req->perturbation == "mode" ? " " + std::to_string(req->mode) : "") + " "
                              + energy_text;
                    std::string o;
                    if (s.vacf) o += "D(omega^v)";
                    if (s.covariance) o += std::string(o.empty() ? "" : ", ") + "C_ij";
                    if (s.contacts) o += std::string(o.empty() ? "" : ", ") + "N_c";
                    s.reason =
                        std::string(which ? "[sweep]" : "[vibrate]") + " observes " + o
                        + (law.sides == Sides::double_sided ? "; double-sided: fixed network, no neighbour search"
                                                            : "");
                    s.cache_path = cache_file("md", s.key);
                    md_of_entry.push_back(add(s));
                    finals.push_back(md_of_entry.back());
                }
                if (which == 1) {
                    // The sweep's E_c and E_1: bisection between the grid points that bracket them.
                    Stage s;
                    s.kind = Stage::Kind::energy_search;
                    s.law = law;
                    s.is_sweep = true;
                    s.packing_index = e;
                    s.delta_phi = plan.stages[mi].delta_phi;
                    s.inputs = {pi, mi};
                    std::string k = salt + "search-sweep|" + md_params + "|";
                    for (std::size_t m : md_of_entry) {
                        s.inputs.push_back(m);
                        k += plan.stages[m].key + ",";
                    }
                    s.key = content_hash(k);
                    s.label =
                        "E_c and E_1 of " + law_tag(law) + " packing " + std::to_string(e) + " by bisection to 1%";
                    s.reason = "[sweep]: E_c (first broken contact) and E_1 (one contact missing on average)";
                    s.cache_path = cache_file("md", s.key);
                    finals.push_back(add(s));
                }
            }
            ++li;
        }
    }

    // 4. The force-magnitude map of the three-disk model.
    if (scene.force_map) {
        for (const PairLaw& law : laws) {
            const std::size_t pi = packing_for(law, 0);
            Stage s;
            s.kind = Stage::Kind::force_map;
            s.law = law;
            s.inputs = {pi};
            s.key = content_hash(salt + "force-map|" + plan.stages[pi].key + "|" + std::to_string(scene.force_map->grid)
                                 + "|" + num(scene.force_map->half_width));
            s.label = "force map " + law_tag(law) + " " + std::to_string(scene.force_map->grid) + "^2";
            s.reason = "[force_map]";
            s.cache_path = cache_file("maps", s.key);
            finals.push_back(add(s));
        }
    }

    // 4b. [validate]: per (packing, law) the stochastic D(omega^d) and the kicks against it.
    if (scene.validate) {
        const SceneValidate& v = *scene.validate;
        std::string params = v.method + "|" + std::to_string(v.moments) + "|" + std::to_string(v.probes) + "|"
                             + std::to_string(v.bins) + "|" + std::to_string(v.seed) + "|";
        for (double x : v.energies) params += num(x) + ",";
        for (const PairLaw& law : laws)
            for (std::size_t e = 0; e < entries; ++e) {
                const std::size_t pi = packing_for(law, e);
                Stage s;
                s.kind = Stage::Kind::dos_validation;
                s.law = law;
                s.packing_index = e;
                s.delta_phi = plan.stages[pi].delta_phi;
                s.seed = v.seed;
                s.inputs = {pi};
                s.key = content_hash(salt + "dos-validation|" + plan.stages[pi].key + "|" + num(law.alpha) + "|"
                                     + to_string(law.sides) + "|" + params);
                s.label = "validation " + law_tag(law) + " packing " + std::to_string(e) + ": random kick at "
                          + std::to_string(v.energies.size()) + " E/N against " + v.method + " D(omega) ("
                          + std::to_string(v.moments) + " moments, " + std::to_string(v.probes) + " probes)";
                s.reason = "[validate]: D(omega^v) of an equipartition kick against D(omega^d) without eigenpairs";
                s.cache_path = cache_file("md", s.key);
                finals.push_back(add(s));
            }
    }

    // 5. The result file, keyed by every input and the analysis parameters.
    {
        Stage s;
        s.kind = Stage::Kind::assemble;
        s.inputs = finals;
        std::string k = salt + "assemble|" + scene.name + "|" + (scene.full ? "full" : "quick") + "|"
                        + (non_default ? "accuracy " + to_string(plan.accuracy.level) + "|" : "");
        for (std::size_t i : finals) k += plan.stages[i].key + ",";
        if (scene.dos) k += "dos" + std::to_string(scene.dos->bins) + (scene.dos->scaled ? "s" : "") + "|";
        if (scene.force_distribution)
            k += "pf" + std::to_string(scene.force_distribution->bins) + "," + num(scene.force_distribution->max) + "|";
        if (scene.gamma) k += "gamma|";
        if (!scene.laws.identical_networks) k += "networks all|";  // the default keeps earlier keys
        if (scene.peaks)  // "peaks2": result files that also hold each label's integers
            k += "peaks2," + num(scene.peaks->tolerance) + "," + std::to_string(scene.peaks->max_harmonic) + ","
                 + std::to_string(scene.peaks->max_beat_order) + "," + num(scene.peaks->min_prominence) + "|";
        for (const auto* m : {&scene.vibrate, &scene.sweep})
            if (*m) k += (*m)->perturbation + std::to_string((*m)->mode) + "|";
        s.key = content_hash(k);
        s.label = "result file " + plan.result_path;
        s.reason = "collects " + reasons;
        s.cache_path = plan.result_path;
        s.cached = stored_key_matches(plan.result_path, s.key);
        add(s);
    }
    if (scene.output.figures) {
        Stage s;
        s.kind = Stage::Kind::figures;
        s.inputs = {plan.stages.size() - 1};
        std::string fmts;
        for (const auto& f : scene.output.formats) fmts += f + ",";
        s.key = content_hash(salt + "figures|" + plan.stages.back().key + "|" + scene.output.figure + "|" + fmts);
        s.label = "figures " + scene.name + ".{" + fmts.substr(0, fmts.size() - 1) + "} (" + scene.output.figure + ")";
        s.reason = "[output] figures = true";
        s.cache_path = figures_stamp(plan, scene);
        bool ok = std::filesystem::exists(s.cache_path);
        if (ok) {
            std::ifstream in(s.cache_path);
            std::string stored;
            in >> stored;
            ok = stored == s.key;
        }
        for (const auto& f : figure_files(plan, scene)) ok = ok && std::filesystem::exists(f);
        s.cached = ok;
        add(s);
    }
    for (auto& s : plan.stages)
        if (s.kind != Stage::Kind::assemble && s.kind != Stage::Kind::figures) {
            s.cached = std::filesystem::exists(s.cache_path);
        }
    CostModel cost{scene, acc, {}};
    if (scene.system.kind == SystemKind::generate) cost.n_of_entry.assign(entries, scene.system.n);
    else if (scene.system.kind == SystemKind::files)
        for (const std::string& f : scene.system.files) cost.n_of_entry.push_back(read_packing(f).size());
    for (auto& s : plan.stages) {
        s.predicted_seconds = cost.seconds(s);
        if (!s.cached) plan.predicted_seconds += s.predicted_seconds;
    }
    return plan;
}

}  // namespace jamvib
