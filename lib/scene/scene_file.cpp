// Scene files: strict TOML reading (every key known, every type and range checked, every
// message "FILE:LINE:COLUMN: [table] key: what").
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>

#include "jamvib/error.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/scene.hpp"

namespace jamvib {
namespace {

std::string where(const std::string& source, const toml::source_region& r) {
    return source + ":" + std::to_string(r.begin.line) + ":" + std::to_string(r.begin.column) + ": ";
}

// Reads one table; remembers which keys were read so that finish() can reject the rest.
class TableReader {
public:
    /// \p over: the matching [full.NAME] table whose keys take precedence (or null).
    TableReader(const toml::table& t, std::string source, std::string name, const toml::table* over = nullptr)
        : t_(t), over_(over), source_(std::move(source)), name_(std::move(name)) {}

    [[noreturn]] void fail(const toml::node& n, const std::string& key, const std::string& what) const {
        input_error(where(source_, n.source()) + "[" + name_ + "] " + key + ": " + what);
    }
    [[noreturn]] void fail_table(const std::string& what) const {
        input_error(where(source_, t_.source()) + "[" + name_ + "] " + what);
    }
    const toml::node* node(const std::string& key) {
        allowed_.insert(key);
        if (over_ && over_->get(key)) return over_->get(key);
        return t_.get(key);
    }
    bool has(const std::string& key) const { return t_.contains(key) || (over_ && over_->contains(key)); }

    double number(const std::string& key, double def, double lo, double hi, bool lo_open = false) {
        const toml::node* n = node(key);
        if (!n) return def;
        return check_number(*n, key, lo, hi, lo_open);
    }
    double check_number(const toml::node& n, const std::string& key, double lo, double hi, bool lo_open) const {
        double v;
        if (auto i = n.as_integer()) v = double(i->get());
        else if (auto f = n.as_floating_point()) v = f->get();
        else fail(n, key, std::string("expected a number, got ") + type_name(n));
        if (!std::isfinite(v) || v < lo || v > hi || (lo_open && v == lo))
            fail(n, key,
                 "value " + format_number(v) + " out of range " + (lo_open ? "(" : "[") + format_number(lo) + ", "
                     + format_number(hi) + "]");
        return v;
    }
    std::int64_t integer(const std::string& key, std::int64_t def, std::int64_t lo, std::int64_t hi) {
        const toml::node* n = node(key);
        if (!n) return def;
        auto i = n->as_integer();
        if (!i) fail(*n, key, std::string("expected an integer, got ") + type_name(*n));
        if (i->get() < lo || i->get() > hi)
            fail(*n, key,
                 "value " + std::to_string(i->get()) + " out of range [" + std::to_string(lo) + ", "
                     + std::to_string(hi) + "]");
        return i->get();
    }
    bool boolean(const std::string& key, bool def) {
        const toml::node* n = node(key);
        if (!n) return def;
        auto b = n->as_boolean();
        if (!b) fail(*n, key, std::string("expected true or false, got ") + type_name(*n));
        return b->get();
    }
    std::string string(const std::string& key, const std::string& def, const std::vector<std::string>& choices = {}) {
        const toml::node* n = node(key);
        if (!n) return def;
        return check_string(*n, key, choices);
    }
    std::string check_string(const toml::node& n, const std::string& key,
                             const std::vector<std::string>& choices) const {
        auto s = n.as_string();
        if (!s) fail(n, key, std::string("expected a string, got ") + type_name(n));
        if (!choices.empty()) {
            bool ok = false;
            std::string list;
            for (const auto& c : choices)
                ok = ok || c == s->get(), list += (list.empty() ? "" : ", ") + ("'" + c + "'");
            if (!ok) fail(n, key, "'" + s->get() + "' is not one of " + list);
        }
        return s->get();
    }
    const toml::array* array(const std::string& key, std::size_t min_size, std::size_t max_size) {
        const toml::node* n = node(key);
        if (!n) return nullptr;
        auto a = n->as_array();
        if (!a) fail(*n, key, std::string("expected an array, got ") + type_name(*n));
        if (a->size() < min_size || a->size() > max_size)
            fail(*n, key,
                 "expected " + std::to_string(min_size) + " to " + std::to_string(max_size) + " entries, got "
                     + std::to_string(a->size()));
        return a;
    }
    std::vector<double> numbers(const std::string& key, std::vector<double> def, double lo, double hi,
                                std::size_t min_size = 1, std::size_t max_size = 1000, bool lo_open = false) {
        const toml::array* a = array(key, min_size, max_size);
        if (!a) return def;
        std::vector<double> v;
        for (const toml::node& e : *a) v.push_back(check_number(e, key, lo, hi, lo_open));
        return v;
    }
    std::vector<std::string> strings(const std::string& key, std::vector<std::string> def,
                                     const std::vector<std::string>& choices, std::size_t min_size = 1,
                                     std::size_t max_size = 1000) {
        const toml::array* a = array(key, min_size, max_size);
        if (!a) return def;
        std::vector<std::string> v;
        for (const toml::node& e : *a) v.push_back(check_string(e, key, choices));
        return v;
    }
    void finish() const {
        check_keys(t_);
        if (over_) check_keys(*over_);
    }
    void check_keys(const toml::table& t) const {
        for (const auto& [k, v] : t) {
            const std::string key(k.str());
            if (!allowed_.count(key)) {
                std::string known;
                for (const auto& a : allowed_) known += (known.empty() ? "" : ", ") + a;
                input_error(where(source_, k.source()) + "[" + name_ + "] unknown key '" + key + "' (known: " + known
                            + ")");
            }
        }
    }
    static const char* type_name(const toml::node& n) {
        switch (n.type()) {
            case toml::node_type::string:
                return "a string";
            case toml::node_type::integer:
                return "an integer";
            case toml::node_type::floating_point:
                return "a floating-point number";
            case toml::node_type::boolean:
                return "a boolean";
            case toml::node_type::array:
                return "an array";
            case toml::node_type::table:
                return "a table";
            default:
                return "a date/time";
        }
    }

private:
    const toml::table& t_;
    const toml::table* over_;
    std::string source_, name_;
    std::set<std::string> allowed_;
};

const std::vector<std::string> observers{"vacf", "covariance", "contacts"};

SceneMd read_md(TableReader& r) {
    SceneMd m;
    m.perturbation = r.string("perturbation", m.perturbation, {"mode", "all", "random"});
    m.mode = std::size_t(r.integer("mode", std::int64_t(m.mode), 1, 1'000'000));
    m.observe = r.strings("observe", m.observe, observers, 1, 3);
    m.periods_given = r.has("periods");
    m.segment_given = r.has("segment_periods");
    m.periods = r.number("periods", m.periods, 1.0, 1e6);
    m.segment_periods = r.number("segment_periods", m.segment_periods, 1.0, 1e6);
    m.seed = std::uint64_t(r.integer("seed", 1, 0, INT64_MAX));
    return m;
}

Scene build(const toml::table& root, const toml::table* full, const std::string& source, const std::string& directory) {
    Scene s;
    TableReader top(root, source, "top level");
    // A table of the scene and its [full.NAME] overrides (kept apart so that every value keeps
    // its own line for messages).
    std::map<const toml::table*, const toml::table*> overrides;
    auto table = [&](const std::string& key) -> const toml::table* {
        const toml::node* n = root.get(key);
        top.node(key);
        const toml::node* o = full && key != "full" ? full->get(key) : nullptr;
        if (o && !o->is_table())
            top.fail(*o, "full." + key, std::string("expected a table, got ") + TableReader::type_name(*o));
        if (n && !n->is_table()) top.fail(*n, key, std::string("expected a table, got ") + TableReader::type_name(*n));
        if (!n && !o) return nullptr;
        if (!n) return o->as_table();
        if (o) overrides[n->as_table()] = o->as_table();
        return n->as_table();
    };
    auto over = [&](const toml::table* t) -> const toml::table* {
        auto it = overrides.find(t);
        return it == overrides.end() ? nullptr : it->second;
    };
    const toml::table* scene = table("scene");
    if (!scene) input_error(source + ":1:1: missing table [scene] (with name = \"...\")");
    {
        TableReader r(*scene, source, "scene", over(scene));
        if (!r.has("name")) r.fail_table("missing key 'name'");
        s.name = r.string("name", "");
        const toml::node* n = over(scene) && over(scene)->get("name") ? over(scene)->get("name") : scene->get("name");
        // The name becomes a file and folder name (NAME.h5, jamvib-out/NAME): a plain name,
        // never "..", a hidden file or a path.
        if (s.name.empty() || s.name.size() > 64
            || s.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.")
                   != std::string::npos
            || s.name.front() == '.' || s.name.find("..") != std::string::npos)
            r.fail(*n, "name", "'" + s.name + "' must be 1-64 characters of letters, digits, '_', '-', '.', not starting "
                               "with '.' and without '..'");
        s.description = r.string("description", "");
        r.finish();
    }
    const toml::table* system = table("system");
    if (!system) input_error(source + ":1:1: missing table [system]");
    {
        TableReader r(*system, source, "system", over(system));
        if (!r.has("kind")) r.fail_table("missing key 'kind' (\"generate\", \"files\" or \"three-disk\")");
        const std::string kind = r.string("kind", "", {"generate", "files", "three-disk"});
        s.system.kind = kind == "generate" ? SystemKind::generate
                        : kind == "files"  ? SystemKind::files
                                           : SystemKind::three_disk;
        if (s.system.kind == SystemKind::generate) {
            s.system.n = std::size_t(r.integer("n", 32, 4, 1'000'000));
            s.system.delta_phi = r.numbers("delta_phi", s.system.delta_phi, 1e-9, 0.2, 1, 64);
            s.system.count = std::size_t(r.integer("count", 1, 1, 100'000));
            s.system.first_seed = std::uint64_t(r.integer("first_seed", 1, 0, INT64_MAX / 2));
            s.system.spare_seeds = std::size_t(r.integer("spare_seeds", 0, 0, 100'000));
            s.system.diameter_ratio = r.number("diameter_ratio", 1.4, 1.0, 10.0);
        } else if (s.system.kind == SystemKind::files) {
            if (!r.has("files")) r.fail_table("missing key 'files' (packing files, relative to the scene file)");
            for (const std::string& f : r.strings("files", {}, {}, 1, 100'000)) {
                if (f.find('\0') != std::string::npos)
                    r.fail(*r.node("files"), "files",
                           "packing file name '" + f.substr(0, f.find('\0')) + "\\u0000...' contains a NUL");
                std::filesystem::path p(f);
                if (p.is_relative()) p = std::filesystem::path(directory) / p;
                p = p.lexically_normal();
                // The planner hashes every byte: a device or a FIFO would never end. The
                // error_code forms, because a name too long for the system is an input error.
                std::error_code ec;
                if (!std::filesystem::exists(p, ec))
                    r.fail(*r.node("files"), "files", "packing file '" + p.string() + "' does not exist");
                if (!std::filesystem::is_regular_file(p, ec))
                    r.fail(*r.node("files"), "files", "packing file '" + p.string() + "' is not a regular file");
                s.system.files.push_back(p.string());
            }
        } else {
            const auto a = r.numbers("angles", {108.0, 115.2, 136.8}, 60.0, 180.0, 3, 3, true);
            s.system.angles = {a[0], a[1], a[2]};
            if (std::abs(a[0] + a[1] + a[2] - 360.0) > 1e-9 * 360.0)
                r.fail(*r.node("angles"), "angles", "bond angles must sum to 360 degrees");
            s.system.compression = r.number("compression", 1e-4, 0.0, 0.1, true);
        }
        r.finish();
    }
    if (const toml::table* law = table("law")) {
        TableReader r(*law, source, "law", over(law));
        s.laws.alpha = r.numbers("alpha", s.laws.alpha, 0.0, 10.0, 1, 8, true);
        for (std::size_t i = 0; i < s.laws.alpha.size(); ++i)
            for (std::size_t j = 0; j < i; ++j)
                if (s.laws.alpha[i] == s.laws.alpha[j])
                    r.fail(*r.node("alpha"), "alpha", "value " + format_number(s.laws.alpha[i]) + " is listed twice");
        s.laws.sides.clear();
        for (const std::string& side : r.strings("sides", {"single"}, {"single", "double"}, 1, 2)) {
            const Sides parsed = parse_sides(side, "sides");
            for (Sides known : s.laws.sides)
                if (known == parsed) r.fail(*r.node("sides"), "sides", "'" + side + "' is listed twice");
            s.laws.sides.push_back(parsed);
        }
        s.laws.identical_networks = r.string("networks", "identical", {"identical", "all"}) == "identical";
        r.finish();
    }
    if (s.system.kind == SystemKind::three_disk && !root.get("law") && !(full && full->get("law")))
        s.laws.alpha = {1.5};
    if (const toml::table* t = table("modes")) {
        TableReader r(*t, source, "modes", over(t));
        r.finish();
        s.modes_requested = true;
    }
    if (const toml::table* t = table("dos")) {
        TableReader r(*t, source, "dos", over(t));
        SceneDos d;
        d.bins = std::size_t(r.integer("bins", 40, 2, 100'000));
        d.scaled = r.boolean("scaled", true);
        d.method = r.string("method", "exact", {"exact", "kpm", "slq"});
        d.moments = std::size_t(r.integer("moments", KpmOptions{}.moments, 2, 1'000'000));
        if (d.moments % 2)
            input_error(where(source, t->source()) + "[dos] moments must be even, got " + std::to_string(d.moments));
        d.probes = std::size_t(r.integer("probes", 16, 1, 100'000));
        r.finish();
        s.dos = d;
    }
    if (const toml::table* t = table("force_distribution")) {
        TableReader r(*t, source, "force_distribution", over(t));
        SceneForceDistribution d;
        d.bins = std::size_t(r.integer("bins", 40, 2, 100'000));
        d.max = r.number("max", 4.0, 0.0, 1e3, true);
        r.finish();
        s.force_distribution = d;
    }
    if (const toml::table* t = table("gamma")) {
        TableReader r(*t, source, "gamma", over(t));
        r.finish();
        s.gamma = true;
    }
    if (const toml::table* t = table("vibrate")) {
        TableReader r(*t, source, "vibrate", over(t));
        SceneMd m = read_md(r);
        if (!r.has("energies") && !r.has("missing_contacts"))
            r.fail_table(
                "missing key 'energies' (E/N values) or 'missing_contacts' (fractions of MS contacts "
                "missing, energies solved by bisection)");
        if (r.has("energies") && r.has("missing_contacts"))
            r.fail(*r.node("missing_contacts"), "missing_contacts",
                   "cannot be given with 'energies' (the energies are solved from it)");
        if (r.has("energies")) m.energies = r.numbers("energies", {}, 0.0, 1.0, 1, 1000, true);
        // Near 1 every contact is open (a gas), where the fraction no longer rises with E.
        else m.missing_contacts = r.numbers("missing_contacts", {}, 0.0, 0.95, 1, 16);
        r.finish();
        s.vibrate = m;
    }
    if (const toml::table* t = table("sweep")) {
        TableReader r(*t, source, "sweep", over(t));
        SceneMd m = read_md(r);
        const double lo = r.number("energy_min", 1e-14, 0.0, 1.0, true);
        const double hi = r.number("energy_max", 1e-6, 0.0, 1.0, true);
        const auto points = r.integer("points", 16, 2, 10'000);
        if (!(hi > lo))
            r.fail(r.node("energy_max") ? *r.node("energy_max") : *t, "energy_max", "must be larger than energy_min");
        for (std::int64_t k = 0; k < points; ++k)
            m.energies.push_back(lo * std::pow(hi / lo, double(k) / double(points - 1)));
        r.finish();
        s.sweep = m;
    }
    if (const toml::table* t = table("validate")) {
        TableReader r(*t, source, "validate", over(t));
        SceneValidate v;
        v.energies = r.numbers("energies", v.energies, 0.0, 1.0, 1, 1000, true);
        v.bins = std::size_t(r.integer("bins", std::int64_t(v.bins), 2, 10'000));
        v.method = r.string("method", v.method, {"kpm", "slq"});
        v.moments = std::size_t(r.integer("moments", std::int64_t(v.moments), 2, 1'000'000));
        if (v.moments % 2)
            input_error(where(source, t->source()) + "[validate] moments must be even, got "
                        + std::to_string(v.moments));
        v.probes = std::size_t(r.integer("probes", std::int64_t(v.probes), 1, 100'000));
        v.seed = std::uint64_t(r.integer("seed", 1, 0, INT64_MAX));
        r.finish();
        s.validate = v;
    }
    if (const toml::table* t = table("force_map")) {
        TableReader r(*t, source, "force_map", over(t));
        SceneForceMap f;
        f.grid = std::size_t(r.integer("grid", 201, 2, 4000));
        f.half_width = r.number("half_width", 0.0, 0.0, 1.0);
        r.finish();
        if (s.system.kind != SystemKind::three_disk)
            input_error(where(source, t->source()) + "[force_map] needs [system] kind = \"three-disk\"");
        s.force_map = f;
    }
    if (const toml::table* t = table("peaks")) {
        TableReader r(*t, source, "peaks", over(t));
        ScenePeaks p;
        p.tolerance = r.number("tolerance", p.tolerance, 0.0, 100.0, true);
        p.max_shift = r.number("max_shift", p.max_shift, 0.0, 1.0, true);
        p.max_harmonic = int(r.integer("max_harmonic", p.max_harmonic, 1, 32));
        p.max_beat_order = int(r.integer("max_beat_order", p.max_beat_order, 0, 32));
        p.min_prominence = r.number("min_prominence", p.min_prominence, 0.0, 20.0);
        r.finish();
        s.peaks = p;
    }
    if (const toml::table* t = table("output")) {
        TableReader r(*t, source, "output", over(t));
        s.output.figure =
            r.string("figure", "auto", {"auto", "fig1", "fig2", "fig3", "fig4", "fig5", "fig6", "validation"});
        s.output.figures = r.boolean("figures", true);
        s.output.formats = r.strings("formats", s.output.formats, {"png", "pdf", "svg"}, 1, 3);
        r.finish();
    }
    if (const toml::table* t = table("accuracy")) {
        TableReader r(*t, source, "accuracy", over(t));
        SceneAccuracy acc;
        if (r.has("preset")) acc.preset = parse_accuracy(r.string("preset", "default", {"fast", "default", "paper"}));
        if (r.has("target")) {
            const toml::node* n = r.node("target");
            double v = 0;
            if (auto i = n->as_integer()) v = double(i->get());
            else if (auto f = n->as_floating_point()) v = f->get();
            else r.fail(*n, "target", std::string("expected a number, got ") + TableReader::type_name(*n));
            // TOML writes nan and inf; a relative error must be finite and > 0.
            if (!std::isfinite(v) || v <= 0)
                r.fail(*n, "target", "expected a relative error > 0, got " + format_number(v));
            if (v >= 1) r.fail(*n, "target", "a relative error of " + format_number(v) + " (>= 1) asks for nothing");
            acc.target = v;
        }
        r.finish();  // an unknown key first: it may be a misspelt preset or target
        if (acc.preset && std::isfinite(acc.target))
            r.fail_table("give preset or target, not both (a target picks the preset)");
        if (!acc.preset && !std::isfinite(acc.target)) r.fail_table("expected preset = \"...\" or target = NUMBER");
        s.accuracy = acc;
    }
    table("full");  // validated by the caller
    top.finish();
    // KPM computes no eigenpairs: nothing else in the scene may need them.
    if (s.dos && s.dos->method != "exact" && (s.vibrate || s.sweep || s.modes_requested))
        input_error(source + ":1:1: [dos] method = \"" + s.dos->method + "\" computes no modes, but [vibrate], [sweep] or [modes] "
                             "needs them: use method = \"exact\" or a separate scene");
    // [validate] runs its own kicks and D(omega) estimate: a scene of its own.
    if (s.validate
        && (s.vibrate || s.sweep || s.dos || s.modes_requested || s.force_map || s.peaks || s.gamma
            || s.force_distribution))
        input_error(source + ":1:1: [validate] is a scene of its own: it cannot be combined with [vibrate], [sweep], "
                             "[dos], [modes], [gamma], [force_distribution], [force_map] or [peaks]");
    // Its MD length and D(omega) estimate follow bins, moments and probes, which no preset sets.
    if (s.validate && s.accuracy)
        input_error(source + ":1:1: [accuracy] does not apply to [validate]: its accuracy is set by [validate] "
                             "bins, moments and probes");
    if (s.validate && s.system.kind == SystemKind::three_disk)
        input_error(source + ":1:1: [validate] needs a packing (system kind \"generate\" or \"files\"), not the "
                             "three-disk model");
    if (s.peaks && !(s.vibrate || s.sweep))
        input_error(source + ":1:1: [peaks] needs a [vibrate] or [sweep] table (peaks are found in D(omega^v))");
    for (const auto* md : {&s.vibrate, &s.sweep}) {
        if (!*md) continue;
        bool vacf = false;
        for (const auto& o : (*md)->observe) vacf = vacf || o == "vacf";
        if (s.peaks && !vacf) input_error(source + ":1:1: [peaks] needs observe to include \"vacf\"");
    }
    return s;
}

}  // namespace

std::vector<PairLaw> Scene::law_list() const {
    std::vector<PairLaw> out;
    for (double a : laws.alpha)
        for (Sides s : laws.sides) out.push_back(PairLaw{a, s, 1.0});
    return out;
}

Scene parse_scene(const std::string& text, const std::string& source, const std::string& directory, bool full) {
    toml::table root;
    try {
        root = toml::parse(text, source);
    } catch (const toml::parse_error& e) {
        input_error(where(source, e.source()) + "TOML syntax error: " + std::string(e.description()));
    }
    if (const toml::node* f = root.get("full"); f && !f->is_table())
        input_error(where(source, f->source()) + "[top level] full: expected a table of overrides");
    // The overrides are checked with the same rules whether or not they are used, so a
    // typo in [full] is found by the quick run; so is a [full.NAME] for a table that does
    // not exist or a plain value directly under [full].
    const toml::table* f = root["full"].as_table();
    if (f) {
        static const std::set<std::string> tables{
            "scene",    "system",    "law",   "modes",  "dos",     "force_distribution", "gamma", "vibrate", "sweep",
            "validate", "force_map", "peaks", "output", "accuracy"};
        for (const auto& [k, v] : *f) {
            const std::string key(k.str());
            if (!tables.count(key)) {
                std::string known;
                for (const auto& t : tables) known += (known.empty() ? "" : ", ") + t;
                input_error(where(source, k.source()) + "[full] unknown table '" + key + "' (known: " + known + ")");
            }
            if (!v.is_table())
                input_error(where(source, k.source()) + "[full] " + key + ": expected a table [full." + key + "], got "
                            + TableReader::type_name(v));
        }
    }
    Scene with_full = build(root, f, source, directory);
    Scene out = full ? std::move(with_full) : build(root, nullptr, source, directory);
    out.full = full;
    out.path = source;
    out.directory = directory;
    return out;
}

Scene read_scene(const std::string& path, bool full) {
    std::error_code ec;
    JAMVIB_VERIFY(!std::filesystem::is_directory(path, ec), "scene: '" + path + "' is a directory, not a scene file");
    std::ifstream in(path, std::ios::binary);
    JAMVIB_VERIFY(in.good(), "scene: cannot open '" + path + "'");
    std::stringstream ss;
    ss << in.rdbuf();
    const std::filesystem::path p(path);
    std::string dir = p.parent_path().string();
    if (dir.empty()) dir = ".";
    return parse_scene(ss.str(), path, dir, full);
}

}  // namespace jamvib
