// The runner: executes the stages of a plan that are not cached and assembles the
// scene's result file.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "core/process.hpp"
#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/accuracy.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/linear_response.hpp"
#include "jamvib/md.hpp"
#include "jamvib/models.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/peaks.hpp"
#include "jamvib/precision.hpp"
#include "jamvib/scene.hpp"
#include "jamvib/spectral_analysis.hpp"
#include "jamvib/spectrum.hpp"
#include "jamvib/sweep.hpp"
#include "models/force_map_io.hpp"
#include "scene/scene_internal.hpp"

namespace jamvib {

using namespace scene_detail;

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

PerturbationKind perturbation_kind(const std::string& s) {
    if (s == "mode") return PerturbationKind::mode;
    if (s == "all") return PerturbationKind::all_modes;
    return PerturbationKind::random;
}

void write_md(const std::string& path, const std::string& key, const MdResult& r) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.write_attribute("/", "jamvib_key", key);
        f.write_attribute("/", "energy_per_particle", r.perturbation.energy_per_particle);  // per mobile disk
        f.write_attribute("/", "n_mobile", std::int64_t(r.mobile_disks));
        f.write_attribute("/", "omega_1", r.omega_1);
        f.write_attribute("/", "omega_max", r.omega_max);
        f.write_attribute("/", "t1", r.t1);
        f.write_attribute("/", "timestep", r.timestep);
        f.write_attribute("/", "steps", std::int64_t(r.steps));
        f.write_attribute("/", "seconds", r.seconds);
        f.write_attribute("/", "energy_drift", r.energy.drift);
        f.write_attribute("/", "energy_fluctuation", r.energy.fluctuation);
        f.write_attribute("/", "kinetic_temperature", r.kinetic_temperature);
        f.write_attribute("/", "contacts_initial", std::int64_t(r.contacts_initial));
        f.write_attribute("/", "contacts_mean", r.contacts_mean);
        f.write_attribute("/", "contacts_missing_mean", r.contacts_missing_mean);
        f.write_attribute("/", "contact_broken", std::int64_t(r.contact_broken ? 1 : 0));
        f.write_attribute("/", "vacf_resolution", r.vacf_resolution);
        f.write_attribute("/", "vacf_segments", std::int64_t(r.vacf_segments));
        f.write("/vacf_omega", r.vacf_omega, {hsize_t(r.vacf_omega.size())}, h5md::unit::frequency);
        f.write("/vacf_density", r.vacf_density, {hsize_t(r.vacf_density.size())}, h5md::unit::per_frequency);
        f.write("/covariance_frequencies", r.covariance_frequencies, {hsize_t(r.covariance_frequencies.size())},
                h5md::unit::frequency);
        f.close();
    }
    out.commit();
}

struct MdRecord {
    double energy = 0, omega_1 = 0, t1 = 0, timestep = 0, seconds = 0, drift = 0, fluctuation = 0, temperature = 0;
    double contacts_mean = 0, contacts_missing = 0, resolution = 0;
    std::int64_t steps = 0, contacts_initial = 0, broken = 0;
    std::vector<double> omega, density, covariance;
};

MdRecord read_md(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    MdRecord r;
    r.energy = f.read_attribute_double("/", "energy_per_particle");
    r.omega_1 = f.read_attribute_double("/", "omega_1");
    r.t1 = f.read_attribute_double("/", "t1");
    r.timestep = f.read_attribute_double("/", "timestep");
    r.seconds = f.read_attribute_double("/", "seconds");
    r.drift = f.read_attribute_double("/", "energy_drift");
    r.fluctuation = f.read_attribute_double("/", "energy_fluctuation");
    r.temperature = f.read_attribute_double("/", "kinetic_temperature");
    r.contacts_mean = f.read_attribute_double("/", "contacts_mean");
    r.contacts_missing = f.read_attribute_double("/", "contacts_missing_mean");
    r.resolution = f.read_attribute_double("/", "vacf_resolution");
    r.steps = f.read_attribute_int64("/", "steps");
    r.contacts_initial = f.read_attribute_int64("/", "contacts_initial");
    r.broken = f.read_attribute_int64("/", "contact_broken");
    r.omega = f.read_double("/vacf_omega");
    r.density = f.read_double("/vacf_density");
    r.covariance = f.read_double("/covariance_frequencies");
    return r;
}

// The MD settings of a scene's run: the plan's accuracy, where the scene does not set them.
MdOptions md_options(const PairLaw& law, const SceneMd& req, const AccuracySettings& acc) {
    MdOptions mo;
    mo.law = law;
    mo.dt_fraction = acc.dt_fraction;
    mo.periods = req.periods_given ? req.periods : acc.periods;
    mo.segment_periods = req.segment_given ? req.segment_periods : acc.segment_periods;
    return mo;
}

// What an energy_search stage found (per mobile disk). Sweep: E_c and E_1 bisected between
// the grid points around them. Vibrate: E_c bisected from a wide bracket, then one energy
// per target fraction of missing contacts.
struct SearchResult {
    double ec = nan, ec_lo = nan, ec_hi = nan, e1 = nan, e1_lo = nan, e1_hi = nan;
    std::vector<double> targets, energies, fractions;  ///< fractions: the search run's, NaN if none ran there
    std::int64_t runs = 0;
};

// The relative width of every bisection bracket is the plan's AccuracySettings::bisection_tolerance
// (1 % by default, as the CLI's sweep).
// A target fraction f > 0 is met when a run's fraction lies within this of f: half the
// ±5 % band the figures ask for, so the energy is well inside it.
constexpr double fraction_tolerance = 0.025;
// 0 % missing: a tenth of E_c. Below E_c no MS contact opens within the run, but breaks
// flicker over a few percent below the bisected E_c (sweep.hpp); a decade is far from that
// while the amplitude (∝ √E) is still a third of the breaking one.
constexpr double below_breaking = 0.1;

SearchResult energy_search(const Packing& p, const Spectrum& sp, const PairLaw& law, const SceneMd& req,
                           const std::vector<MdRecord>& grid, const AccuracySettings& acc) {
    const double search_tolerance = acc.bisection_tolerance;
    Perturbation pert;
    pert.kind = perturbation_kind(req.perturbation);
    pert.mode = req.mode;
    pert.seed = req.seed;
    MdOptions mo = md_options(law, req, acc);
    mo.observe.contacts = true;
    auto broken = [](const MdResult& r) { return r.contact_broken ? 1.0 : 0.0; };
    SearchResult out;
    if (!grid.empty()) {
        for (std::size_t k = 0; k < grid.size(); ++k)
            if (grid[k].broken) {
                if (k == 0) break;
                const EnergyBisection b =
                    bisect_energy(p, sp, pert, mo, broken, 0.5, grid[k - 1].energy, grid[k].energy, search_tolerance);
                out.runs += std::int64_t(b.runs);
                if (b.found) out.ec = b.energy, out.ec_lo = b.bracket[0], out.ec_hi = b.bracket[1];
                break;
            }
        for (std::size_t k = 1; k < grid.size(); ++k)
            if (grid[k - 1].contacts_missing < 1.0 && grid[k].contacts_missing >= 1.0) {
                const EnergyBisection b = bisect_energy(
                    p, sp, pert, mo, [](const MdResult& r) { return r.contacts_missing_mean; }, 1.0, grid[k - 1].energy,
                    grid[k].energy, search_tolerance);
                out.runs += std::int64_t(b.runs);
                if (b.found) out.e1 = b.energy, out.e1_lo = b.bracket[0], out.e1_hi = b.bracket[1];
                break;
            }
        return out;
    }
    const EnergyBisection c = bisect_energy(p, sp, pert, mo, broken, 0.5, 1e-18, 1e-6, search_tolerance);
    out.runs += std::int64_t(c.runs);
    JAMVIB_VERIFY(c.found, "energy search: no contact of the " + law_tag(law) + " packing breaks below E/N = 1");
    out.ec = c.energy, out.ec_lo = c.bracket[0], out.ec_hi = c.bracket[1];
    for (double f : req.missing_contacts) {
        out.targets.push_back(f);
        if (f == 0.0) {
            out.energies.push_back(below_breaking * c.bracket[0]);
            out.fractions.push_back(nan);
            continue;
        }
        const EnergyBisection b = bisect_energy(p, sp, pert, mo, missing_fraction, f, c.bracket[1], 100 * c.bracket[1],
                                                search_tolerance, fraction_tolerance);
        out.runs += std::int64_t(b.runs);
        out.energies.push_back(b.energy);
        out.fractions.push_back(b.energy_value);
    }
    return out;
}

void write_search(const std::string& path, const std::string& key, const SearchResult& r) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.write_attribute("/", "jamvib_key", key);
        f.write_attribute("/", "E_c", r.ec);
        f.write_attribute("/", "E_c_lo", r.ec_lo);
        f.write_attribute("/", "E_c_hi", r.ec_hi);
        f.write_attribute("/", "E_1", r.e1);
        f.write_attribute("/", "E_1_lo", r.e1_lo);
        f.write_attribute("/", "E_1_hi", r.e1_hi);
        f.write_attribute("/", "runs", r.runs);
        f.write("/missing_contacts_target", r.targets, {hsize_t(r.targets.size())}, h5md::unit::dimensionless);
        f.write("/energy_per_particle", r.energies, {hsize_t(r.energies.size())}, h5md::unit::energy);
        f.write("/missing_fraction_search", r.fractions, {hsize_t(r.fractions.size())}, h5md::unit::dimensionless);
        f.close();
    }
    out.commit();
}

SearchResult read_search(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    SearchResult r;
    r.ec = f.read_attribute_double("/", "E_c");
    r.ec_lo = f.read_attribute_double("/", "E_c_lo");
    r.ec_hi = f.read_attribute_double("/", "E_c_hi");
    r.e1 = f.read_attribute_double("/", "E_1");
    r.e1_lo = f.read_attribute_double("/", "E_1_lo");
    r.e1_hi = f.read_attribute_double("/", "E_1_hi");
    r.runs = f.read_attribute_int64("/", "runs");
    r.targets = f.read_double("/missing_contacts_target");
    r.energies = f.read_double("/energy_per_particle");
    r.fractions = f.read_double("/missing_fraction_search");
    return r;
}

// A generated packing whose jamming protocol does not converge is a rejected seed, like a
// pair whose networks differ: the stage leaves a marker file at its cache path (so the
// deterministic failure is cached too), every stage computed from it leaves one as well,
// and the result file counts the seed while a spare seed takes its place.
void write_failure(const std::string& path, const std::string& key, const std::string& message) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.write_attribute("/", "jamvib_key", key);
        f.write_attribute("/", "jamvib_failed", message);
        f.close();
    }
    out.commit();
}

// The failure a stage's cache file records, or "" if the stage succeeded.
std::string failure_of(const std::string& path) {
    const h5::File f = h5::File::open_read(path);
    return f.has_attribute("/", "jamvib_failed") ? f.read_attribute_string("/", "jamvib_failed") : std::string();
}

std::vector<double> positive(const std::vector<double>& w) {
    std::vector<double> out;
    for (double x : w)
        if (x > 0 && std::isfinite(x)) out.push_back(x);
    return out;
}

// Writes one group of MD results (a sweep or a vibrate list) for one law and packing.
void write_md_group(h5::File& f, const std::string& g, const std::vector<MdRecord>& runs, const Spectrum& modes,
                    const SceneMd& req, const std::optional<ScenePeaks>& peaks,
                    const std::optional<SearchResult>& search, std::vector<std::string>& peak_groups) {
    f.make_group(g);
    const hsize_t ne = runs.size();
    std::vector<double> energies, nc, missing, fraction, drift, seconds;
    std::vector<std::int8_t> broken;
    for (const auto& r : runs) {
        energies.push_back(r.energy);
        nc.push_back(r.contacts_mean);
        missing.push_back(r.contacts_missing);
        fraction.push_back(r.contacts_initial ? r.contacts_missing / double(r.contacts_initial) : 0.0);
        broken.push_back(std::int8_t(r.broken));
        drift.push_back(r.drift);
        seconds.push_back(r.seconds);
    }
    f.write(g + "/energy_per_particle", energies, {ne}, h5md::unit::energy);
    f.write(g + "/contacts_mean", nc, {ne}, h5md::unit::dimensionless);
    f.write(g + "/contacts_missing_mean", missing, {ne}, h5md::unit::dimensionless);
    f.write(g + "/contacts_missing_fraction", fraction, {ne}, h5md::unit::dimensionless);
    f.write(g + "/contact_broken", broken, {ne});
    f.write(g + "/energy_drift", drift, {ne}, h5md::unit::dimensionless);
    f.write(g + "/seconds", seconds, {ne}, "s");
    f.write(g + "/eigenfrequencies", modes.frequencies, {hsize_t(modes.frequencies.size())}, h5md::unit::frequency);
    f.write_attribute(g, "perturbation", req.perturbation);
    f.write_attribute(g, "mode", std::int64_t(req.mode));
    const double driven =
        req.perturbation == "mode" && req.mode <= modes.frequencies.size() ? modes.frequencies[req.mode - 1] : nan;
    f.write_attribute(g, "omega_driven", driven);
    f.write_attribute(g, "omega_1", modes.frequencies.empty() ? nan : modes.frequencies[0]);
    f.write_attribute(g, "contacts_initial", runs.empty() ? std::int64_t(0) : runs[0].contacts_initial);
    // E_c and E_1 come from the group's energy search (bisection to the plan's tolerance); NaN where the
    // group has none or the range holds no crossing.
    f.write_attribute(g, "E_c", search ? search->ec : nan);
    f.write_attribute(g, "E_1", search ? search->e1 : nan);
    if (search) {
        f.write(g + "/E_c_bracket", std::vector<double>{search->ec_lo, search->ec_hi}, {2}, h5md::unit::energy);
        f.write(g + "/E_1_bracket", std::vector<double>{search->e1_lo, search->e1_hi}, {2}, h5md::unit::energy);
        f.write_attribute(g, "search_runs", search->runs);
        if (!search->targets.empty()) {
            f.write(g + "/missing_contacts_target", search->targets, {hsize_t(search->targets.size())},
                    h5md::unit::dimensionless);
            f.write(g + "/missing_fraction_search", search->fractions, {hsize_t(search->fractions.size())},
                    h5md::unit::dimensionless);
        }
    }
    if (!runs.empty() && !runs[0].omega.empty()) {
        const hsize_t nw = runs[0].omega.size();
        std::vector<double> d;
        for (const auto& r : runs) {
            JAMVIB_VERIFY(r.density.size() == nw, "scene: MD runs of one group have different frequency grids");
            d.insert(d.end(), r.density.begin(), r.density.end());
        }
        f.write(g + "/vacf_omega", runs[0].omega, {nw}, h5md::unit::frequency);
        f.write(g + "/vacf_density", d, {ne, nw}, h5md::unit::per_frequency);
        f.write_attribute(g, "vacf_resolution", runs[0].resolution);
    }
    if (!runs.empty() && !runs[0].covariance.empty()) {
        const hsize_t nk = runs[0].covariance.size();
        std::vector<double> c;
        for (const auto& r : runs) c.insert(c.end(), r.covariance.begin(), r.covariance.end());
        if (c.size() == nk * ne) f.write(g + "/covariance_frequencies", c, {ne, nk}, h5md::unit::frequency);
    }
    if (peaks && !runs.empty() && !runs[0].omega.empty()) {
        const std::vector<double> w = positive(modes.frequencies);
        for (std::size_t k = 0; k < runs.size(); ++k) {
            PeakOptions po;
            po.min_prominence_decades = peaks->min_prominence;
            po.min_separation = 8.0 * runs[k].resolution;  // window sidelobes (peaks.hpp), measured 3-6 bins apart
            po.floor_relative = 1e-14;                     // harmonics sit 8+ decades below the main line (Fig. 6 a)
            LabelOptions lo;
            lo.tolerance_factor = peaks->tolerance;
            lo.max_shift_relative = peaks->max_shift;
            lo.max_harmonic = peaks->max_harmonic;
            lo.max_beat_order = peaks->max_beat_order;
            if (req.perturbation == "mode" && req.mode <= w.size()) lo.base_modes = {req.mode};
            else if (w.size() > 8) lo.base_modes = {1, 2};  // many modes: beats of all pairs match anything
            const PeakAssignment a = label_peaks(find_peaks(runs[k].omega, runs[k].density, po), w, lo);
            const std::string pg = g + "/peaks/" + std::to_string(k);
            f.make_group(pg);
            std::vector<double> freq, width, pred, height, err, tol;
            std::vector<std::int32_t> kind, order, n1, mode1, sign, n2, mode2;
            std::vector<std::string> text;
            for (const auto& p : a.peaks) {
                freq.push_back(p.peak.frequency);
                width.push_back(p.peak.width);
                pred.push_back(p.label.predicted);
                height.push_back(p.peak.height);
                err.push_back(p.label.error);
                tol.push_back(p.tolerance);
                kind.push_back(std::int32_t(p.label.kind));
                order.push_back(p.order);
                n1.push_back(p.label.n1);
                mode1.push_back(std::int32_t(p.label.mode1));
                sign.push_back(p.label.sign);
                n2.push_back(p.label.n2);
                mode2.push_back(std::int32_t(p.label.mode2));
                text.push_back(p.label.text());
            }
            // The label's integers: predicted = n1·Ω_mode1 + sign·n2·Ω_mode2 (modes 1-based
            // into eigenfrequencies; 0 where unused; Ω the measured lines below), so readers
            // need not parse the text.
            f.write(pg + "/n1", n1, {hsize_t(n1.size())});
            f.write(pg + "/mode1", mode1, {hsize_t(mode1.size())});
            f.write(pg + "/sign", sign, {hsize_t(sign.size())});
            f.write(pg + "/n2", n2, {hsize_t(n2.size())});
            f.write(pg + "/mode2", mode2, {hsize_t(mode2.size())});
            f.write(pg + "/order", order, {hsize_t(order.size())});
            f.write(pg + "/error", err, {hsize_t(err.size())}, h5md::unit::frequency);
            f.write(pg + "/tolerance", tol, {hsize_t(tol.size())}, h5md::unit::frequency);
            f.write_attribute(pg, "vacf_resolution", runs[k].resolution);
            peak_groups.push_back(pg);
            f.write(pg + "/frequency", freq, {hsize_t(freq.size())}, h5md::unit::frequency);
            f.write(pg + "/width", width, {hsize_t(width.size())}, h5md::unit::frequency);
            f.write(pg + "/predicted", pred, {hsize_t(pred.size())}, h5md::unit::frequency);
            f.write(pg + "/height", height, {hsize_t(height.size())}, h5md::unit::per_frequency);
            f.write(pg + "/kind", kind, {hsize_t(kind.size())});
            if (!text.empty()) f.write_attribute(pg, "labels", text);
            // The measured fundamentals, one per eigenfrequency: Ω_l and δ_l, or NaN (no line).
            std::vector<double> fw, fd;
            for (const Fundamental& x : a.fundamentals) {
                fw.push_back(x.measured ? x.frequency : nan);
                fd.push_back(x.measured ? x.width : nan);
            }
            f.write(pg + "/fundamental_frequency", fw, {hsize_t(fw.size())}, h5md::unit::frequency);
            f.write(pg + "/fundamental_width", fd, {hsize_t(fd.size())}, h5md::unit::frequency);
            f.write_attribute(pg, "energy_per_particle", runs[k].energy);
        }
    }
}

// The Δφ a stage's packing belongs to: the nominal value of a generated system, else the
// value recorded in the packing the system starts from (its first law's packing, which the
// other laws' re-minimized packings share), so both laws of one packing land in one group.
double system_delta_phi(const Plan& plan, const Stage& s) {
    if (s.kind == Stage::Kind::packing && s.source_file.empty()) return s.delta_phi;
    if (s.kind == Stage::Kind::three_disk) return s.delta_phi;
    std::size_t i = s.kind == Stage::Kind::modes ? s.inputs[0] : std::size_t(&s - plan.stages.data());
    while (plan.stages[i].kind == Stage::Kind::reminimize) i = plan.stages[i].inputs[0];
    const Stage& base = plan.stages[i];
    if (base.kind == Stage::Kind::three_disk || base.source_file.empty()) return base.delta_phi;
    return read_packing(base.cache_path).parameters.delta_phi;
}

void assemble(const Scene& scene, const Plan& plan, const Stage& st) {
    const std::vector<PairLaw> laws = scene.law_list();
    AtomicOutput out(plan.result_path);
    h5::File f = h5md::create_file(out.temporary_path());
    f.write_attribute("/", "scene", scene.name);
    f.write_attribute("/", "description", scene.description);
    f.write_attribute("/", "figure", scene.output.figure);
    f.write_attribute("/", "profile", std::string(scene.full ? "full" : "quick"));
    f.write_attribute("/", "system",
                      std::string(scene.system.kind == SystemKind::generate ? "generate"
                                  : scene.system.kind == SystemKind::files  ? "files"
                                                                            : "three-disk"));
    if (scene.system.kind == SystemKind::generate) f.write_attribute("/", "n", std::int64_t(scene.system.n));
    // The accuracy the stages ran at and the expected errors of what the scene reports.
    {
        const AccuracySettings& acc = accuracy_settings(plan.accuracy.level);
        f.write_attribute("/", "accuracy", to_string(plan.accuracy.level));
        f.write_attribute("/", "accuracy_reason", plan.accuracy.reason);
        f.write_attribute("/", "headline", to_string(plan.accuracy.headline));
        if (std::isfinite(plan.accuracy.target)) f.write_attribute("/", "accuracy_target", plan.accuracy.target);
        std::vector<AccuracyOutput> outputs{AccuracyOutput::pressure, AccuracyOutput::force_balance};
        if (scene.dos || scene.modes_requested || scene.gamma) outputs.push_back(AccuracyOutput::frequencies);
        if (scene.vibrate || scene.sweep) {
            outputs.push_back(AccuracyOutput::energy);
            outputs.push_back(AccuracyOutput::vacf_dos);
        }
        if (scene.sweep) outputs.push_back(AccuracyOutput::critical_energy);
        for (const auto& [name, value] : expected_error_attributes(acc, outputs)) f.write_attribute("/", name, value);
    }
    // Gather modes and packings per law, grouped by Δφ (in the order of first appearance).
    std::vector<double> dphis;
    std::map<std::string, std::map<std::size_t, std::vector<std::vector<double>>>> freq,
        force;                                                        // tag -> dphi index -> sets
    std::map<std::string, std::map<std::size_t, Spectrum>> modes_of;  // tag -> packing index
    const bool kpm = scene.dos && scene.dos->method != "exact";       // kpm or slq: moments files
    std::map<std::string, std::map<std::size_t, std::vector<KpmMoments>>>
        moments;  // kpm: tag -> dphi index -> packings
    auto dphi_index = [&](double d) {
        for (std::size_t i = 0; i < dphis.size(); ++i)
            if (dphis[i] == d || (std::isnan(d) && std::isnan(dphis[i]))) return i;
        dphis.push_back(d);
        return dphis.size() - 1;
    };
    // Paper Fig. 1: the laws' packings have identical contact networks. A packing whose
    // re-minimized partner's network differs (contacts or rattlers) is left out of every
    // law's ensemble statistics, so that the laws are compared on the same networks.
    std::map<std::size_t, bool> identical;  // packing index -> every law's network is the first law's
    std::map<std::size_t, double> changed;  // packing index -> largest network_difference over its laws
    std::map<std::size_t, bool> failed;     // packing index -> its jamming protocol did not converge
    std::map<std::size_t, double> entry_dphi;
    for (std::size_t i : st.inputs) {
        const Stage& s = plan.stages[i];
        if (s.kind == Stage::Kind::packing) {
            identical.emplace(s.packing_index, true);
            entry_dphi[s.packing_index] = system_delta_phi(plan, s);
            if (!failure_of(s.cache_path).empty()) failed[s.packing_index] = true;
        }
        if (s.kind != Stage::Kind::reminimize) continue;
        if (!failure_of(s.cache_path).empty()) {
            failed[s.packing_index] = true;
            continue;
        }
        const Packing first = read_packing(plan.stages[s.inputs[0]].cache_path), other = read_packing(s.cache_path);
        const bool same = same_network(first, other);
        identical[s.packing_index] = identical.count(s.packing_index) ? identical[s.packing_index] && same : same;
        changed[s.packing_index] = std::max(changed[s.packing_index], network_difference(first, other));
    }
    for (const auto& [e, no] : failed)
        if (no) identical[e] = false;
    const bool ensemble = scene.dos || scene.force_distribution || scene.gamma;
    // Generated systems: the first `count` identical pairs of each Δφ in seed order (the
    // spare seeds replace rejected pairs); other systems: every identical pair. With
    // networks = "all" every pair whose jamming converged counts as accepted.
    const bool identical_only = scene.laws.identical_networks;
    std::map<std::size_t, bool> selected;
    std::map<double, std::size_t> taken;
    for (const auto& [e, same] : identical) {
        const bool ok = identical_only ? same : !failed[e];
        selected[e] = ok && (scene.system.kind != SystemKind::generate || taken[entry_dphi[e]]++ < scene.system.count);
    }
    auto kept = [&](const Stage& s) {
        return !ensemble || scene.system.kind == SystemKind::three_disk || selected[s.packing_index];
    };
    for (std::size_t i : st.inputs) {
        const Stage& s = plan.stages[i];
        if (s.kind != Stage::Kind::modes) continue;
        const std::size_t d = dphi_index(system_delta_phi(plan, s));
        if (!kept(s)) continue;
        if (kpm) {
            moments[law_tag(s.law)][d].push_back(read_kpm_moments(s.cache_path));
            if (scene.force_distribution || scene.gamma) {
                const Packing p = read_packing(plan.stages[s.inputs[0]].cache_path);
                force[law_tag(s.law)][d].push_back(contact_force_magnitudes(p, s.law));
            }
            continue;
        }
        Spectrum sp = read_modes(s.cache_path);
        freq[law_tag(s.law)][d].push_back(sp.frequencies);
        if (scene.force_distribution || scene.gamma) {
            const Packing p = read_packing(plan.stages[s.inputs[0]].cache_path);
            force[law_tag(s.law)][d].push_back(contact_force_magnitudes(p, s.law));
        }
        if (scene.vibrate || scene.sweep) {
            sp.eigenvectors.clear();
            modes_of[law_tag(s.law)][s.packing_index] = std::move(sp);
        }
    }
    if (scene.force_distribution && freq.empty() && !kpm) {
        for (std::size_t i : st.inputs) {
            const Stage& s = plan.stages[i];
            if (s.kind != Stage::Kind::packing && s.kind != Stage::Kind::reminimize) continue;
            const std::size_t d = dphi_index(system_delta_phi(plan, s));
            if (!kept(s)) continue;
            const Packing p = read_packing(s.cache_path);
            for (const PairLaw& law : laws)
                if (law.alpha == s.law.alpha) force[law_tag(law)][d].push_back(contact_force_magnitudes(p, law));
        }
    }
    // The reference law of γ and ω̄: α = 1 (same sidedness) if present, else the first.
    auto reference_tag = [&](const PairLaw& law) {
        for (const PairLaw& l : laws)
            if (l.alpha == 1.0 && l.sides == law.sides) return law_tag(l);
        return law_tag(PairLaw{laws[0].alpha, law.sides, 1.0});
    };
    f.write("/delta_phi", dphis, {hsize_t(dphis.size())}, h5md::unit::dimensionless);
    if (laws.size() > 1 && scene.system.kind != SystemKind::three_disk && !identical.empty()) {
        // Per packing (in plan order): 1 if every law's packing has the first law's network.
        std::vector<std::int8_t> same;
        std::vector<double> of_dphi;
        std::vector<std::int8_t> used;
        std::vector<std::int8_t> unjammed;
        std::vector<double> fraction_changed;
        std::vector<std::int64_t> accepted(dphis.size(), 0), rejected(dphis.size(), 0);
        for (const auto& [e, same_net] : identical) {
            same.push_back(same_net ? 1 : 0);
            fraction_changed.push_back(failed[e] ? nan : changed[e]);
            used.push_back(selected[e] && ensemble ? 1 : 0);
            unjammed.push_back(failed[e] ? 1 : 0);
            const std::size_t d = dphi_index(entry_dphi[e]);
            of_dphi.push_back(entry_dphi[e]);
            if (!failed[e]) (same_net ? accepted : rejected)[d] += 1;
        }
        // Seeds whose jamming protocol did not converge: counted apart from the rejected
        // networks, and (network_identical = 0) never used.
        f.write("/network_failed_jamming", unjammed, {hsize_t(unjammed.size())});
        f.write("/network_used", used, {hsize_t(used.size())});
        f.write("/network_identical", same, {hsize_t(same.size())});
        f.write("/network_changed_fraction", fraction_changed, {hsize_t(fraction_changed.size())},
                h5md::unit::dimensionless);
        f.write("/network_delta_phi", of_dphi, {hsize_t(of_dphi.size())}, h5md::unit::dimensionless);
        f.write("/packings_identical_network", accepted, {hsize_t(accepted.size())});
        f.write("/packings_rejected_network", rejected, {hsize_t(rejected.size())});
        f.write_attribute("/", "ensemble_uses_identical_networks_only",
                          std::int64_t(ensemble && identical_only ? 1 : 0));
    }
    if (scene.system.kind == SystemKind::generate) {
        std::vector<std::int64_t> not_jammed(dphis.size(), 0);
        for (const auto& [e, no] : failed)
            if (no) not_jammed[dphi_index(entry_dphi[e])] += 1;
        f.write("/packings_failed_jamming", not_jammed, {hsize_t(not_jammed.size())});
    }
    // KPM groups: D(ω) and ⟨ω⟩ from each packing's moments (kpm.hpp); γ_ω against the
    // reference law's ⟨ω⟩ at the same Δφ, D(ω̄) on edges scaled by γ_ω.
    auto pointers = [&](const std::string& tag, std::size_t d) {
        std::vector<const KpmMoments*> out;
        for (const KpmMoments& k : moments[tag][d]) out.push_back(&k);
        return out;
    };
    auto kpm_gamma = [&](const std::string& tag, const std::string& ref, std::size_t d) {
        const auto a = pointers(tag, d), b = pointers(ref, d);
        return a.empty() || b.empty() ? nan : kpm_mean_frequency(a) / kpm_mean_frequency(b);
    };
    auto write_kpm_group = [&](h5::File& out, const std::string& dg, std::size_t d, const std::string& tag,
                               const std::string& ref) {
        const auto ks = pointers(tag, d);
        if (ks.empty()) return;
        out.write_attribute(dg, "method", scene.dos->method);
        out.write_attribute(dg, "moments", std::int64_t(scene.dos->moments));
        out.write_attribute(dg, "probes", std::int64_t(scene.dos->probes));
        out.write_attribute(dg, "packings", std::int64_t(ks.size()));
        out.write_attribute(dg, "mean_frequency", kpm_mean_frequency(ks));
        const std::size_t bins = scene.dos->bins;
        auto edges_to = [bins](double hi) {
            std::vector<double> e(bins + 1);
            for (std::size_t b = 0; b <= bins; ++b) e[b] = hi * double(b) / double(bins);
            return e;
        };
        const double hi = kpm_omega_limit(ks);
        const KpmDensity dd = kpm_density(ks, edges_to(hi));
        std::vector<double> centers(bins);
        for (std::size_t b = 0; b < bins; ++b) centers[b] = 0.5 * (dd.edges[b] + dd.edges[b + 1]);
        out.write(dg + "/dos_omega", centers, {hsize_t(bins)}, h5md::unit::frequency);
        out.write(dg + "/dos_density", dd.density, {hsize_t(bins)}, h5md::unit::per_frequency);
        out.write(dg + "/dos_density_error", dd.error, {hsize_t(bins)}, h5md::unit::per_frequency);
        out.write_attribute(dg, "resolution", dd.resolution);
        out.write_attribute(dg, "zero_weight", dd.zero_weight);
        const double gw = kpm_gamma(tag, ref, d);
        if (scene.dos->scaled && std::isfinite(gw) && gw > 0) {
            // D(ω̄) = γ D(γ ω̄): bins of ω̄ over [0, hi/γ] are the ω bins [0, hi] relabelled.
            std::vector<double> sc(bins), sd(bins);
            for (std::size_t b = 0; b < bins; ++b) sc[b] = centers[b] / gw, sd[b] = dd.density[b] * gw;
            out.write(dg + "/dos_scaled_omega", sc, {hsize_t(bins)}, h5md::unit::dimensionless);
            out.write(dg + "/dos_scaled_density", sd, {hsize_t(bins)}, h5md::unit::dimensionless);
            out.write_attribute(dg, "gamma_omega", gw);
        }
    };
    for (const PairLaw& law : laws) {
        const std::string tag = law_tag(law), g = "/laws/" + tag;
        f.make_group(g);
        f.write_attribute(g, "alpha", law.alpha);
        f.write_attribute(g, "sides", to_string(law.sides));
        for (std::size_t d = 0; d < dphis.size(); ++d) {
            const std::string dg = g + "/dphi" + std::to_string(d);
            f.make_group(dg);
            f.write_attribute(dg, "delta_phi", dphis[d]);
            if (kpm) write_kpm_group(f, dg, d, tag, reference_tag(law));
            const auto& sets = freq[tag][d];
            if (!sets.empty()) {
                std::vector<double> all;
                for (const auto& s : sets) all.insert(all.end(), s.begin(), s.end());
                f.write(dg + "/frequencies", all, {hsize_t(all.size())}, h5md::unit::frequency);
                f.write_attribute(dg, "packings", std::int64_t(sets.size()));
                f.write_attribute(dg, "mean_frequency", ensemble_mean(sets));
                if (scene.dos) {
                    double hi = 0;
                    for (double w : all) hi = std::max(hi, w);
                    const BinnedDensity b = ensemble_density(sets, scene.dos->bins, 0.0, hi * (1 + 1e-12));
                    f.write(dg + "/dos_omega", b.centers(), {hsize_t(b.bins())}, h5md::unit::frequency);
                    f.write(dg + "/dos_density", b.density, {hsize_t(b.bins())}, h5md::unit::per_frequency);
                    const auto& ref = freq[reference_tag(law)][d];
                    if (scene.dos->scaled && !ref.empty()) {
                        const double gw = law_ratio(sets, ref);
                        const auto sc = scaled(sets, gw);
                        double shi = 0;
                        for (const auto& s : sc)
                            for (double w : s) shi = std::max(shi, w);
                        const BinnedDensity bs = ensemble_density(sc, scene.dos->bins, 0.0, shi * (1 + 1e-12));
                        f.write(dg + "/dos_scaled_omega", bs.centers(), {hsize_t(bs.bins())},
                                h5md::unit::dimensionless);
                        f.write(dg + "/dos_scaled_density", bs.density, {hsize_t(bs.bins())},
                                h5md::unit::dimensionless);
                        f.write_attribute(dg, "gamma_omega", gw);
                    }
                }
            }
            const auto& fs = force[tag][d];
            if (!fs.empty()) {
                f.write_attribute(dg, "mean_force", ensemble_mean(fs));
                if (scene.force_distribution) {
                    const BinnedDensity b = ensemble_density(normalized_by_set_mean(fs), scene.force_distribution->bins,
                                                             0.0, scene.force_distribution->max);
                    f.write(dg + "/force_x", b.centers(), {hsize_t(b.bins())}, h5md::unit::dimensionless);
                    f.write(dg + "/force_density", b.density, {hsize_t(b.bins())}, h5md::unit::dimensionless);
                }
            }
        }
    }
    if (scene.gamma) {
        for (const PairLaw& law : laws) {
            const std::string tag = law_tag(law), ref = reference_tag(law);
            if (tag == ref) continue;
            std::vector<double> go, gf;
            for (std::size_t d = 0; d < dphis.size(); ++d) {
                go.push_back(kpm                                            ? kpm_gamma(tag, ref, d)
                             : freq[tag][d].empty() || freq[ref][d].empty() ? nan
                                                                            : law_ratio(freq[tag][d], freq[ref][d]));
                gf.push_back(force[tag][d].empty() || force[ref][d].empty() ? nan
                                                                            : law_ratio(force[tag][d], force[ref][d]));
            }
            const std::string g = "/gamma/" + tag;
            f.make_group(g);
            f.write_attribute(g, "reference", ref);
            f.write(g + "/delta_phi", dphis, {hsize_t(dphis.size())}, h5md::unit::dimensionless);
            f.write(g + "/gamma_omega", go, {hsize_t(go.size())}, h5md::unit::dimensionless);
            f.write(g + "/gamma_force", gf, {hsize_t(gf.size())}, h5md::unit::dimensionless);
        }
    }
    std::vector<std::string> peak_groups;  // every /.../peaks/<run> written, for readers (jamvib run --json)
    for (int which = 0; which < 2; ++which) {
        const auto& req = which == 0 ? scene.vibrate : scene.sweep;
        if (!req) continue;
        std::map<std::string, std::vector<MdRecord>> groups;
        std::map<std::string, const Spectrum*> group_modes;
        std::map<std::string, SearchResult> searches;
        for (std::size_t i : st.inputs) {
            const Stage& s = plan.stages[i];
            if ((s.kind != Stage::Kind::md && s.kind != Stage::Kind::energy_search) || s.is_sweep != (which == 1))
                continue;
            if (failed[s.packing_index]) continue;
            const std::string g = std::string(which ? "/sweep/" : "/vibrate/") + law_tag(s.law) + "/packing"
                                  + std::to_string(s.packing_index);
            if (s.kind == Stage::Kind::energy_search) {
                searches[g] = read_search(s.cache_path);
                continue;
            }
            groups[g].push_back(read_md(s.cache_path));
            group_modes[g] = &modes_of[law_tag(s.law)][s.packing_index];
        }
        for (auto& [g, runs] : groups) {
            const auto it = searches.find(g);
            write_md_group(f, g, runs, *group_modes[g], *req, scene.peaks,
                           it == searches.end() ? std::nullopt : std::optional<SearchResult>(it->second), peak_groups);
        }
    }
    for (std::size_t i : st.inputs) {
        const Stage& s = plan.stages[i];
        if (s.kind != Stage::Kind::force_map) continue;
        const h5::File m = h5::File::open_read(s.cache_path);
        ForceMap map;
        map.x = m.read_double("/force_map/x");
        map.y = m.read_double("/force_map/y");
        map.force_magnitude = m.read_double("/force_map/force_magnitude");
        for (std::int64_t c : m.read_int64("/force_map/contacts")) map.contacts.push_back(std::int8_t(c));
        const auto eq = m.read_double("/force_map/equilibrium");
        map.equilibrium = {eq[0], eq[1]};
        map.fixed_position = m.read_double("/force_map/fixed_position");
        map.contact_distance = m.read_attribute_double("/force_map", "contact_distance");
        write_force_map(f, map, "/force_map/" + law_tag(s.law));
        f.write_attribute("/force_map/" + law_tag(s.law), "compression", scene.system.compression);
    }
    // [validate]: each packing's comparison as validate --random -o writes it.
    for (std::size_t i : st.inputs) {
        const Stage& s = plan.stages[i];
        if (s.kind != Stage::Kind::dos_validation) continue;
        const h5::File v = h5::File::open_read(s.cache_path);
        f.copy_from(v, "/dos_validation",
                    "/validation/" + law_tag(s.law) + "/packing_" + std::to_string(s.packing_index));
    }
    if (!peak_groups.empty()) f.write_attribute("/", "peak_groups", peak_groups);
    f.write_attribute("/", "jamvib_key", st.key);
    f.close();
    out.commit();
}

}  // namespace

namespace {

// The folders a run creates (output, cache and its parts), so that a run that fails removes
// those it made and left empty, and leaves no skeleton behind.
class CreatedFolders {
public:
    void make(const std::filesystem::path& dir) {
        std::vector<std::filesystem::path> missing;
        std::error_code ec;
        for (auto p = dir; !p.empty() && !std::filesystem::exists(p, ec); p = p.parent_path()) {
            missing.push_back(p);
            if (p == p.parent_path()) break;
        }
        std::filesystem::create_directories(dir, ec);
        if (ec) input_error("scene: cannot create the folder " + dir.string() + ": " + ec.message());
        for (auto& p : missing) created_.push_back(p);  // deepest first
    }
    void remove_empty() const {
        for (const auto& p : created_) {
            std::error_code ec;
            if (std::filesystem::is_directory(p, ec) && std::filesystem::is_empty(p, ec))
                std::filesystem::remove(p, ec);
        }
    }

private:
    std::vector<std::filesystem::path> created_;
};

RunReport run_stages(const Scene& scene, Plan& plan, const RunOptions& opt);

}  // namespace

RunReport run_plan(const Scene& scene, Plan& plan, const RunOptions& opt) {
    CreatedFolders folders;
    const int rank = world_rank();
    try {
        // Rank 0 makes the folders (and so knows which it made); the others learn whether it could.
        std::exception_ptr failed;
        if (rank == 0) {
            try {
                for (const char* sub : {"packings", "modes", "md", "maps"})
                    folders.make(std::filesystem::path(plan.cache_dir) / sub);
            } catch (...) {
                failed = std::current_exception();
            }
        }
        throw_if_any_rank_failed(failed);
        return run_stages(scene, plan, opt);
    } catch (...) {
        // Every rank has left the stages (the failure was agreed): rank 0 tidies up. The
        // subfolders are listed before their parents, so a folder emptied just before is
        // removed too.
        if (rank == 0) folders.remove_empty();
        throw;
    }
}

namespace {

// content_hash of the figure script's text ("" if unreadable: the stage then runs and fails
// with the script's own message).
std::string plot_script_stamp(const std::string& plot_dir) {
    std::ifstream in(plot_dir + "/jamvib_plot.py", std::ios::binary);
    if (!in) return {};
    std::ostringstream text;
    text << in.rdbuf();
    return content_hash(text.str());
}

RunReport run_stages(const Scene& scene, Plan& plan, const RunOptions& opt) {
    const auto t0 = std::chrono::steady_clock::now();
    RunReport report;
    // Every rank has planned (and so read the cache state) before any rank writes to it.
    barrier();
    const std::size_t total = plan.stages.size();
    // Independent stages spread over MPI ranks: a stage's level is one more than the deepest
    // of its inputs; the uncached stages of one level are dealt round-robin (the first of a
    // level to rank 0, so single stages such as assemble and figures run there), every rank
    // waits at the end of the level, and results pass between ranks through the cache files.
    const int rank = world_rank(), ranks = world_size();
    std::vector<std::size_t> level(total, 0);
    std::size_t levels = 0;
    for (std::size_t i = 0; i < total; ++i) {
        for (std::size_t k : plan.stages[i].inputs) level[i] = std::max(level[i], level[k] + 1);
        levels = std::max(levels, level[i] + 1);
    }
    // The figures stamp also names the plot script's contents: a changed script redraws
    // figures whose data are cached (the plan, being pure, knows no script).
    const std::string script_stamp = opt.plot_dir.empty() ? std::string() : plot_script_stamp(opt.plot_dir);
    for (Stage& s : plan.stages)
        if (s.kind == Stage::Kind::figures && s.cached && !script_stamp.empty()) {
            std::ifstream in(s.cache_path);
            std::string key, script;
            in >> key >> script;
            s.cached = script == script_stamp;
        }
    const AccuracySettings& acc = accuracy_settings(plan.accuracy.level);
    MinimizeOptions minimize_options;
    minimize_options.relative_force_tolerance = acc.relative_force_tolerance;
    std::vector<int> owner(total, 0);
    {
        std::vector<std::size_t> dealt(levels, 0);
        for (std::size_t i = 0; i < total; ++i)
            if (!plan.stages[i].cached) owner[i] = int(dealt[level[i]]++ % std::size_t(ranks));
    }
    std::vector<std::size_t> order(total);
    for (std::size_t i = 0; i < total; ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return level[a] < level[b]; });
    // A stage that fails on one rank must stop every rank at the next level boundary, not
    // leave the others waiting there.
    std::exception_ptr failure;
    auto synchronize = [&]() {
        if (ranks <= 1) {
            if (failure) std::rethrow_exception(failure);
            return;
        }
        throw_if_any_rank_failed(failure);  // every rank reports the stage's own message
    };
    // The first level that writes the result file or the figures (levels: none).
    std::size_t result_level = levels;
    for (std::size_t i = 0; i < total; ++i) {
        const Stage::Kind kind = plan.stages[i].kind;
        if (!plan.stages[i].cached && (kind == Stage::Kind::assemble || kind == Stage::Kind::figures))
            result_level = std::min(result_level, level[i]);
    }
    for (std::size_t pos = 0; pos < total; ++pos) {
        const std::size_t i = order[pos];
        if (ranks > 1 && pos > 0 && level[i] != level[order[pos - 1]]) {
            synchronize();
            for (std::size_t k = 0; k < pos; ++k) plan.stages[order[k]].cached = true;  // done on some rank
        }
        if (level[i] == result_level && opt.before_results && (pos == 0 || level[order[pos - 1]] != result_level)) {
            synchronize();  // no stage failed on any rank: every rank calls it together
            opt.before_results();
        }
        Stage& s = plan.stages[i];
        if (s.cached) {
            ++report.stages_cached;
            continue;
        }
        if (owner[i] != rank || failure) continue;
        if (opt.progress) opt.progress(i, total, s.label);
        try {
            auto input_path = [&](std::size_t k) { return plan.stages[s.inputs[k]].cache_path; };
            if (s.kind != Stage::Kind::assemble && s.kind != Stage::Kind::figures) {
                std::string upstream;
                for (std::size_t k = 0; k < s.inputs.size() && upstream.empty(); ++k)
                    upstream = failure_of(input_path(k));
                if (!upstream.empty()) {
                    write_failure(s.cache_path, s.key, upstream);
                    s.cached = true;
                    ++report.stages_run;
                    continue;
                }
            }
            switch (s.kind) {
                case Stage::Kind::packing: {
                    Packing p;
                    if (!s.source_file.empty()) {
                        p = read_packing(s.source_file);
                        if (p.parameters.alpha != s.law.alpha) {
                            bool same = false;
                            p = reminimize_with_law(p, s.law, &same, minimize_options);
                        }
                    } else {
                        JammingOptions o;
                        o.n = scene.system.n;
                        o.delta_phi = s.delta_phi;
                        o.alpha = s.law.alpha;
                        o.seed = s.seed;
                        o.diameter_ratio = scene.system.diameter_ratio;
                        o.delta_phi_tolerance = acc.delta_phi_tolerance;
                        o.minimize = minimize_options;
                        try {
                            p = make_jammed_packing(o);
                            if (acc.extended_precision) refine_extended(p, PairLaw{s.law.alpha, Sides::single, 1.0});
                        } catch (const Error& e) {
                            // Ensembles replace the seed by a spare one (see write_failure).
                            const bool ensemble = scene.dos || scene.force_distribution || scene.gamma;
                            if (e.kind() != ErrorKind::numerical || !ensemble) throw;
                            write_failure(s.cache_path, s.key, e.what());
                            ++report.seeds_failed;
                            break;
                        }
                    }
                    write_packing(s.cache_path, p);
                    break;
                }
                case Stage::Kind::reminimize: {
                    bool same = false;
                    Packing p = reminimize_with_law(read_packing(input_path(0)), s.law, &same, minimize_options);
                    if (acc.extended_precision) refine_extended(p, PairLaw{s.law.alpha, Sides::single, 1.0});
                    write_packing(s.cache_path, p);
                    break;
                }
                case Stage::Kind::three_disk: {
                    ThreeDiskOptions o;
                    o.bond_angles_deg = scene.system.angles;
                    o.compression = scene.system.compression;
                    o.alpha = s.law.alpha;
                    o.sides = s.law.sides;
                    write_packing(s.cache_path, make_three_disk(o));
                    break;
                }
                case Stage::Kind::modes: {
                    const Packing p = read_packing(input_path(0));
                    if (scene.dos && scene.dos->method != "exact") {  // the packing on this rank alone
                        KpmOptions ko;
                        ko.method = scene.dos->method == "slq" ? StochasticDosMethod::slq : StochasticDosMethod::kpm;
                        ko.moments = scene.dos->moments;
                        ko.probes = scene.dos->probes;
                        ko.distributed = false;
                        write_kpm_moments(s.cache_path, stochastic_dos(p, s.law, ko));
                        break;
                    }
                    SpectrumRequest rq;
                    rq.vectors = s.vectors;
                    rq.solver = SolverKind::dense;
                    const Spectrum sp = dense_spectrum(p, s.law, rq);
                    ModeFileMetadata meta;
                    meta.packing = input_path(0);
                    meta.alpha = s.law.alpha;
                    meta.sides = s.law.sides;
                    write_modes(s.cache_path, sp, meta);
                    break;
                }
                case Stage::Kind::md: {
                    const Packing p = read_packing(input_path(0));
                    const Spectrum sp = read_modes(input_path(1));
                    const SceneMd& req = s.is_sweep ? *scene.sweep : *scene.vibrate;
                    Perturbation pert;
                    pert.kind = perturbation_kind(req.perturbation);
                    pert.mode = req.mode;
                    pert.energy_per_particle = s.energy;
                    if (s.search_target >= 0) {
                        const Stage& search = plan.stages[s.inputs.back()];
                        pert.energy_per_particle =
                            searched_energies(search.cache_path, search.key, std::size_t(s.search_target) + 1).back();
                        JAMVIB_VERIFY(std::isfinite(pert.energy_per_particle),
                                      scene.path + ": the energy search '" + search.label + "' found no energy for "
                                          + short_num(100 * req.missing_contacts[std::size_t(s.search_target)])
                                          + "% contacts missing");
                    }
                    pert.seed = req.seed;
                    if (pert.kind == PerturbationKind::mode)
                        JAMVIB_VERIFY(req.mode <= sp.size(), scene.path + ": mode " + std::to_string(req.mode)
                                                                 + " does not exist (the packing has "
                                                                 + std::to_string(sp.size()) + " non-trivial modes)");
                    MdOptions mo = md_options(s.law, req, acc);
                    mo.observe.vacf = s.vacf;
                    mo.observe.covariance = s.covariance;
                    mo.observe.contacts = s.contacts;
                    write_md(s.cache_path, s.key, run_vibration(p, sp, pert, mo));
                    break;
                }
                case Stage::Kind::energy_search: {
                    const Packing p = read_packing(input_path(0));
                    const Spectrum sp = read_modes(input_path(1));
                    const SceneMd& req = s.is_sweep ? *scene.sweep : *scene.vibrate;
                    std::vector<MdRecord> grid;
                    for (std::size_t k = 2; k < s.inputs.size(); ++k) grid.push_back(read_md(input_path(k)));
                    write_search(s.cache_path, s.key, energy_search(p, sp, s.law, req, grid, acc));
                    break;
                }
                case Stage::Kind::force_map: {
                    const Packing p = read_packing(input_path(0));
                    const double hw =
                        scene.force_map->half_width > 0 ? scene.force_map->half_width : 3.0 * scene.system.compression;
                    write_force_map(s.cache_path,
                                    three_disk_force_map(p, s.law, scene.force_map->grid, scene.force_map->grid, hw));
                    break;
                }
                case Stage::Kind::dos_validation: {
                    const Packing p = read_packing(input_path(0));
                    const SceneValidate& v = *scene.validate;
                    KpmOptions ko;
                    ko.method = v.method == "slq" ? StochasticDosMethod::slq : StochasticDosMethod::kpm;
                    ko.moments = v.moments;
                    ko.probes = v.probes;
                    ko.distributed = false;  // the packing on this rank alone
                    const HarmonicDos h = harmonic_dos(p, s.law, v.bins, ko);
                    // A random kick needs omega_1 (t1) and omega_max (dt) only: never a dense spectrum.
                    VibrationSpectrumRequest rq;
                    rq.kind = PerturbationKind::random;
                    rq.dense_rows = 0;
                    const Spectrum sp = vibration_spectrum(p, s.law, rq);
                    DosValidationOptions o;
                    o.perturbation.kind = PerturbationKind::random;
                    o.perturbation.seed = v.seed;
                    o.md.law = s.law;
                    o.energies = v.energies;
                    o.distribute = false;
                    const double omega_max = sp.complete() ? sp.frequencies.back() : std::sqrt(sp.k_max);
                    const DosRunLength run = dos_comparison_run(h, sp.frequencies.front(),
                                                                o.md.dt_fraction * 2.0 * std::numbers::pi / omega_max);
                    o.md.steps = run.steps;
                    o.md.segment_periods = run.segment_periods;
                    const DosValidationResult r = validate_dos(p, sp, h, o);
                    write_dos_validation(
                        s.cache_path,
                        DosValidationRecord{input_path(0), s.law, p.size(), p.mobile_count(), v.seed, o.tolerances}, h,
                        r);
                    break;
                }
                case Stage::Kind::assemble:
                    assemble(scene, plan, s);
                    report.outputs.push_back(plan.result_path);
                    break;
                case Stage::Kind::figures: {
                    if (opt.plot_dir.empty()) {
                        ++report.stages_cached;
                        continue;  // no scripts found: the result file is still complete
                    }
                    std::string fmts;
                    for (const auto& x : scene.output.formats) fmts += (fmts.empty() ? "" : ",") + x;
                    const std::string prefix = (std::filesystem::path(plan.output_dir) / scene.name).string();
                    // An argument vector, not a shell command: an output directory named
                    // "o'; touch X" is a directory name, never code.
                    const std::vector<std::string> argv{opt.python,       opt.plot_dir + "/jamvib_plot.py",
                                                        plan.result_path, prefix,
                                                        "--figure",       scene.output.figure,
                                                        "--formats",      fmts};
                    const detail::ProcessResult pr = detail::run_process(argv);
                    if (!pr.started)
                        throw Error(ErrorKind::external,
                                    "figures: cannot run " + detail::quoted_command(argv) + ": " + pr.error);
                    if (pr.status != 0)
                        throw Error(ErrorKind::external, "figures: " + detail::quoted_command(argv)
                                                             + " failed with status " + std::to_string(pr.status));
                    std::ofstream(s.cache_path) << s.key << "\n" << script_stamp << "\n";
                    for (const auto& x : figure_files(plan, scene)) report.outputs.push_back(x);
                    break;
                }
            }
            s.cached = true;
            ++report.stages_run;
        } catch (...) {
            if (ranks <= 1) throw;
            failure = std::current_exception();
        }
    }
    synchronize();
    if (report.outputs.empty()) report.outputs.push_back(plan.result_path);
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

}  // namespace

}  // namespace jamvib
