"""The Python module against independent routes: the Hessian against central differences of
forces written here in numpy from the law, the spectrum against numpy.linalg.eigh of that
Hessian, files against a read-back, vibrate against the harmonic prediction and energy
conservation, and errors against the library's messages.

usage: python3 test_jamvib.py   (with the package jamvib on PYTHONPATH)
"""
import gc
import json
import os
import subprocess
import tempfile
import threading
import time
import unittest

import h5py
import numpy as np

import jamvib

PACKING = None  # N = 64 at delta_phi = 1e-3 (linear law), made once


def setUpModule():
    global PACKING
    PACKING = jamvib.pack(n=64, delta_phi=1e-3, seed=2, alpha=1.0)


def network_pairs(p):
    """Contacts of the reference network between non-rattlers."""
    c = np.asarray(p.contacts)
    r = p.rattlers
    keep = ~(r[c[:, 0]] | r[c[:, 1]])
    return c[keep]


def numpy_forces(p, x, alpha):
    """-dV/dx of the double-sided law on the non-rattler network, from the law itself:
    V = 1/(alpha+1) |1 - r/sigma|^(alpha+1), F along r_ij = |delta|^alpha sgn(delta) / sigma."""
    pairs = network_pairs(p)
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[i] - x[j]
    box = np.asarray(p.box)
    d -= box * np.round(d / box)
    r = np.linalg.norm(d, axis=1)
    sigma = 0.5 * (p.diameters[i] + p.diameters[j])
    delta = 1 - r / sigma
    f = np.abs(delta) ** alpha * np.sign(delta) / sigma
    fv = (f / r)[:, None] * d
    out = np.zeros_like(x)
    np.add.at(out, i, fv)
    np.add.at(out, j, -fv)
    return out


class Packings(unittest.TestCase):
    def test_arrays_have_the_documented_shapes_and_are_read_only(self):
        p = PACKING
        n = p.n
        self.assertEqual(p.positions.shape, (n, 2))
        self.assertEqual(p.diameters.shape, (n,))
        self.assertEqual(p.box.shape, (2,))
        self.assertEqual(p.rattlers.shape, (n,))
        self.assertEqual(p.rattlers.dtype, np.bool_)
        self.assertEqual(p.contacts.shape[1], 2)
        # Bidisperse 50/50 with ratio 1.4, small diameter 1.
        self.assertEqual(sorted(set(np.round(p.diameters, 12))), [1.0, 1.4])
        self.assertEqual(int(np.sum(p.diameters == 1.0)), n // 2)
        for a in (p.positions, p.diameters, p.box, p.contacts):
            with self.assertRaises(ValueError):
                a[0] = 0
        # phi from the arrays.
        phi = np.sum(np.pi * p.diameters**2 / 4) / np.prod(p.box)
        self.assertAlmostEqual(phi, p.phi, delta=1e-14)
        self.assertAlmostEqual(p.delta_phi, 1e-3, delta=1e-6)  # the protocol's 1e-3 relative tolerance

    def test_views_keep_their_packing_alive(self):
        x = jamvib.pack(n=16, delta_phi=1e-2, seed=5).positions
        expected = np.array(x)
        gc.collect()
        jamvib.pack(n=16, delta_phi=1e-2, seed=6)  # reuses freed memory if the view dangled
        np.testing.assert_array_equal(x, expected)

    def test_write_read_round_trip_is_exact(self):
        p = PACKING
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "q.h5")
            p.write(path)
            q = jamvib.read_packing(path)
            self.assertEqual(sorted(os.listdir(d)), ["q.h5"])  # no temporary left
        for name in ("positions", "diameters", "box", "rattlers", "contacts", "masses", "fixed"):
            np.testing.assert_array_equal(getattr(p, name), getattr(q, name), err_msg=name)
        for name in ("phi_j", "delta_phi", "alpha", "sides", "seed"):
            self.assertEqual(getattr(p, name), getattr(q, name), name)
        self.assertEqual(p.summary(), q.summary())

    def test_written_files_record_the_author_set_here(self):
        default = jamvib.author()
        self.assertTrue(default)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "a.h5")
            jamvib.set_author("Grace H.")
            try:
                PACKING.write(path)
            finally:
                jamvib.set_author("")
            with h5py.File(path, "r") as f:
                name = f["/h5md/author"].attrs["name"]
                self.assertEqual(name.decode() if isinstance(name, bytes) else name, "Grace H.")
                self.assertEqual(list(f["/h5md"].attrs["version"]), [1, 1])
        self.assertEqual(jamvib.author(), default)
        with self.assertRaises(jamvib.InputError) as c:
            jamvib.set_author("two\nlines")
        self.assertIn("set_author", str(c.exception))

    def test_packing_from_arrays_finds_the_same_network(self):
        p = PACKING
        q = jamvib.Packing(np.array(p.positions), np.array(p.diameters), np.array(p.box), alpha=p.alpha)
        np.testing.assert_array_equal(np.sort(q.contacts, axis=0), np.sort(p.contacts, axis=0))
        np.testing.assert_array_equal(q.rattlers, p.rattlers)

    def test_pack_at_pressure_and_reminimize_with_hertz(self):
        # make_packing_at_pressure brings P to 1e-8 relative; a re-minimized packing is in
        # force balance under its new law to the rounding floor (1e-9 of <F>).
        p = jamvib.pack(n=32, pressure=1e-3, seed=3)
        self.assertAlmostEqual(p.summary()["pressure"], 1e-3, delta=1e-8 * 1e-3)
        q, same = jamvib.reminimize(p, 1.5)
        self.assertIsInstance(same, bool)
        self.assertEqual(q.alpha, 1.5)
        self.assertAlmostEqual(q.phi, p.phi, delta=1e-14)
        self.assertLess(q.summary()["max_force_residual"], 1e-9)

    def test_summary_is_per_mobile_disk(self):
        p = PACKING
        s = p.summary()
        e, _ = jamvib.forces(p)
        self.assertEqual(s["n_mobile"], p.n)
        self.assertAlmostEqual(s["energy_per_particle"], e, delta=1e-12 * e)
        # Mechanically stable: force balance to the rounding floor.
        self.assertLess(s["max_force_residual"], 1e-9)


class Hessian(unittest.TestCase):
    def test_forces_match_the_law_written_in_numpy(self):
        p = PACKING
        rng = np.random.default_rng(1)
        x = np.array(p.positions) + 1e-5 * rng.standard_normal((p.n, 2))
        for alpha in (1.0, 1.5):
            _, f = jamvib.forces(p, x, alpha=alpha, sides="double")
            g = numpy_forces(p, x, alpha)
            mobile = ~p.rattlers
            # The same sums in another order: rounding of |F| ~ 1e-3 only.
            np.testing.assert_allclose(f[mobile], g[mobile], rtol=0, atol=1e-14)

    def test_hessian_matches_central_differences_of_forces(self):
        # K = -dF/dx. Central differences of the numpy forces: truncation O(h^2 F''') and
        # rounding O(eps |x| / h) relative to |K|. Linear law: F is linear in the overlap, so
        # h = 1e-6 keeps both below 1e-8 |K|max (tolerance 1e-7). Hertz: the pair stiffness
        # ~ |delta|^(1/2) has F''' ~ delta^(-3/2), so h must be far below the smallest overlap
        # (~4e-6 here): h = 1e-2 delta_min gives truncation ~1e-4 of the smallest pair's
        # stiffness and rounding ~1e-7 |K|max (tolerance 1e-6).
        p = PACKING
        x0 = np.array(p.positions)
        mobile = np.repeat(~p.rattlers, 2)
        pairs = network_pairs(p)
        d = x0[pairs[:, 0]] - x0[pairs[:, 1]]
        d -= np.asarray(p.box) * np.round(d / np.asarray(p.box))
        overlap = 1 - np.linalg.norm(d, axis=1) / (0.5 * (p.diameters[pairs[:, 0]] + p.diameters[pairs[:, 1]]))
        for alpha, h, tolerance in ((1.0, 1e-6, 1e-7), (1.5, 1e-2 * overlap.min(), 1e-6)):
            K = jamvib.hessian(p, alpha=alpha, sides="double", mass_weighted=False).toarray()
            self.assertEqual(K.shape, (2 * p.n, 2 * p.n))
            # Symmetric up to the order in which duplicate entries were summed.
            np.testing.assert_allclose(K, K.T, rtol=0, atol=1e-15 * np.abs(K).max())
            fd = np.zeros_like(K)
            for k in range(2 * p.n):
                xp, xm = x0.copy(), x0.copy()
                xp.flat[k] += h
                xm.flat[k] -= h
                fd[:, k] = -(numpy_forces(p, xp, alpha) - numpy_forces(p, xm, alpha)).ravel() / (2 * h)
            scale = np.abs(K).max()
            err = np.abs(K - fd)[np.ix_(mobile, mobile)].max()
            self.assertLess(err, tolerance * scale, f"alpha {alpha}, h {h:.1e}: max |K - FD| = {err:.3e}, |K|max = {scale:.3e}")
            # Rattler rows are left out of K.
            self.assertEqual(np.abs(K[~mobile]).max(initial=0), 0.0)

    def test_single_and_double_sided_hessians_agree_at_the_ms_packing(self):
        p = PACKING
        a = jamvib.hessian(p, sides="single")
        b = jamvib.hessian(p, sides="double")
        self.assertLess(abs(a - b).max(), 1e-14 * abs(a).max())


class Spectra(unittest.TestCase):
    def dense_reference(self, p):
        K = jamvib.hessian(p).toarray()
        keep = np.repeat(~p.rattlers, 2)
        w, v = np.linalg.eigh(K[np.ix_(keep, keep)])
        return w[2:], v[:, 2:], keep  # the two rigid translations are the lowest

    def test_all_modes_match_numpy_eigh(self):
        p = PACKING
        s = jamvib.spectrum(p)
        w, _, keep = self.dense_reference(p)
        self.assertEqual(s.solver, "dense")
        self.assertEqual(len(s), keep.sum() - 2)
        self.assertEqual(s.n_zero_removed, 2)
        self.assertEqual(s.n_rattlers, int(p.rattlers.sum()))
        # Two dense symmetric solvers: backward stable, so eigenvalues agree to ~eps k_max.
        np.testing.assert_allclose(s.eigenvalues, w, rtol=0, atol=1e-12 * w[-1])
        np.testing.assert_allclose(s.frequencies, np.sqrt(w), rtol=1e-9)
        self.assertIsNone(s.eigenvectors)

    def test_lowest_modes_by_the_sparse_route_and_their_vectors(self):
        p = PACKING
        s = jamvib.spectrum(p, lowest=10, vectors=True, solver="slepc")
        w, v, keep = self.dense_reference(p)
        self.assertEqual(s.solver, "shift-invert")
        self.assertEqual(s.eigenvectors.shape, (10, 2 * p.n))
        # Shift-and-invert to tolerance 1e-12 relative.
        np.testing.assert_allclose(s.eigenvalues, w[:10], rtol=1e-9, atol=1e-12 * w[-1])
        K = jamvib.hessian(p).toarray()
        e = np.asarray(s.eigenvectors)
        for k in range(10):
            self.assertAlmostEqual(np.linalg.norm(e[k]), 1.0, delta=1e-10)
            self.assertLess(np.linalg.norm(K @ e[k] - s.eigenvalues[k] * e[k]), 1e-8 * w[-1])
            # Non-degenerate modes: the same vector up to sign.
            self.assertGreater(abs(e[k][keep] @ v[:, k]), 1 - 1e-8)
            self.assertEqual(np.abs(e[k][~keep]).max(initial=0), 0.0)
        # Participation ratio (sum_i |e_i|^2)^2 / (N sum_i |e_i|^4) from the vectors.
        e2 = e[:, 0::2] ** 2 + e[:, 1::2] ** 2
        ratio = e2.sum(axis=1) ** 2 / (p.n * (e2**2).sum(axis=1))
        np.testing.assert_allclose(s.participation, ratio, rtol=1e-8)

    def test_spectra_from_threads_equal_the_serial_ones(self):
        # Solves from several threads are serialized inside the module (PETSc is not
        # thread-safe); each gets exactly the spectrum a serial call gets.
        p = PACKING
        serial = [np.array(jamvib.spectrum(p, lowest=5, solver=k).eigenvalues) for k in ("dense", "slepc")]
        results = {}

        def run(k, solver):
            results[k] = np.array(jamvib.spectrum(p, lowest=5, solver=solver).eigenvalues)

        threads = [threading.Thread(target=run, args=(k, ("dense", "slepc")[k % 2])) for k in range(6)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        for k in range(6):
            np.testing.assert_array_equal(results[k], serial[k % 2])

    def test_spectrum_views_keep_their_spectrum_alive(self):
        w = jamvib.spectrum(PACKING, lowest=4, vectors=True).eigenvectors
        expected = np.array(w)
        gc.collect()
        jamvib.spectrum(PACKING, lowest=4, vectors=True)
        np.testing.assert_array_equal(w, expected)

    def test_range_selects_the_modes_in_it(self):
        p = PACKING
        full = jamvib.spectrum(p)
        lo, hi = full.frequencies[5], full.frequencies[20]
        s = jamvib.spectrum(p, range=(lo * 0.999999, hi * 1.000001))
        np.testing.assert_allclose(s.frequencies, full.frequencies[5:21], rtol=1e-12)


class Vibrate(unittest.TestCase):
    def test_mode_perturbation_is_harmonic_and_conserves_energy(self):
        p = PACKING
        r = jamvib.vibrate(p, mode=12, energy=1e-14, observe=["vacf", "contacts"])
        s = jamvib.spectrum(p)
        self.assertEqual(r.omega_mode, s.frequencies[11])
        # D(omega^v) of a pure mode: its peak within one native bin of omega_12.
        peak = r.vacf_omega[np.argmax(r.vacf_density)]
        self.assertLess(abs(peak - r.omega_mode), r.vacf_resolution)
        self.assertGreater(r.weight_at_mode, 0.95)
        self.assertAlmostEqual(np.sum(r.vacf_density) * (r.vacf_omega[1] - r.vacf_omega[0]), 1.0, delta=1e-12)
        # Velocity Verlet at dt = T_min/60: no secular drift beyond rounding (linear law), and
        # a bounded oscillation below (omega dt)^2 / 4.
        self.assertLess(abs(r.energy_drift), 1e-8)
        self.assertLess(r.energy_fluctuation, (2 * np.pi / 60) ** 2 / 4)
        # One harmonic mode: <K> = E/2 (virial theorem), E = N_mobile * E/N, so
        # T = 2<K>/(2N' - 2) = E/(2N' - 2); the window holds ~64 periods of omega_1 and many
        # more of omega_12, so the average of sin^2 is 1/2 to ~1/(4 pi * 64).
        n_prime = p.n - int(p.rattlers.sum())
        self.assertEqual(r.n_mobile, p.n)
        expected = p.n * 1e-14 / (2 * n_prime - 2)
        self.assertAlmostEqual(r.kinetic_temperature, expected, delta=2e-3 * expected)
        # Far below contact breaking the network stays whole.
        self.assertEqual(r.contacts_mean, p.summary()["contacts"])
        self.assertFalse(r.contact_broken)
        self.assertEqual(r.observers, "vacf,contacts")
        self.assertEqual(len(r.covariance_frequencies), 0)

    def test_trajectory_file_holds_the_run_frame_by_frame(self):
        p = PACKING
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "t.h5")
            r = jamvib.vibrate(p, mode=3, energy=1e-14, steps=700, observe=[], trajectory=100, trajectory_file=path)
            self.assertEqual(sorted(os.listdir(d)), ["t.h5"])  # no temporary left
            with h5py.File(path, "r") as f:
                g = f["/particles/all"]
                step = g["position/step"][()]
                self.assertEqual(list(step), list(range(0, r.steps + 1, 100)) + ([r.steps] if r.steps % 100 else []))
                np.testing.assert_array_equal(g["position/time"][()], step * r.timestep)
                np.testing.assert_array_equal(g["position/value"][0], p.positions)
                v0 = g["velocity/value"][0]
                # the kick's kinetic energy E = N (E/N), unit masses
                self.assertAlmostEqual(0.5 * np.sum(v0 ** 2) / (len(p) * 1e-14), 1.0, delta=1e-12)
                self.assertEqual(list(f["/h5md"].attrs["version"]), [1, 1])
            with self.assertRaises(jamvib.InputError):
                jamvib.vibrate(p, mode=3, energy=1e-14, steps=700, trajectory=100)
            with self.assertRaises(jamvib.InputError):
                jamvib.vibrate(p, mode=3, energy=1e-14, steps=700, trajectory=0, trajectory_file=path + "2")
            with self.assertRaises(jamvib.InputError):
                jamvib.vibrate(p, mode=3, energy=1e-14, steps=700, trajectory=10,
                               trajectory_file=os.path.join(d, "missing", "t.h5"))
            self.assertEqual(sorted(os.listdir(d)), ["t.h5"])

    def test_lowest_modes_route_matches_the_dense_one(self):
        # Above dense_rows a mode kick runs on the lowest modes by shift-invert: the same
        # mode frequency to the solver's tolerance (1e-12 relative), and omega_max from a
        # Lanczos estimate (1e-4 relative) that sets the same step within that.
        p = PACKING
        dense = jamvib.vibrate(p, mode=3, energy=1e-14, observe="vacf", periods=16)
        sparse = jamvib.vibrate(p, mode=3, energy=1e-14, observe="vacf", periods=16, dense_rows=10)
        self.assertTrue(dense.spectrum_complete)
        self.assertEqual(dense.spectrum_solver, "dense")
        self.assertFalse(sparse.spectrum_complete)
        self.assertEqual(sparse.spectrum_solver, "shift-invert")
        self.assertEqual(sparse.spectrum_modes, 3)
        self.assertAlmostEqual(sparse.omega_mode, dense.omega_mode, delta=1e-10 * dense.omega_mode)
        self.assertAlmostEqual(sparse.omega_max, dense.omega_max, delta=1e-4 * dense.omega_max)
        self.assertGreater(sparse.weight_at_mode, 0.95)

    def test_validate_agrees_with_vibrate(self):
        # Criterion 1 for one mode is the weight within +-3 native bins: the same quantity
        # vibrate reports through another function (spectral_weight).
        p = PACKING
        v = jamvib.validate(p, mode=3, energies=[1e-14, 1e-3])
        r = jamvib.vibrate(p, mode=3, energy=1e-14)
        self.assertEqual(list(v.holds), [True, False])
        self.assertEqual(v.failures[0], "")
        self.assertIn("contacts", v.failures[1])
        self.assertEqual(v.breakdown_energy_per_particle, 1e-3)
        self.assertEqual(v.last_harmonic_energy_per_particle, 1e-14)
        self.assertAlmostEqual(v.harmonic_weight[0], r.weight_at_mode, delta=1e-12)
        self.assertEqual(v.kinetic_temperature[0], r.kinetic_temperature)

    @unittest.skipUnless(os.environ.get("JAMVIB_CLI"), "JAMVIB_CLI names the jamvib executable")
    def test_validate_maps_its_arguments_as_the_cli(self):
        # The same library call through the CLI's flags: all modes with the automatic window.
        p = jamvib.pack(n=32, pressure=1e-3, seed=3)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "p.h5")
            p.write(path)
            out = subprocess.run([os.environ["JAMVIB_CLI"], "validate", path, "--all-modes", "--energies",
                                  "1e-14:1e-10:2", "--json"], capture_output=True, text=True)
        cli = json.loads(out.stdout)
        self.assertEqual(out.returncode, 0 if cli["holds_at_lowest_energy"] else 1)
        # The CLI's log grid, as it computed it (10^x need not give 1e-10 exactly).
        v = jamvib.validate(p, all_modes=True, energies=[row["energy_per_particle"] for row in cli["rows"]])
        self.assertEqual(v.periods, cli["periods"])
        self.assertEqual(v.steps, cli["steps"])
        for k, row in enumerate(cli["rows"]):
            self.assertEqual(v.harmonic_weight[k], row["harmonic_weight"])
            self.assertEqual(v.overlap[k], row["overlap"])
            self.assertEqual(v.holds[k], row["holds"])
            self.assertEqual(v.failures[k], row["failed"])

    @unittest.skipUnless(os.environ.get("JAMVIB_CLI"), "JAMVIB_CLI names the jamvib executable")
    def test_validate_on_the_lowest_modes_as_the_cli(self):
        # Above dense_rows both run on the lowest modes (at least 64 for the covariance).
        p = PACKING
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "p.h5")
            p.write(path)
            out = subprocess.run([os.environ["JAMVIB_CLI"], "validate", path, "--mode", "2", "--energies",
                                  "1e-14:1e-14:1", "--dense-rows", "10", "--periods", "16", "--json"],
                                 capture_output=True, text=True)
        cli = json.loads(out.stdout)
        v = jamvib.validate(p, mode=2, energies=[cli["rows"][0]["energy_per_particle"]], dense_rows=10, periods=16)
        self.assertEqual(v.steps, cli["steps"])
        self.assertEqual(v.harmonic_weight[0], cli["rows"][0]["harmonic_weight"])
        self.assertEqual(v.omega_c_error[0], cli["rows"][0]["omega_c_error"])
        self.assertTrue(v.holds[0], v.failures[0])

    def test_the_gil_is_released_during_a_run(self):
        # While another thread is inside vibrate, this thread keeps running Python code. The run
        # must clearly outlast the 0.1 s margins on a fast idle machine too.
        p = PACKING
        times = {}

        def run():
            times["start"] = time.perf_counter()
            jamvib.vibrate(p, mode=1, energy=1e-14, steps=2000000, observe="none")
            times["end"] = time.perf_counter()

        t = threading.Thread(target=run)
        ticks = []
        t.start()
        while t.is_alive():
            ticks.append(time.perf_counter())
        t.join()
        duration = times["end"] - times["start"]
        self.assertGreater(duration, 0.2, "the run is too short to tell")
        inside = [x for x in ticks if times["start"] + 0.05 < x < times["end"] - 0.05]
        self.assertGreater(len(inside), 100)


class Errors(unittest.TestCase):
    def assertInputError(self, text, f, *args, **kwargs):
        with self.assertRaises(jamvib.InputError) as c:
            f(*args, **kwargs)
        self.assertIn(text, str(c.exception))
        self.assertIsInstance(c.exception, ValueError)
        self.assertIsInstance(c.exception, jamvib.Error)
        self.assertEqual(c.exception.kind, "input")
        return c.exception

    def test_kinds_map_to_builtin_exceptions(self):
        self.assertTrue(issubclass(jamvib.InputError, ValueError))
        for e in (jamvib.NumericalError, jamvib.ExternalError, jamvib.InternalError):
            self.assertTrue(issubclass(e, RuntimeError))
            self.assertTrue(issubclass(e, jamvib.Error))

    def test_bad_input_names_the_file_argument_and_value(self):
        p = PACKING
        with tempfile.TemporaryDirectory() as d:
            missing = os.path.join(d, "none.h5")
            self.assertInputError(missing, jamvib.read_packing, missing)
            junk = os.path.join(d, "junk.h5")
            with open(junk, "w") as f:
                f.write("not hdf5")
            self.assertInputError(junk, jamvib.read_packing, junk)
            self.assertInputError(os.path.join(d, "no") + " does not exist", p.write, os.path.join(d, "no", "q.h5"))
            self.assertEqual(sorted(os.listdir(d)), ["junk.h5"])
        self.assertInputError("N must be at least 4, got 2", jamvib.pack, n=2, delta_phi=1e-3)
        self.assertInputError("delta_phi or pressure", jamvib.pack, n=16)
        self.assertInputError("not both", jamvib.pack, n=16, delta_phi=1e-3, pressure=1e-3)
        self.assertInputError("lowest", jamvib.spectrum, p, lowest=0)
        self.assertInputError("solver", jamvib.spectrum, p, solver="magic")
        self.assertInputError("sides", jamvib.spectrum, p, sides="triple")
        self.assertInputError("range", jamvib.spectrum, p, range=(2.0, 1.0))
        n_modes = len(jamvib.spectrum(p))
        self.assertInputError(f"mode {n_modes + 1} is outside 1..{n_modes}", jamvib.vibrate, p, mode=n_modes + 1, energy=1e-14)
        self.assertInputError("choose one of", jamvib.vibrate, p, mode=1, all_modes=True, energy=1e-14)
        self.assertInputError("energy", jamvib.vibrate, p, mode=1, energy=-1.0)
        self.assertInputError("observe", jamvib.vibrate, p, mode=1, energy=1e-14, observe=["vacf", "colour"])
        self.assertInputError("positions: expected shape (64, 2), got (3, 2)", jamvib.forces, p, np.zeros((3, 2)))
        self.assertInputError("Packing: diameters", jamvib.Packing, np.zeros((4, 2)), np.ones(3), np.ones(2))


if __name__ == "__main__":
    unittest.main(verbosity=2)
