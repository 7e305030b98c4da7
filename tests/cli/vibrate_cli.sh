#!/usr/bin/env bash
# The MD CLI (issue 6): vibrate (--json fields, HDF5 datasets and attributes checked with
# h5py), sweep interrupted with --stop-after and finished with --resume (must equal an
# uninterrupted sweep), validate's exit status (0 harmonic at the lowest energy, 1 not,
# 2 bad input) and bad input (exit 2, no output file left).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
py=/usr/bin/python3

expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-4 --seed 1 --output "$dir/p.h5"

# vibrate: mode 12 far below contact breaking.
expect_status 0 "$jamvib" vibrate "$dir/p.h5" --mode 12 --energy 1e-16 --periods 32 --output "$dir/v.h5" --json
$py - "$dir/out" "$dir/v.h5" <<'PY' || fail "vibrate output"
import json, sys, h5py, numpy as np
j = json.load(open(sys.argv[1]))
for k in ("ns_per_particle_step", "energy_drift", "energy_plain_drift", "timestep", "steps", "omega_1", "omega_max",
          "contacts_initial", "contacts_mean", "weight_at_mode", "kinetic_temperature"):
    assert k in j, k
assert j["ns_per_particle_step"] > 0 and j["steps"] > 0
# harmonic regime: the issue's >= 95% of D(omega^v) at omega_l, exact contacts, tiny drift
assert j["weight_at_mode"] >= 0.95, j["weight_at_mode"]
assert j["contacts_mean"] == j["contacts_initial"] and not j["contact_broken"]
assert abs(j["energy_drift"]) < 1e-8, j["energy_drift"]
with h5py.File(sys.argv[2], "r") as f:
    om, d = f["/vacf/omega"][()], f["/vacf/density"][()]
    assert om.shape == d.shape and om.size > 8
    assert abs(np.sum(d) * (om[1] - om[0]) - 1) < 1e-9          # normalized to int D = 1
    wl = f["/modes/frequencies"][11]
    assert abs(om[np.argmax(d)] - wl) <= f["/vacf"].attrs["resolution"]
    wc = f["/covariance/frequencies"][()]
    assert abs(wc[0] / wl - 1) < 0.01, (wc[0], wl)              # the issue's 1%
    assert f["/contacts/mean"][0] == f["/contacts/initial"][0] == j["contacts_initial"]
    a = f.attrs
    assert abs(a["energy_per_particle"] - 1e-16) < 1e-30 and a["mode"] == 12
    assert a["timestep"] == j["timestep"] and a["steps"] == j["steps"]
    assert a["energy_drift"] == j["energy_drift"]
    assert a["energy_plain_drift"] == j["energy_plain_drift"]
PY
expect_status 0 "$jamvib" vibrate "$dir/p.h5" --random --energy 1e-14 --steps 2000 --observe none --output "$dir/r.h5"
expect_status 0 "$jamvib" vibrate --help

# sweep: staged (one point, then --resume) against uninterrupted.
sw=(--mode 12 --energies 1e-16:1e-10:4 --periods 16 --bisection-tolerance 0.1)
expect_status 0 "$jamvib" sweep "$dir/p.h5" "${sw[@]}" --output "$dir/full.h5" --json
expect_status 0 "$jamvib" sweep "$dir/p.h5" "${sw[@]}" --output "$dir/staged.h5" --stop-after 1 --json
[[ -e "$dir/staged.h5" ]] && fail "an interrupted sweep wrote its output"
grep -q '"complete":false' "$dir/out" || fail "sweep --stop-after did not report complete=false"
expect_status 0 "$jamvib" sweep "$dir/p.h5" "${sw[@]}" --output "$dir/staged.h5" --resume --json
grep -q '"resumed":1' "$dir/out" || fail "sweep --resume did not reuse the finished point: $(cat "$dir/out")"
$py - "$dir/full.h5" "$dir/staged.h5" <<'PY' || fail "resumed sweep differs from the uninterrupted one"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "r") as b:
    for k in ("energy_per_particle", "omega", "density", "contacts_mean"):
        x, y = a["/sweep/" + k][()], b["/sweep/" + k][()]
        assert x.shape == y.shape and np.array_equal(x, y), k   # each point depends only on its energy
    assert a["/sweep/density"].shape == (4, a["/sweep/omega"].size)
    for k in ("E_c", "E_1"):
        x, y = a["/sweep"].attrs[k], b["/sweep"].attrs[k]
        assert (np.isnan(x) and np.isnan(y)) or x == y, k
    lo, hi = a["/sweep/E_c_bracket"][()]
    ec = a["/sweep"].attrs["E_c"]
    if np.isnan(ec):
        assert np.isnan(lo) and np.isnan(hi)
    else:   # E_c is the bracket's geometric midpoint (to rounding), inside the grid
        assert 0 < lo < hi and abs(ec / np.sqrt(lo * hi) - 1) < 1e-12, (lo, hi, ec)
        e = a["/sweep/energy_per_particle"][()]
        assert e[0] <= lo and hi <= e[-1] * (1 + 1e-12), (lo, hi, e)
PY

# validate: harmonic at 1e-16 (exit 0), not at 1e-8 where contacts open (exit 1).
expect_status 0 "$jamvib" validate "$dir/p.h5" --mode 12 --energies 1e-16:1e-8:3 --periods 16 --json
$py - "$dir/out" <<'PY' || fail "validate --json"
import json, sys
j = json.load(open(sys.argv[1]))
rows = j["rows"]
assert len(rows) == 3 and rows[0]["holds"] and not rows[-1]["holds"]
assert j["holds_at_lowest_energy"] and j["breakdown_energy_per_particle"] is not None
assert rows[0]["overlap"] > 0.9 and rows[0]["harmonic_weight"] >= 0.95
PY
expect_status 1 "$jamvib" validate "$dir/p.h5" --mode 12 --energies 1e-8:1e-8:1 --periods 16
expect_status 0 "$jamvib" validate --help
grep -q "0.90" "$dir/out" || fail "validate --help does not state its tolerances"

# bad input: exit 2, one message naming the flag, no output file.
expect_status 2 "$jamvib" vibrate "$dir/p.h5" --mode 999 --energy 1e-16 --output "$dir/bad.h5"
grep -q -- "--mode 999" "$dir/err" || fail "bad --mode not named: $(cat "$dir/err")"
expect_status 2 "$jamvib" vibrate "$dir/p.h5" --mode 1 --energy -1 --output "$dir/bad.h5"
expect_status 2 "$jamvib" vibrate "$dir/p.h5" --mode 1 --energy 1e-16 --observe vacf,bogus --output "$dir/bad.h5"
expect_status 2 "$jamvib" vibrate "$dir/missing.h5" --mode 1 --energy 1e-16 --output "$dir/bad.h5"
expect_status 2 "$jamvib" sweep "$dir/p.h5" --mode 1 --energies 1e-6:1e-8:3 --output "$dir/bad.h5"
expect_status 2 "$jamvib" validate "$dir/p.h5" --mode 1 --energies nonsense
# Above --dense-rows only the lowest modes are computed (shift-invert): the same run as the
# dense route. N = 300 has ~560 rows; --dense-rows 100 forces the partial route.
# - mode kick: omega_max from the Lanczos k_max estimate (its tolerance, 1e-8 relative, bounds
#   the difference of omega_max and so of dt), the same VACF peak, and the dominant covariance
#   frequency, now from the displacements projected on the lowest 64 modes, equal to the
#   dense route's (the driven mode's normal coordinate is the same either way).
# - random kick with covariance: the 20 lowest omega^c from the projection on 128 modes equal
#   the full covariance's to 1e-6 (the leading covariance eigenvectors lie in the low-mode
#   span; the Hann window damps their cross terms with the modes left out as 1/(dw T)^3).
expect_status 0 "$jamvib" pack -n 300 --delta-phi 1e-3 --seed 1 --output "$dir/p300.h5"
for kick in "--mode 5" "--random"; do
  for rows in 6000 100; do
    # shellcheck disable=SC2086
    expect_status 0 "$jamvib" vibrate "$dir/p300.h5" $kick --energy 1e-18 --periods 32 --dense-rows $rows \
      --output "$dir/partial-${kick#--}-$rows.h5" --json
    cp "$dir/out" "$dir/partial-${kick#--}-$rows.json"
  done
done
$py - "$dir" <<'PY' || fail "vibrate on the lowest modes differs from the dense route"
import json, sys, h5py, numpy as np
d = sys.argv[1]
for kick, modes in (("mode 5", 64), ("random", 128)):
    full, part = (h5py.File(f"{d}/partial-{kick}-{r}.h5", "r") for r in (6000, 100))
    jf, jp = (json.load(open(f"{d}/partial-{kick}-{r}.json")) for r in (6000, 100))
    assert jf["spectrum_complete"] and not jp["spectrum_complete"] and jp["spectrum_modes"] == modes, (jf, jp)
    assert part.attrs["spectrum_complete"] == 0 and part.attrs["spectrum_modes"] == modes
    assert abs(jp["omega_max"] / jf["omega_max"] - 1) < 1e-7, (jp["omega_max"], jf["omega_max"])
    wf, wp = full["covariance/frequencies"][()], part["covariance/frequencies"][()]
    assert len(wp) == modes
    if kick == "mode 5":
        assert abs(wp[0] / wf[0] - 1) < 1e-6 and abs(wp[0] / full["modes/frequencies"][4] - 1) < 1e-3, (wp[0], wf[0])
        of, op = full["vacf/omega"][()], part["vacf/omega"][()]
        assert abs(op[np.argmax(part["vacf/density"][()])] / of[np.argmax(full["vacf/density"][()])] - 1) < 1e-6
    else:
        assert np.max(np.abs(wp[:20] / wf[:20] - 1)) < 1e-6, np.max(np.abs(wp[:20] / wf[:20] - 1))
print("partial spectra ok")
PY
expect_status 2 "$jamvib" vibrate "$dir/p300.h5" --mode 70 --energy 1e-18 --dense-rows 100 --modes 64 --output "$dir/bad.h5"
grep -q "mode 70" "$dir/err" || fail "a mode above --modes is not named: $(cat "$dir/err")"
ls "$dir"/bad.h5* >/dev/null 2>&1 && fail "bad input left an output file"
echo "vibrate_cli: ok"
