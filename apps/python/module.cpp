// The extension jamvib._jamvib: a thin pybind11 layer over the public C++ API. Every number
// comes from the library; this file converts arguments, arrays and errors, and releases the
// GIL while the library works. The package's __init__.py adds what needs other Python
// packages (scipy.sparse for the Hessian).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "jamvib/jamvib.hpp"

namespace py = pybind11;
using namespace jamvib;

namespace {

// ---------------------------------------------------------------- errors
// jamvib::Error becomes jamvib.Error; by kind also a ValueError (input) or RuntimeError.
PyObject* error_base = nullptr;
PyObject* error_types[4] = {nullptr, nullptr, nullptr, nullptr};  // indexed by ErrorKind

PyObject* make_error_type(py::module_& m, const char* name, const char* kind, PyObject* builtin, const char* doc) {
    const std::string qualified = std::string("jamvib.") + name;
    PyObject* bases = PyTuple_Pack(2, error_base, builtin);
    PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases, nullptr);
    Py_DECREF(bases);
    if (!type) throw py::error_already_set();
    PyObject_SetAttrString(type, "kind", py::str(kind).ptr());
    m.add_object(name, py::handle(type));
    return type;
}

void register_errors(py::module_& m) {
    error_base = PyErr_NewExceptionWithDoc(
        "jamvib.Error",
        "An error of the jamvib library; the message names the offending file, dataset, argument or "
        "value. Subclasses by kind: InputError (also a ValueError), NumericalError, ExternalError and "
        "InternalError (also RuntimeErrors). The class attribute `kind` names the kind.",
        PyExc_Exception, nullptr);
    if (!error_base) throw py::error_already_set();
    m.add_object("Error", py::handle(error_base));
    error_types[int(ErrorKind::input)] =
        make_error_type(m, "InputError", "input", PyExc_ValueError, "Bad input: a file, dataset, argument or value.");
    error_types[int(ErrorKind::numerical)] = make_error_type(m, "NumericalError", "numerical", PyExc_RuntimeError,
                                                             "A computation did not converge or reach its tolerance.");
    error_types[int(ErrorKind::external)] = make_error_type(m, "ExternalError", "external", PyExc_RuntimeError,
                                                            "A failure of PETSc, SLEPc, HDF5, MPI or the system.");
    error_types[int(ErrorKind::internal)] =
        make_error_type(m, "InternalError", "internal", PyExc_RuntimeError, "An internal invariant of jamvib failed.");
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const Error& e) {
            PyErr_SetString(error_types[int(e.kind())], e.what());
        }
    });
}

// ---------------------------------------------------------------- arrays
// A read-only numpy view of memory owned by \p owner (a Python object holding the C++ data):
// the view keeps the owner alive, and nothing in the binding resizes the data it views.
template <class T>
py::array_t<T> view(const T* data, std::vector<py::ssize_t> shape, py::handle owner) {
    py::array_t<T> a(shape, data, owner);
    py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return a;
}

template <class T>
py::array_t<T> vector_view(const std::vector<T>& v, py::handle owner) {
    return view(v.data(), {py::ssize_t(v.size())}, owner);
}

py::array_t<bool> flags_copy(const std::vector<std::int8_t>& flags, std::size_t n) {
    py::array_t<bool> a(static_cast<py::ssize_t>(n));
    auto w = a.mutable_unchecked<1>();
    for (std::size_t i = 0; i < n; ++i) w(py::ssize_t(i)) = flags.size() == n && flags[i] != 0;
    return a;
}

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A float64 array of shape (rows, cols) (cols = 0: 1-D of length rows), copied out; an
// input error names the argument and the shape it got.
std::vector<double> take_array(const DoubleArray& a, const std::string& what, py::ssize_t rows, py::ssize_t cols) {
    const bool ok =
        cols == 0 ? a.ndim() == 1 && a.shape(0) == rows : a.ndim() == 2 && a.shape(0) == rows && a.shape(1) == cols;
    if (!ok) {
        std::string got = "(";
        for (py::ssize_t d = 0; d < a.ndim(); ++d) got += (d ? ", " : "") + std::to_string(a.shape(d));
        got += a.ndim() == 1 ? ",)" : ")";
        const std::string want = cols == 0 ? "(" + std::to_string(rows) + ",)"
                                           : "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
        input_error(what + ": expected shape " + want + ", got " + got);
    }
    return std::vector<double>(a.data(), a.data() + a.size());
}

// ---------------------------------------------------------------- shared arguments
// The law of a packing file unless overridden, as the CLI's --alpha and --sides.
PairLaw law_for(const Packing& p, std::optional<double> alpha, std::optional<std::string> sides) {
    PairLaw law{alpha ? *alpha : p.parameters.alpha, sides ? parse_sides(*sides, "sides") : p.parameters.sides, 1.0};
    if (!(std::isfinite(law.alpha) && law.alpha > 0))
        input_error("alpha: expected a positive exponent, got " + format_number(law.alpha));
    law.validate();
    return law;
}

ObserverSelection observers(const py::object& observe) {
    if (py::isinstance<py::str>(observe)) return ObserverSelection::parse(observe.cast<std::string>(), "observe");
    std::string text;
    for (const py::handle item : observe) {
        if (!py::isinstance<py::str>(item))
            input_error("observe: expected names (vacf, covariance, contacts), got " + std::string(py::repr(item)));
        text += (text.empty() ? "" : ",") + item.cast<std::string>();
    }
    return ObserverSelection::parse(text.empty() ? "none" : text, "observe");
}

// The perturbation flags of vibrate and validate: exactly one of mode, all_modes, random.
Perturbation perturbation(std::optional<std::size_t> mode, bool all_modes, bool random, std::uint64_t seed,
                          const char* command) {
    const int chosen = int(mode.has_value()) + int(all_modes) + int(random);
    JAMVIB_VERIFY(chosen == 1, std::string(command) + ": choose one of mode=L, all_modes=True"
                                   + (std::string(command) == "vibrate" ? ", random=True" : ""));
    Perturbation p;
    p.kind = mode ? PerturbationKind::mode : all_modes ? PerturbationKind::all_modes : PerturbationKind::random;
    if (mode)
        JAMVIB_VERIFY(*mode >= 1, std::string(command) + ": mode must be at least 1, got " + std::to_string(*mode));
    p.mode = mode ? *mode : 1;
    p.seed = seed;
    return p;
}

MdOptions md_options(const Packing& p, std::optional<double> alpha, std::optional<std::string> sides, double periods,
                     std::optional<std::size_t> steps, double dt_fraction, double segment_periods, double skin) {
    MdOptions o;
    o.law = law_for(p, alpha, std::move(sides));
    JAMVIB_VERIFY(std::isfinite(periods) && periods > 0,
                  "periods: expected a positive number, got " + format_number(periods));
    JAMVIB_VERIFY(!steps || *steps >= 1, "steps: expected at least 1");
    JAMVIB_VERIFY(std::isfinite(dt_fraction) && dt_fraction > 0,
                  "dt_fraction: expected a positive number, got " + format_number(dt_fraction));
    JAMVIB_VERIFY(std::isfinite(segment_periods) && segment_periods > 0,
                  "segment_periods: expected a positive number, got " + format_number(segment_periods));
    JAMVIB_VERIFY(std::isfinite(skin) && skin >= 0, "skin: expected a number >= 0, got " + format_number(skin));
    o.periods = periods;
    o.steps = steps ? *steps : 0;
    o.dt_fraction = dt_fraction;
    o.segment_periods = segment_periods;
    o.skin = skin;
    return o;
}

void check_mode(const Perturbation& pert, const Spectrum& s, const char* command) {
    JAMVIB_VERIFY(
        s.size() > 0,
        std::string(command) + ": the packing has no non-trivial modes (all disks rattlers or fixed, or N <= 3)");
    JAMVIB_VERIFY(pert.kind != PerturbationKind::mode || pert.mode <= s.size(),
                  std::string(command) + ": mode " + std::to_string(pert.mode) + " is outside 1.."
                      + std::to_string(s.size()) + " (the non-trivial modes of the packing)");
}

// The interpreter's jamvib::Session (PETSc/SLEPc lifetime), opened by the first spectrum and closed at
// exit.
std::unique_ptr<Session>& session() {
    static std::unique_ptr<Session> s;
    return s;
}

// PETSc/SLEPc and the dense solver's BLAS thread setting are process-wide, so eigen-solves
// from several Python threads run one at a time. Taken only while the GIL is released
// (after gil_scoped_release, so it is dropped before the GIL is taken back): a thread
// waiting here never holds the GIL.
std::mutex& solver_mutex() {
    static std::mutex m;
    return m;
}

// Opens the jamvib::Session unless PETSc is initialized already; call with solver_mutex held.
void ensure_session() {
    if (Session::active()) return;
    session() = std::make_unique<Session>();
}

// ---------------------------------------------------------------- results held by Python
struct Vibration {
    MdResult result;
    Spectrum spectrum;
    double omega_mode = std::nan("");
    double weight_at_mode = std::nan("");
};

struct Validation {
    LinearResponseResult result;
    Perturbation perturbation;
    PairLaw law;
};

template <class F>
py::array_t<double> column(const std::vector<HarmonicComparison>& rows, F f) {
    py::array_t<double> a(static_cast<py::ssize_t>(rows.size()));
    auto w = a.mutable_unchecked<1>();
    for (std::size_t k = 0; k < rows.size(); ++k) w(py::ssize_t(k)) = f(rows[k]);
    return a;
}

std::string packing_repr(const Packing& p) {
    char b[256];
    std::snprintf(b, sizeof b, "<jamvib.Packing N=%zu phi=%.6f delta_phi=%s alpha=%g box=(%g, %g)%s>", p.size(),
                  p.packing_fraction(), format_number(p.parameters.delta_phi).c_str(), p.parameters.alpha,
                  p.box.edges[0], p.box.edges[1], p.box.periodic ? "" : " open");
    return b;
}

// The Packing class.
void bind_packing(py::module_& m) {
    py::class_<Packing>(m, "Packing",
                        "A disk packing: box, disks, reference contact network and how it was made.\n\n"
                        "Units: epsilon = 1, small-disk diameter 1, mass 1. The arrays are read-only views "
                        "into the packing (they keep it alive); copy them (numpy.array(p.positions)) to modify, "
                        "and build a new Packing from the copies.")
        .def(py::init([](const DoubleArray& positions, const DoubleArray& diameters, const DoubleArray& box,
                         std::optional<DoubleArray> masses, bool periodic, double alpha) {
                 JAMVIB_VERIFY(positions.ndim() == 2, "Packing: positions must have shape (N, 2)");
                 const py::ssize_t n = positions.shape(0);
                 Packing p;
                 p.position = take_array(positions, "Packing: positions", n, 2);
                 p.diameter = take_array(diameters, "Packing: diameters", n, 0);
                 const std::vector<double> edges = take_array(box, "Packing: box", 2, 0);
                 p.box.edges = {edges[0], edges[1]};
                 p.box.periodic = periodic;
                 if (masses) p.mass = take_array(*masses, "Packing: masses", n, 0);
                 p.parameters.alpha = alpha;
                 p.validate("Packing");
                 if (periodic) p.wrap_positions();
                 refresh_network(p);
                 return p;
             }),
             py::arg("positions"), py::arg("diameters"), py::arg("box"), py::kw_only(), py::arg("masses") = py::none(),
             py::arg("periodic") = true, py::arg("alpha") = 1.0,
             R"(A packing from arrays (copied).

Parameters
----------
positions : (N, 2) array
    Disk centres, small-disk diameters.
diameters : (N,) array
    Diameters (> 0; small disks 1).
box : (2,) array
    Box edge lengths; the lower corner is at the origin.
masses : (N,) array, optional
    Masses (default 1).
periodic : bool, default True
    Periodic box (positions are wrapped into it) or open box.
alpha : float, default 1.0
    Exponent of the law the packing is meant for (recorded in /parameters).

The contact network (pairs with r < sigma_ij) and the rattlers are found from the positions;
the positions are not minimized (jamvib.pack makes mechanically stable packings).)")
        .def_property_readonly(
            "positions",
            [](py::object self) {
                const Packing& p = self.cast<const Packing&>();
                return view(p.position.data(), {py::ssize_t(p.size()), 2}, self);
            },
            "(N, 2) float64, read-only: disk centres, in small-disk diameters.")
        .def_property_readonly(
            "diameters", [](py::object self) { return vector_view(self.cast<const Packing&>().diameter, self); },
            "(N,) float64, read-only: diameters (small disks 1).")
        .def_property_readonly(
            "masses", [](py::object self) { return vector_view(self.cast<const Packing&>().mass, self); },
            "(N,) float64, read-only: masses (1 unless set).")
        .def_property_readonly(
            "box",
            [](py::object self) {
                const Packing& p = self.cast<const Packing&>();
                return view(p.box.edges.data(), {2}, self);
            },
            "(2,) float64, read-only: box edge lengths (lower corner at the origin).")
        .def_property_readonly(
            "periodic", [](const Packing& p) { return p.box.periodic; }, "True for a periodic box.")
        .def_property_readonly(
            "rattlers", [](const Packing& p) { return flags_copy(p.rattler, p.size()); },
            "(N,) bool (a copy): disks removed as rattlers (fewer than 3 contacts, iteratively).")
        .def_property_readonly(
            "fixed", [](const Packing& p) { return flags_copy(p.fixed, p.size()); },
            "(N,) bool (a copy): immobile disks (walls); they carry no energy.")
        .def_property_readonly(
            "contacts",
            [](py::object self) {
                const Packing& p = self.cast<const Packing&>();
                return view(p.contacts.empty() ? nullptr : p.contacts.front().data(),
                            {py::ssize_t(p.contacts.size()), 2}, self);
            },
            "(C, 2) int64, read-only: the reference contact network, pairs i < j (0-based), rattlers included.")
        .def_property_readonly("n", &Packing::size, "Number of disks N.")
        .def("__len__", &Packing::size, "N.")
        .def_property_readonly("n_mobile", &Packing::mobile_count,
                               "Disks that are not fixed: the N of every energy per particle E/N.")
        .def_property_readonly("phi", &Packing::packing_fraction, "Packing fraction sum(pi sigma_i^2 / 4) / area.")
        .def_property_readonly(
            "phi_j", [](const Packing& p) { return p.parameters.phi_j; }, "Jamming onset phi_J (NaN if unknown).")
        .def_property_readonly(
            "delta_phi", [](const Packing& p) { return p.parameters.delta_phi; }, "phi - phi_J (NaN if unknown).")
        .def_property_readonly(
            "alpha", [](const Packing& p) { return p.parameters.alpha; },
            "Exponent of the law the packing is balanced for (1 linear, 1.5 Hertz).")
        .def_property_readonly(
            "sides", [](const Packing& p) { return to_string(p.parameters.sides); },
            "Sidedness the packing is balanced for: 'single' or 'double'.")
        .def_property_readonly(
            "seed", [](const Packing& p) { return p.parameters.seed; }, "Seed of its random initial state.")
        .def(
            "summary",
            [](const Packing& p, std::optional<double> alpha, std::optional<std::string> sides) {
                const PairLaw law = law_for(p, alpha, std::move(sides));
                const PackingSummary s = summarize(p, law);
                const std::size_t mobile = p.mobile_count();
                py::dict d;
                d["n"] = s.n;
                d["n_mobile"] = mobile;
                d["phi"] = s.phi;
                d["phi_j"] = s.phi_j;
                d["delta_phi"] = s.delta_phi;
                d["alpha"] = law.alpha;
                d["sides"] = to_string(law.sides);
                d["contacts"] = s.n_contacts;
                d["rattlers"] = s.n_rattlers;
                d["isostatic_contacts"] = s.isostatic_contacts;
                d["max_force_residual"] = s.max_force_residual;
                d["mean_contact_force"] = s.mean_contact_force;
                d["energy_per_particle"] = mobile ? s.energy / double(mobile) : 0.0;
                d["pressure"] = s.pressure;
                return d;
            },
            py::kw_only(), py::arg("alpha") = py::none(), py::arg("sides") = py::none(),
            "What `jamvib info` prints, under the packing's law unless alpha/sides are given: contacts "
            "between non-rattlers, rattlers, isostatic count 2N'-1, max_force_residual = max |sum F| / <F>, "
            "energy_per_particle = V/N per mobile disk (epsilon), pressure (epsilon / sigma_s^2).")
        .def(
            "write",
            [](const Packing& p, const std::string& path) {
                py::gil_scoped_release release;
                write_packing(path, p);
            },
            py::arg("path"),
            "Writes the packing as HDF5 (H5MD layout, data/README.md) through a temporary "
            "file renamed on success: a failed write leaves no partial file and never truncates an "
            "existing one.")
        .def("__repr__", &packing_repr);
}

// read_packing, pack, reminimize, forces and the Hessian's triplets.
void bind_packing_functions(py::module_& m) {
    m.def(
        "set_author", [](const std::string& name) { set_file_author(name, "set_author"); }, py::arg("name"),
        R"(Sets the author every file written from now on records (H5MD /h5md/author@name); "" restores
the default, the login name. InputError for control characters, a blank name or one above 256 bytes.)");
    m.def("author", &file_author, "The author the files written now record (H5MD /h5md/author@name).");
    m.def(
        "read_packing",
        [](const std::string& path) {
            py::gil_scoped_release release;
            return read_packing(path);
        },
        py::arg("path"),
        R"(Reads a packing file (HDF5, H5MD layout of data/README.md; the last frame of
time-dependent groups). Every array is validated; InputError names the file and dataset.)");

    m.def(
        "pack",
        [](std::size_t n, std::optional<double> delta_phi, std::optional<double> pressure, double alpha,
           std::uint64_t seed, double ratio, double polydispersity, bool extended_precision) {
            JAMVIB_VERIFY(!(delta_phi && pressure), "pack: give delta_phi or pressure, not both");
            JAMVIB_VERIFY(delta_phi || pressure, "pack: delta_phi or pressure is required");
            if (!(std::isfinite(alpha) && alpha > 0))
                input_error("pack: alpha must be a positive exponent, got " + format_number(alpha));
            JammingOptions o;
            o.n = n;
            o.delta_phi = delta_phi ? *delta_phi : o.delta_phi;
            o.alpha = alpha;
            o.seed = seed;
            o.diameter_ratio = ratio;
            o.polydispersity = polydispersity;
            py::gil_scoped_release release;
            Packing p = pressure ? make_packing_at_pressure(o, *pressure) : make_jammed_packing(o);
            if (extended_precision) refine_extended(p, PairLaw{p.parameters.alpha, Sides::single, 1.0});
            return p;
        },
        py::arg("n"), py::arg("delta_phi") = py::none(), py::kw_only(), py::arg("pressure") = py::none(),
        py::arg("alpha") = 1.0, py::arg("seed") = 1, py::arg("ratio") = 1.4, py::arg("polydispersity") = 0.0,
        py::arg("extended_precision") = false,
        R"(A mechanically stable packing, as `jamvib pack`. The GIL is released while it is made.

Parameters
----------
n : int
    Number of disks, 4 .. 5e7.
delta_phi : float, optional
    Target phi - phi_J, 1e-10 .. 0.2. Give this or `pressure`.
pressure : float, optional
    Instead of delta_phi: the virial pressure P, 0 < P <= 1 (epsilon / sigma_s^2); the box
    relaxes to it and phi_J, delta_phi are measured.
alpha : float, default 1.0
    Exponent of the single-sided law the packing is balanced for (1 linear, 1.5 Hertz).
seed : int, default 1
    Seed of the random initial positions.
ratio : float, default 1.4
    Large/small diameter of the 50/50 mixture (small disks have diameter 1).
polydispersity : float, default 0.0
    If > 0: diameters uniform in [1, 1 + value] instead of bidisperse.
extended_precision : bool, default False
    Refine with double-double positions (force balance below the double rounding floor).

Returns
-------
Packing
)");

    m.def(
        "reminimize",
        [](const Packing& p, double alpha) {
            PairLaw law{alpha, Sides::single, 1.0};
            law.validate();
            py::gil_scoped_release release;
            bool same = false;
            Packing q = reminimize_with_law(p, law, &same);
            return std::make_pair(std::move(q), same);
        },
        py::arg("packing"), py::arg("alpha"),
        R"(The packing re-minimized with the single-sided law of exponent `alpha` at the same phi
(`jamvib pack --from`).

Returns
-------
(Packing, bool)
    The new packing, and whether the contact network between non-rattlers stayed the same.
)");

    m.def(
        "forces",
        [](const Packing& p, std::optional<DoubleArray> positions, std::optional<double> alpha,
           std::optional<std::string> sides) {
            const PairLaw law = law_for(p, alpha, std::move(sides));
            std::vector<double> x =
                positions ? take_array(*positions, "forces: positions", py::ssize_t(p.size()), 2) : p.position;
            py::array_t<double> f({py::ssize_t(p.size()), py::ssize_t(2)});
            double* force = f.mutable_data();
            ForceEvaluation e;
            {
                py::gil_scoped_release release;
                ForceField field(p, law);
                e = field.compute(x.data(), force);
            }
            const std::size_t mobile = p.mobile_count();
            return std::make_pair(mobile ? e.energy / double(mobile) : 0.0, f);
        },
        py::arg("packing"), py::arg("positions") = py::none(), py::kw_only(), py::arg("alpha") = py::none(),
        py::arg("sides") = py::none(),
        R"(Potential energy and forces under the packing's law.

Parameters
----------
packing : Packing
positions : (N, 2) array, optional
    Where to evaluate (default: the packing's positions), small-disk diameters.
alpha, sides : optional
    The law (default: the packing's /parameters); sides is 'single' (every overlapping pair)
    or 'double' (the packing's reference contact network, attractive when stretched).

Returns
-------
(float, ndarray)
    V/N per mobile disk (epsilon), and the forces -dV/dx, shape (N, 2) (epsilon / sigma_s).
)");

    m.def(
        "_hessian_triplets",
        [](const Packing& p, std::optional<double> alpha, std::optional<std::string> sides, bool unstressed,
           bool mass_weighted) {
            const PairLaw law = law_for(p, alpha, std::move(sides));
            HessianOptions o;
            o.stressed = !unstressed;
            o.mass_weighted = mass_weighted;
            std::vector<Triplet> t;
            {
                py::gil_scoped_release release;
                t = hessian_triplets(p, law, o);
            }
            py::array_t<std::int64_t> rows(static_cast<py::ssize_t>(t.size())),
                cols(static_cast<py::ssize_t>(t.size()));
            py::array_t<double> values(static_cast<py::ssize_t>(t.size()));
            auto r = rows.mutable_unchecked<1>();
            auto c = cols.mutable_unchecked<1>();
            auto v = values.mutable_unchecked<1>();
            for (std::size_t k = 0; k < t.size(); ++k) {
                r(py::ssize_t(k)) = t[k].row;
                c(py::ssize_t(k)) = t[k].col;
                v(py::ssize_t(k)) = t[k].value;
            }
            return py::make_tuple(rows, cols, values, 2 * p.size());
        },
        py::arg("packing"), py::arg("alpha"), py::arg("sides"), py::arg("unstressed"), py::arg("mass_weighted"),
        "The Hessian as COO triplets (rows, cols, values, 2N); duplicates are to be summed (jamvib.hessian).");
}

// Spectrum and spectrum().
void bind_spectrum(py::module_& m) {
    py::class_<Spectrum>(m, "Spectrum",
                         "Eigenmodes of the dynamical matrix, numbered from 1 = the lowest non-trivial mode "
                         "(rattlers removed, the two rigid translations of a periodic box deflated). Arrays are "
                         "read-only views that keep the spectrum alive.")
        .def_property_readonly(
            "eigenvalues", [](py::object self) { return vector_view(self.cast<const Spectrum&>().eigenvalues, self); },
            "(K,) ascending eigenvalues k = omega^2 of the mass-weighted Hessian (epsilon / (m sigma_s^2)).")
        .def_property_readonly(
            "frequencies", [](py::object self) { return vector_view(self.cast<const Spectrum&>().frequencies, self); },
            "(K,) omega = sqrt(k) in sqrt(epsilon / (m sigma_s^2)) (negative k gives -sqrt|k|).")
        .def_property_readonly(
            "residuals", [](py::object self) { return vector_view(self.cast<const Spectrum&>().residuals, self); },
            "(K,) ||K v - k v|| for unit v.")
        .def_property_readonly(
            "participation",
            [](py::object self) { return vector_view(self.cast<const Spectrum&>().participation, self); },
            "(K,) participation ratio (sum |e_i|^2)^2 / (N sum |e_i|^4).")
        .def_property_readonly(
            "eigenvectors",
            [](py::object self) -> py::object {
                const Spectrum& s = self.cast<const Spectrum&>();
                if (s.eigenvectors.empty()) return py::none();
                return view(s.eigenvectors.data(), {py::ssize_t(s.size()), py::ssize_t(2 * s.n)}, self);
            },
            "(K, 2N) unit eigenvectors, interleaved x, y per disk (rattler entries 0); None unless vectors=True.")
        .def("__len__", &Spectrum::size, "Number of modes K.")
        .def_readonly("n", &Spectrum::n, "Disks in the packing.")
        .def_readonly("n_rattlers", &Spectrum::n_rattlers, "Rattlers removed (their entries are 0).")
        .def_readonly("n_zero_removed", &Spectrum::n_zero_removed,
                      "Rigid translations deflated (2 for a periodic box).")
        .def_readonly("n_zero_unexpected", &Spectrum::n_zero_unexpected,
                      "Further zero modes (|k| below zero_threshold): the packing is not rigid if > 0.")
        .def_readonly("n_negative", &Spectrum::n_negative, "Modes with k < -zero_threshold (not a minimum).")
        .def_readonly("n_dof", &Spectrum::n_dof, "Rows of the reduced matrix, 2 (N - rattlers - fixed).")
        .def_readonly("k_max", &Spectrum::k_max, "Largest eigenvalue (or an upper bound).")
        .def_readonly("zero_threshold", &Spectrum::zero_threshold,
                      "|k| below this counts as zero: 64 eps sqrt(nnz(K)) k_max.")
        .def_readonly("certified", &Spectrum::certified,
                      "True if no mode of the requested set can be missing (dense, slices, or an inertia count).")
        .def_readonly("inertia_below", &Spectrum::inertia_below,
                      "Eigenvalues of K (translations included) below inertia_shift by inertia; -1 if not counted.")
        .def_readonly("inertia_shift", &Spectrum::inertia_shift, "The shift of that count, just above the K-th k.")
        .def_readonly("residual_bound", &Spectrum::residual_bound,
                      "Every residual is at most this: 10 k_max max(tolerance, eps sqrt(rows)).")
        .def_readonly("solver", &Spectrum::solver, "Which solver ran: 'dense', 'shift-invert' or 'slicing'.")
        .def_readonly("seconds", &Spectrum::seconds, "Wall time of the solve, assembly included.")
        .def("__repr__", [](const Spectrum& s) {
            return "<jamvib.Spectrum " + std::to_string(s.size()) + " modes of N=" + std::to_string(s.n) + " ("
                   + s.solver + ")>";
        });

    m.def(
        "spectrum",
        [](const Packing& p, std::optional<std::size_t> lowest, std::optional<std::pair<double, double>> range,
           bool vectors, const std::string& solver, std::optional<double> alpha, std::optional<std::string> sides,
           bool unstressed, double tolerance) {
            JAMVIB_VERIFY(!(lowest && range), "spectrum: give at most one of lowest=K, range=(w1, w2)");
            SpectrumRequest r;
            r.solver = parse_solver(solver, "solver");
            r.vectors = vectors;
            r.hessian.stressed = !unstressed;
            JAMVIB_VERIFY(std::isfinite(tolerance) && tolerance > 0 && tolerance < 1,
                          "spectrum: tolerance must be in (0, 1), got " + format_number(tolerance));
            r.tolerance = tolerance;
            // This interpreter computes alone, also under mpirun.
            r.distributed = false;
            if (lowest) {
                JAMVIB_VERIFY(*lowest >= 1, "spectrum: lowest must be at least 1");
                r.which = SpectrumRequest::Which::lowest;
                r.count = *lowest;
            } else if (range) {
                JAMVIB_VERIFY(std::isfinite(range->first) && std::isfinite(range->second) && range->first >= 0
                                  && range->second > range->first,
                              "spectrum: range must be (w1, w2) with 0 <= w1 < w2, got (" + format_number(range->first)
                                  + ", " + format_number(range->second) + ")");
                r.which = SpectrumRequest::Which::range;
                r.omega_min = range->first;
                r.omega_max = range->second;
            }
            const PairLaw law = law_for(p, alpha, std::move(sides));
            py::gil_scoped_release release;
            const std::lock_guard<std::mutex> lock(solver_mutex());
            ensure_session();
            return compute_spectrum(p, law, r);
        },
        py::arg("packing"), py::kw_only(), py::arg("lowest") = py::none(), py::arg("range") = py::none(),
        py::arg("vectors") = false, py::arg("solver") = "auto", py::arg("alpha") = py::none(),
        py::arg("sides") = py::none(), py::arg("unstressed") = false, py::arg("tolerance") = 1e-12,
        R"(Eigenmodes of the packing's dynamical matrix, as `jamvib modes`. The solve runs in this
process alone (also under mpirun), with the GIL released.

Parameters
----------
packing : Packing
lowest : int, optional
    The lowest K non-trivial modes (sparse shift-and-invert above 2000 rows).
range : (float, float), optional
    Every mode with w1 <= omega <= w2. Default (neither): all non-trivial modes (dense LAPACK).
vectors : bool, default False
    Also compute the eigenvectors (Spectrum.eigenvectors, shape (K, 2N)).
solver : str, default 'auto'
    'auto', 'dense', 'slepc' (shift-invert) or 'slicing'.
alpha, sides : optional
    The law (default: the packing's).
unstressed : bool, default False
    Drop the tension term (V'/r)(I - nn) (the delta_phi -> 0 limit).
tolerance : float, default 1e-12
    Relative tolerance of the iterative solvers.

Returns
-------
Spectrum
    eigenvalues k = omega^2, frequencies omega in sqrt(epsilon / (m sigma_s^2)), residuals,
    participation, eigenvectors.
)");
}

// Vibration and vibrate().
void bind_vibrate(py::module_& m) {
    py::class_<Vibration>(m, "Vibration",
                          "What one constant-energy run measured (`jamvib vibrate`). Arrays are read-only views.")
        .def_property_readonly(
            "vacf_omega",
            [](py::object self) { return vector_view(self.cast<const Vibration&>().result.vacf_omega, self); },
            "(F,) angular frequencies of D(omega^v), sqrt(epsilon / (m sigma_s^2)).")
        .def_property_readonly(
            "vacf_density",
            [](py::object self) { return vector_view(self.cast<const Vibration&>().result.vacf_density, self); },
            "(F,) D(omega^v) from the velocity autocorrelation, sum D d(omega) = 1.")
        .def_property_readonly(
            "vacf_resolution", [](const Vibration& v) { return v.result.vacf_resolution; },
            "Native resolution 2 pi / (L ds) of one VACF segment.")
        .def_property_readonly(
            "vacf_segments", [](const Vibration& v) { return v.result.vacf_segments; },
            "Complete VACF segments averaged.")
        .def_property_readonly(
            "covariance_frequencies",
            [](py::object self) {
                return vector_view(self.cast<const Vibration&>().result.covariance_frequencies, self);
            },
            "(M,) omega^c_k = sqrt(T / c_k), ascending (NaN where c_k <= 0).")
        .def_property_readonly(
            "covariance_eigenvalues",
            [](py::object self) {
                return vector_view(self.cast<const Vibration&>().result.covariance_eigenvalues, self);
            },
            "(M,) eigenvalues c_k of the displacement covariance, descending.")
        .def_property_readonly(
            "mode_frequencies",
            [](py::object self) { return vector_view(self.cast<const Vibration&>().spectrum.frequencies, self); },
            "(K,) harmonic frequencies omega^d of the spectrum the run started from (all modes, or the lowest "
            "spectrum_modes).")
        .def_property_readonly(
            "omega_mode", [](const Vibration& v) { return v.omega_mode; },
            "omega of the perturbed mode (NaN unless mode=L).")
        .def_property_readonly(
            "weight_at_mode", [](const Vibration& v) { return v.weight_at_mode; },
            "Fraction of D(omega^v) within +-3 native bins of omega_mode (NaN unless mode=L with vacf).")
        .def_property_readonly(
            "contacts_initial", [](const Vibration& v) { return v.result.contacts_initial; },
            "Contacts between non-rattlers of the MS network.")
        .def_property_readonly(
            "contacts_mean", [](const Vibration& v) { return v.result.contacts_mean; },
            "Time-averaged contacts between non-rattlers.")
        .def_property_readonly(
            "contacts_missing_mean", [](const Vibration& v) { return v.result.contacts_missing_mean; },
            "Time-averaged number of MS-network contacts open.")
        .def_property_readonly(
            "contacts_min_reference", [](const Vibration& v) { return v.result.contacts_min_reference; },
            "Fewest MS-network contacts present at any sample.")
        .def_property_readonly(
            "contact_broken", [](const Vibration& v) { return v.result.contact_broken; },
            "Some MS contact was open at some sample.")
        .def_property_readonly(
            "energy_per_particle", [](const Vibration& v) { return v.result.perturbation.energy_per_particle; },
            "The perturbation energy E/N per mobile disk (epsilon).")
        .def_property_readonly(
            "n_mobile", [](const Vibration& v) { return v.result.mobile_disks; }, "The N of E/N.")
        .def_property_readonly(
            "energy_drift", [](const Vibration& v) { return v.result.energy.drift; },
            "Secular change of velocity Verlet's shadow energy over the run, relative to E.")
        .def_property_readonly(
            "energy_plain_drift", [](const Vibration& v) { return v.result.energy.plain_drift; },
            "The same fit for the plain energy K + V.")
        .def_property_readonly(
            "energy_fluctuation", [](const Vibration& v) { return v.result.energy.fluctuation; },
            "max |E(t) - E(0)| / E (the bounded oscillation of velocity Verlet).")
        .def_property_readonly(
            "mean_kinetic_energy_per_particle",
            [](const Vibration& v) {
                return v.result.mobile_disks ? v.result.energy.mean_kinetic / double(v.result.mobile_disks) : 0.0;
            },
            "Time-averaged kinetic energy over the observation window per mobile disk, K/N (epsilon).")
        .def_property_readonly(
            "kinetic_temperature", [](const Vibration& v) { return v.result.kinetic_temperature; },
            "2<K> / (2N' - 2), epsilon.")
        .def_property_readonly(
            "timestep", [](const Vibration& v) { return v.result.timestep; },
            "Velocity-Verlet step dt, sqrt(m sigma_s^2 / epsilon).")
        .def_property_readonly(
            "steps", [](const Vibration& v) { return v.result.steps; }, "Steps integrated.")
        .def_property_readonly(
            "omega_1", [](const Vibration& v) { return v.result.omega_1; }, "Lowest harmonic frequency.")
        .def_property_readonly(
            "omega_max", [](const Vibration& v) { return v.result.omega_max; }, "Highest harmonic frequency.")
        .def_property_readonly(
            "seconds", [](const Vibration& v) { return v.result.seconds; }, "Wall time of the run.")
        .def_property_readonly(
            "observers", [](const Vibration& v) { return v.result.observed.to_string(); },
            "The observers that ran, e.g. 'vacf,contacts'.")
        .def_property_readonly(
            "spectrum_complete", [](const Vibration& v) { return v.result.spectrum_complete; },
            "True if the run used every mode (dense); False: the lowest spectrum_modes only.")
        .def_property_readonly(
            "spectrum_modes", [](const Vibration& v) { return v.result.spectrum_modes; },
            "Modes of the spectrum the run used.")
        .def_property_readonly(
            "spectrum_solver", [](const Vibration& v) { return v.spectrum.solver; },
            "The solver of that spectrum: 'dense' or 'shift-invert'.");

    m.def(
        "vibrate",
        [](const Packing& p, std::optional<std::size_t> mode, bool all_modes, bool random, double energy,
           std::uint64_t seed, const py::object& observe, std::optional<double> alpha, std::optional<std::string> sides,
           double periods, std::optional<std::size_t> steps, double dt_fraction, double segment_periods, double skin,
           std::size_t dense_rows, std::size_t modes, std::optional<std::size_t> trajectory,
           std::optional<std::string> trajectory_file) {
            Perturbation pert = perturbation(mode, all_modes, random, seed, "vibrate");
            JAMVIB_VERIFY(trajectory.has_value() == trajectory_file.has_value(),
                          "vibrate: trajectory (the frame interval in steps) and trajectory_file go together");
            JAMVIB_VERIFY(!trajectory || *trajectory >= 1,
                          "vibrate: trajectory must be at least 1 step, got " + std::to_string(*trajectory));
            JAMVIB_VERIFY(std::isfinite(energy) && energy > 0,
                          "vibrate: energy must be a positive energy per mobile disk, got " + format_number(energy));
            pert.energy_per_particle = energy;
            MdOptions o = md_options(p, alpha, std::move(sides), periods, steps, dt_fraction, segment_periods, skin);
            o.observe = observers(observe);
            auto v = std::make_unique<Vibration>();
            {
                py::gil_scoped_release release;
                {
                    VibrationSpectrumRequest rq;
                    rq.kind = pert.kind;
                    rq.mode = pert.mode;
                    rq.covariance = o.observe.covariance;
                    rq.dense_rows = dense_rows;
                    rq.lowest = modes;
                    const std::lock_guard<std::mutex> lock(solver_mutex());
                    ensure_session();  // the lowest modes of a large packing are a shift-invert solve
                    v->spectrum = vibration_spectrum(p, o.law, rq);
                }
                check_mode(pert, v->spectrum, "vibrate");
                std::optional<TrajectoryFile> frames;
                if (trajectory) {
                    frames.emplace(*trajectory_file, p);
                    o.trajectory_every = *trajectory;
                    o.trajectory = [&](const TrajectoryFrame& f) { frames->append(f); };
                }
                v->result = run_vibration(p, v->spectrum, pert, o);
                if (frames) frames->commit();
            }
            if (pert.kind == PerturbationKind::mode) {
                v->omega_mode = v->spectrum.frequencies[pert.mode - 1];
                if (o.observe.vacf)
                    v->weight_at_mode = spectral_weight(v->result.vacf_omega, v->result.vacf_density, v->omega_mode,
                                                        3 * v->result.vacf_resolution);
            }
            return v;
        },
        py::arg("packing"), py::kw_only(), py::arg("mode") = py::none(), py::arg("all_modes") = false,
        py::arg("random") = false, py::arg("energy"), py::arg("seed") = 1,
        py::arg("observe") = std::vector<std::string>{"vacf", "covariance", "contacts"}, py::arg("alpha") = py::none(),
        py::arg("sides") = py::none(), py::arg("periods") = 64.0, py::arg("steps") = py::none(),
        py::arg("dt_fraction") = MdOptions{}.dt_fraction, py::arg("segment_periods") = MdOptions{}.segment_periods,
        py::arg("skin") = 0.0, py::arg("dense_rows") = VibrationSpectrumRequest{}.dense_rows, py::arg("modes") = 0,
        py::arg("trajectory") = py::none(), py::arg("trajectory_file") = py::none(),
        R"(Perturbs the MS packing and integrates at constant energy, as `jamvib vibrate`. The dense
spectrum and the run release the GIL.

Parameters
----------
packing : Packing
mode : int, optional
    Velocities along eigenmode L (1 = lowest non-trivial). One of mode, all_modes, random.
all_modes : bool, default False
    Equal superposition of all 2N'-2 non-trivial modes.
random : bool, default False
    Gaussian velocities with zero total momentum (stream keyed by seed and particle).
energy : float
    Perturbation energy E/N per mobile disk (epsilon; fixed disks are not counted). Required.
seed : int, default 1
    Seed of random=True.
observe : list of str or str, default ['vacf', 'covariance', 'contacts']
    Observers to run: any of 'vacf', 'covariance', 'contacts' (or a comma-separated string;
    'none' or [] for none). Energy conservation is always measured.
alpha, sides : optional
    The law (default: the packing's).
periods : float, default 64
    Observation window after t1 = 2 pi / omega_1, in units of t1.
steps : int, optional
    Total steps instead of periods.
dt_fraction : float, default 1/60
    Timestep as a fraction of the shortest harmonic period 2 pi / omega_max.
segment_periods : float, default 16
    VACF segment length in units of t1 (frequency resolution omega_1 / value).
skin : float, default 0
    Verlet skin of single-sided runs (0: 0.1 sigma_min).
dense_rows : int, default 6000
    Up to this many rows of K (2 x mobile non-rattlers) every mode is computed densely; above,
    only the lowest modes (shift-invert): the all-modes kick superposes them and the covariance
    is projected on them.
modes : int, default 0
    Above dense_rows: how many of the lowest modes (0: the kick's mode, >= 64 with covariance;
    128 for all_modes; 1, or 128 with covariance, for random).
trajectory : int, optional
    Also write the trajectory every this many steps (and at steps 0 and the last) to
    trajectory_file, an H5MD file with /particles/all/{position,velocity}/{value,step,time}
    (unwrapped positions; data/README.md, "Trajectories"), streamed frame by frame and renamed
    into place when the run ends. Both or neither.
trajectory_file : str, optional
    The trajectory's path.

Returns
-------
Vibration
    vacf_omega, vacf_density (sum D d(omega) = 1), covariance_frequencies, contacts_mean, ...,
    energy_drift, energy_fluctuation, kinetic_temperature, omega_mode.
)");
}

// Validation and validate().
void bind_validate(py::module_& m) {
    py::class_<Validation>(m, "Validation",
                           "The harmonic prediction against constant-energy runs over an E/N grid (`jamvib "
                           "validate`); one entry per energy in each array.")
        .def_property_readonly(
            "energy_per_particle",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.energy_per_particle; });
            },
            "(M,) E/N per mobile disk (epsilon).")
        .def_property_readonly(
            "kinetic_temperature",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.kinetic_temperature; });
            },
            "(M,) 2<K>/(2N' - 2) of each run, epsilon.")
        .def_property_readonly(
            "harmonic_weight",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.harmonic_weight; });
            },
            "(M,) criterion 1: fraction of D(omega^v) near the predicted frequencies.")
        .def_property_readonly(
            "peak_offset_bins",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.peak_offset_bins; });
            },
            "(M,) criterion 2: peak offset in native bins (inf: not measurable).")
        .def_property_readonly(
            "omega_c_error",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.omega_c_error; });
            },
            "(M,) criterion 3: |omega^c / omega^d - 1| (inf: not measurable).")
        .def_property_readonly(
            "overlap",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.overlap; });
            },
            "(M,) criterion 4: int min(D_v, D_d) d(omega).")
        .def_property_readonly(
            "contacts_mean",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.contacts_mean; });
            },
            "(M,) time-averaged contacts between non-rattlers.")
        .def_property_readonly(
            "contacts_missing_mean",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.contacts_missing_mean; });
            },
            "(M,) time-averaged MS-network contacts open.")
        .def_property_readonly(
            "contact_broken",
            [](const Validation& v) {
                py::array_t<bool> a(static_cast<py::ssize_t>(v.result.rows.size()));
                for (std::size_t k = 0; k < v.result.rows.size(); ++k)
                    a.mutable_at(py::ssize_t(k)) = v.result.rows[k].contact_broken;
                return a;
            },
            "(M,) criterion 5 failed: an MS contact opened.")
        .def_property_readonly(
            "energy_drift",
            [](const Validation& v) {
                return column(v.result.rows, [](const HarmonicComparison& r) { return r.energy_drift; });
            },
            "(M,) secular change of the shadow energy over each run, relative to E.")
        .def_property_readonly(
            "holds",
            [](const Validation& v) {
                py::array_t<bool> a(static_cast<py::ssize_t>(v.result.rows.size()));
                for (std::size_t k = 0; k < v.result.rows.size(); ++k)
                    a.mutable_at(py::ssize_t(k)) = v.result.rows[k].holds();
                return a;
            },
            "(M,) whether the harmonic prediction holds at each energy.")
        .def_property_readonly(
            "failures",
            [](const Validation& v) {
                std::vector<std::string> f;
                for (const HarmonicComparison& r : v.result.rows) f.push_back(r.failures());
                return f;
            },
            "The failed criteria per energy ('weight,peak,omega_c,overlap,contacts' subsets; '' if it holds).")
        .def_property_readonly(
            "holds_at_lowest_energy", [](const Validation& v) { return v.result.holds_at_lowest_energy; },
            "Whether the prediction holds at the first energy (`jamvib validate` exits 0 iff).")
        .def_property_readonly(
            "breakdown_energy_per_particle",
            [](const Validation& v) -> py::object {
                const auto& r = v.result;
                if (r.breakdown >= r.rows.size()) return py::none();
                return py::float_(r.rows[r.breakdown].energy_per_particle);
            },
            "The lowest E/N per mobile disk that fails (None if every energy holds).")
        .def_property_readonly(
            "last_harmonic_energy_per_particle",
            [](const Validation& v) -> py::object {
                const auto& r = v.result;
                if (r.breakdown == 0) return py::none();
                return py::float_(r.rows[r.breakdown - 1].energy_per_particle);
            },
            "The last E/N below the breakdown that holds (None if the lowest fails).")
        .def_property_readonly(
            "steps", [](const Validation& v) { return v.result.steps; }, "Steps per energy.")
        .def_property_readonly(
            "timestep", [](const Validation& v) { return v.result.timestep; }, "Velocity-Verlet step dt.")
        .def_property_readonly(
            "periods", [](const Validation& v) { return v.result.periods; },
            "Observation window in periods of omega_1.")
        .def_property_readonly(
            "seconds", [](const Validation& v) { return v.result.seconds; }, "Integration wall time, all energies.");

    m.def(
        "validate",
        [](const Packing& p, std::optional<std::size_t> mode, bool all_modes,
           std::optional<std::vector<double>> energies, std::optional<double> alpha, std::optional<std::string> sides,
           std::optional<double> periods, std::optional<std::size_t> steps, double dt_fraction, double segment_periods,
           double skin, std::size_t dense_rows, std::size_t modes) {
            if (!mode && !all_modes) mode = 1;
            LinearResponseOptions lr;
            lr.perturbation = perturbation(mode, all_modes, false, 1, "validate");
            lr.md = md_options(p, alpha, std::move(sides), periods ? *periods : 64.0, steps, dt_fraction,
                               segment_periods, skin);
            lr.energies = energies ? std::move(*energies) : log_grid(1e-16, 1e-6, 11);
            JAMVIB_VERIFY(!lr.energies.empty(), "validate: energies must not be empty");
            lr.distribute = false;
            auto v = std::make_unique<Validation>();
            v->perturbation = lr.perturbation;
            v->law = lr.md.law;
            py::gil_scoped_release release;
            Spectrum s;
            {
                VibrationSpectrumRequest rq;
                rq.kind = lr.perturbation.kind;
                rq.mode = lr.perturbation.mode;
                rq.covariance = true;  // criterion 3
                rq.dense_rows = dense_rows;
                rq.lowest = modes;
                const std::lock_guard<std::mutex> lock(solver_mutex());
                ensure_session();
                s = vibration_spectrum(p, lr.md.law, rq);
            }
            check_mode(lr.perturbation, s, "validate");
            if (all_modes && !periods) lr.md.periods = all_modes_periods(s);
            v->result = validate_linear_response(p, s, lr);
            return v;
        },
        py::arg("packing"), py::kw_only(), py::arg("mode") = py::none(), py::arg("all_modes") = false,
        py::arg("energies") = py::none(), py::arg("alpha") = py::none(), py::arg("sides") = py::none(),
        py::arg("periods") = py::none(), py::arg("steps") = py::none(),
        py::arg("dt_fraction") = MdOptions{}.dt_fraction, py::arg("segment_periods") = MdOptions{}.segment_periods,
        py::arg("skin") = 0.0, py::arg("dense_rows") = VibrationSpectrumRequest{}.dense_rows, py::arg("modes") = 0,
        R"(Compares the measured response with the harmonic prediction over a grid of energies, as
`jamvib validate` (criteria in include/jamvib/linear_response.hpp). The prediction holds at
an energy when D(omega^v) keeps >= 95 % of its weight within +-3 native bins of the predicted
frequencies, its peak lies within 1 bin, omega^c matches omega^d to 1 %, the overlap with the
windowed prediction is >= 0.90 and no MS contact opens. Runs in this process, with the GIL
released.

Parameters
----------
packing : Packing
mode : int, optional
    Perturb along eigenmode L (default 1 unless all_modes).
all_modes : bool, default False
    Perturb along the equal superposition of all modes.
energies : sequence of float, optional
    E/N per mobile disk (epsilon), ascending; default numpy.logspace(-16, -6, 11).
alpha, sides : optional
    The law (default: the packing's).
periods : float, optional
    Observation window in periods of omega_1 (default 64; all modes: 8 omega_1 / smallest gap,
    within [64, 2000]).
steps, dt_fraction, segment_periods, skin, dense_rows, modes :
    As in vibrate (the covariance is always observed: above dense_rows at least 64 modes).

Returns
-------
Validation
    Per energy: harmonic_weight, peak_offset_bins, omega_c_error, overlap, contact_broken, holds,
    failures; and breakdown_energy_per_particle, the lowest energy that fails (None if none).
)");
}

}  // namespace

PYBIND11_MODULE(_jamvib, m) {
    m.doc() = "jamvib: vibrations of jammed disk packings (C++ library bindings; use the package `jamvib`).";
    register_errors(m);
    m.attr("__version__") = version();
    bind_packing(m);
    bind_packing_functions(m);
    bind_spectrum(m);
    bind_vibrate(m);
    bind_validate(m);

    // PETSc/SLEPc (and MPI, if it opened it) are finalized at interpreter exit, after every
    // object that could still hold a PETSc handle is gone (none outlives a call).
    py::module_::import("atexit").attr("register")(py::cpp_function([] {
        py::gil_scoped_release release;
        const std::lock_guard<std::mutex> lock(solver_mutex());
        session().reset();
    }));
}
