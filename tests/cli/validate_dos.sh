#!/bin/bash
# jamvib validate --random: the D(omega^v) of an equipartition kick against the stochastic
# D(omega^d) (KPM or SLQ), its JSON and file, the same rows on 2 ranks, and bad input (exit 2).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
"$jamvib" pack -n 300 --delta-phi 1e-3 --seed 1 -o "$dir/p.h5" >/dev/null || fail "pack"
"$jamvib" dos "$dir/p.h5" --bins 2000 --output "$dir/exact.h5" >/dev/null || fail "dos exact"
out="$dir/with space 'q'.h5"
# --dense-rows 100: the large-N route (only omega_1 by shift-invert, omega_max from Lanczos).
expect_status 0 "$jamvib" validate "$dir/p.h5" --random --energies 1e-14:1e-14:1 --dense-rows 100 --threads 1 \
  --json -o "$out"
cp "$dir/out" "$dir/j1"
expect_status 0 "$jamvib" validate "$dir/p.h5" --random --energies 1e-14:1e-14:1 --dense-rows 100 --threads 1 \
  --dos-method slq -o "$dir/slq.h5"
/usr/bin/python3 - "$dir/j1" "$out" "$dir/exact.h5" "$dir/slq.h5" <<'PY' || fail "validate --random"
import json, sys, h5py, numpy as np
j = json.load(open(sys.argv[1]))
assert j["perturbation"] == "random" and j["dos_method"] == "kpm" and j["bins"] == 40 and j["holds_at_lowest_energy"]
row = j["rows"][0]
assert row["holds"] and not row["contact_broken"] and row["chi2_per_bin"] <= j["tolerances"]["chi2_per_bin_max"]
assert j["vacf_resolution"] <= 0.25 * j["omega_top"] / j["bins"]  # the run length chosen for the bins
ex = h5py.File(sys.argv[3])["/dos/group_0"]
ee, ed = ex["density_edges"][()], ex["density"][()]
ce = np.concatenate([[0], np.cumsum(ed * np.diff(ee))])
for path, method in (sys.argv[2], "kpm"), (sys.argv[4], "slq"):
    g = h5py.File(path)["/dos_validation"]
    assert g.attrs["method"] in (method, method.encode()), g.attrs["method"]
    e, hd, he = g["edges"][()], g["harmonic_density"][()], g["harmonic_error"][()]
    md, me, flags = g["md_density"][()], g["md_error"][()], g["exceeding"][()]
    assert md.shape == (1, 40) and me.shape == md.shape and flags.shape == md.shape and e.shape == (41,)
    assert abs(np.sum(hd * np.diff(e)) - 1) < 1e-12  # the estimate integrates to 1 over its range
    # The VACF weight lost above omega_top is the window's leakage past omega_max: < 1 %.
    assert 0.99 < np.sum(md[0] * np.diff(e)) <= 1 + 1e-12, np.sum(md[0] * np.diff(e))
    # Independent routes: both D(omega) against the dense spectrum's cumulative. The harmonic
    # estimate within the KPM/SLQ bound (1 %, test_kpm/test_slq); the MD one within the kick's
    # noise, sqrt(2/modes per bin) ~ 0.4 per bin, averaging to ~0.4/sqrt(40) in W1: 2 %.
    cex = np.interp(e, ee, ce, right=1.0)
    w1 = lambda d: np.sum(np.abs(np.concatenate([[0], np.cumsum(d * np.diff(e))]) - cex)[1:] * np.diff(e)) / e[-1]
    assert w1(hd) < 0.01, w1(hd)
    assert w1(md[0]) < 0.02, w1(md[0])
    # The file's differing bins are those beyond 3 combined sigma.
    diff = np.abs(md[0] - hd) > 3 * np.sqrt(np.nan_to_num(he) ** 2 + me[0] ** 2)
    assert np.array_equal(diff, flags[0] > 0)
    assert g.attrs["dimension"] == ex.attrs["n_modes"], (g.attrs["dimension"], ex.attrs["n_modes"])
print("validate --random ok")
PY
# A kick large enough to open contacts fails (exit 1) and says so.
expect_status 1 "$jamvib" validate "$dir/p.h5" --random --energies 1e-8:1e-8:1 --json
/usr/bin/python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); r=j["rows"][0]; assert r["contact_broken"] and not r["holds"] and j["breakdown_energy_per_particle"] == 1e-8, j' "$dir/out" || fail "broken contacts not reported"
# 2 ranks: energies dealt to ranks, K distributed; with one MD thread each the MD rows are the
# same trajectories up to the time step, which comes from the Lanczos k_max estimate (1e-8
# relative, docs/design.md) and so may move by 1e-8: D(omega^v) within 1e-6; the KPM moments
# differ only in the order of the dot products' sums.
expect_status 0 "$jamvib" validate "$dir/p.h5" --random --energies 1e-15:1e-14:2 --threads 1 -o "$dir/one.h5"
expect_status 0 mpirun -n 2 --oversubscribe "$jamvib" validate "$dir/p.h5" --random --energies 1e-15:1e-14:2 \
  --threads 1 -o "$dir/two.h5"
# Both are H5MD 1.1 files with a unit on every floating-point dataset.
/usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/h5md_check.py" "$dir/one.h5" "$dir/two.h5" || fail "H5MD check"
/usr/bin/python3 - "$dir/one.h5" "$dir/two.h5" <<'PY' || fail "2 ranks"
import sys, h5py, numpy as np
a, b = (h5py.File(x)["/dos_validation"] for x in sys.argv[1:3])
assert np.allclose(a["harmonic_density"][()], b["harmonic_density"][()], rtol=1e-9, atol=1e-12)
assert np.allclose(a["md_density"][()], b["md_density"][()], rtol=1e-6, atol=1e-9), \
    np.max(np.abs(a["md_density"][()] - b["md_density"][()]))
assert np.array_equal(a["energy_per_particle"][()], b["energy_per_particle"][()])
PY
# Bad input: status 2 and a message naming the flag or file; the input intact, no output.
cp "$dir/p.h5" "$dir/p0.h5"
bad() {  # bad PATTERN args...
  local pattern=$1; shift
  expect_status 2 "$jamvib" validate "$dir/p.h5" "$@"
  grep -q -- "$pattern" "$dir/err" || fail "'$*': no '$pattern' in: $(cat "$dir/err")"
}
bad "--dos-method" --random --dos-method exact -o "$dir/x.h5"
bad "--moments" --random --moments 7 -o "$dir/x.h5"
bad "--moments" --random --moments -4
bad "--probes" --random --probes 0
bad "--bins" --random --bins 0
bad "--bins" --random --bins nan
bad "quarter of a bin" --random --bins 400 --steps 2000 --energies 1e-14:1e-14:1 -o "$dir/x.h5"
bad "--energies" --random --energies nan:1e-14:2
bad "--energies" --random --energies 1e-14:1e-16:2
bad "--random" --mode 1 --dos-method slq
bad "--random" --mode 1 --bins 10
bad "--output" --random -o "$dir/p.h5"
bad "does not exist" --random -o "$dir/no such dir/x.h5"
cmp -s "$dir/p.h5" "$dir/p0.h5" || fail "the input packing changed"
[ -e "$dir/x.h5" ] && fail "bad input left an output file"
# The shipped scene data/scenes/large-n-validation.toml at N = 400 (its quick N = 1e4 takes
# minutes): the result file holds the comparison in the layout of validate -o, the figure is
# drawn, a rerun is fully cached; [validate] with other tables or a bad key is refused.
root=$2
sed 's/^n = 10000$/n = 400/' "$root/data/scenes/large-n-validation.toml" > "$dir/lnv.toml"
grep -q '^n = 400$' "$dir/lnv.toml" || fail "scene variant"
export JAMVIB_PLOT_DIR="$root/apps/plot"
expect_status 0 "$jamvib" run "$dir/lnv.toml" --output-dir "$dir/lnv" --json
expect_status 0 "$jamvib" run "$dir/lnv.toml" --output-dir "$dir/lnv" --json
grep -q '"stages_run":0' "$dir/out" || fail "the scene rerun was not cached: $(cat "$dir/out")"
test -s "$dir/lnv/large-n-validation.png" || fail "no figure"
/usr/bin/python3 - "$dir/lnv/large-n-validation.h5" <<'PY' || fail "scene result"
import sys, h5py, numpy as np
g = h5py.File(sys.argv[1])["/validation/alpha1_single/packing_0"]
assert g["md_density"].shape == (3, 40) and g.attrs["n"] == 400
assert np.array_equal(g["energy_per_particle"][()], [1e-14, 1e-11, 1e-8])
assert g["spectrum_holds"][0] == 1  # the harmonic limit: D(omega^v) is D(omega^d) within the errors
PY
printf '[dos]\n' >> "$dir/lnv.toml"
expect_status 2 "$jamvib" plan "$dir/lnv.toml" --output-dir "$dir/lnv"
grep -q 'scene of its own' "$dir/err" || fail "[validate] with [dos]: $(cat "$dir/err")"
for edit in 's/^method = "kpm"/method = "exact"/' 's/^moments = 256/moments = 255/' 's/^bins = 40/bins = 1/' \
            's/^energies = .*/energies = [-1e-14]/' 's/^probes = 16/probes = 0/'; do
  sed "$edit" "$root/data/scenes/large-n-validation.toml" > "$dir/bad.toml"
  expect_status 2 "$jamvib" plan "$dir/bad.toml" --output-dir "$dir/lnv"
  grep -q 'validate' "$dir/err" || fail "$edit: $(cat "$dir/err")"
done
echo OK
