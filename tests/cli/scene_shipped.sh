#!/bin/bash
# Every shipped scene in quick mode (Figs. 2-6 as shipped; Fig. 1 as a documented smaller CI
# variant: N = 16, one packing per delta_phi), then a rerun that must be fully cached.
# $1 = jamvib executable, $2 = repository root.
set -euo pipefail
jamvib=$1
root=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export JAMVIB_PLOT_DIR="$root/apps/plot"
for s in fig5-6-three-disk fig3-mode12-sweep; do
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json > "$out/$s.json"
  test -s "$out/$s/$s.h5"
  test -s "$out/$s/$s.png"
  test -s "$out/$s/$s.pdf"
  # Rerun: every stage cached, and the same peak labels reported (read from the result file).
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json > "$out/$s.rerun.json"
  grep -q '"stages_run":0' "$out/$s.rerun.json"
  "$jamvib" plan "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json | grep -q '"to_run":0'
done
# Peak labels in `run --json` (data/README.md): every label is consistent with the result
# file, and in the harmonic regime (E/N = 1e-16) the lines are the eigenfrequencies an
# independent route finds (argmax of D(omega^v), the dense eigenfrequencies).
/usr/bin/python3 - "$out" <<'PY'
import json, sys, h5py, numpy as np
out = sys.argv[1]
tolerance = 2.0  # [peaks] tolerance of both scenes, in combined half widths (data/README.md)
def check(name, max_beat, max_shift):
    j = json.load(open(f"{out}/{name}.json"))
    again = json.load(open(f"{out}/{name}.rerun.json"))
    assert j["peaks"] and j["peaks"] == again["peaks"], "peaks missing or differ on the cached rerun"
    with h5py.File(f"{out}/{name}/{name}.h5", "r") as f:
        for e in j["peaks"]:
            g = f[e["group"]]
            w = g["eigenfrequencies"][()]
            pg = g[f"peaks/{e['run']}"]
            stored = pg["frequency"][()]
            assert len(stored) == len(e["peaks"]) and np.array_equal(stored, [p["frequency"] for p in e["peaks"]])
            assert e["energy_per_particle"] == g["energy_per_particle"][e["run"]]
            measured, mwidth = pg["fundamental_frequency"][()], pg["fundamental_width"][()]
            assert len(measured) == len(w)
            fundamentals = [p for p in e["peaks"] if p["kind"] == "eigenfrequency"]
            # one measured line per mode at most, each the peak the file names as that mode's
            assert len({p["mode1"] for p in fundamentals}) == len(fundamentals), fundamentals
            for p in e["peaks"]:
                k = p["kind"]
                assert k in ("eigenfrequency", "harmonic", "beat", "unidentified"), p
                assert p["width"] > 0, p
                if k == "unidentified":
                    assert p["label"] == "?" and "n1" not in p, p
                    continue
                assert p["omega_mode1"] == w[p["mode1"] - 1], p
                if k == "eigenfrequency":
                    # the line is mode l's measured line, within the allowed shift of w_l
                    assert p["n1"] == 1 and "n2" not in p and p["order"] == 1, p
                    assert p["measured_mode1"] == p["frequency"] and p["predicted"] == w[p["mode1"] - 1], p
                    assert p["error"] <= max_shift * w[p["mode1"] - 1] * (1 + 1e-12), p
                    continue
                # harmonics and beats: predicted from the measured lines, within the tolerance
                # recomputed here from the stored widths
                a = p["mode1"] - 1
                assert p["measured_mode1"] == measured[a] and np.isfinite(measured[a]), p
                pred, wsq = p["n1"] * measured[a], (p["n1"] * mwidth[a]) ** 2
                if k == "beat":
                    b = p["mode2"] - 1
                    assert p["omega_mode2"] == w[b] and p["sign"] in (1, -1), p
                    assert p["measured_mode2"] == measured[b] and np.isfinite(measured[b]), p
                    assert p["n1"] >= 1 and p["n2"] >= 1 and p["n1"] + p["n2"] <= max_beat, p
                    assert p["order"] == p["n1"] + p["n2"], p
                    pred += p["sign"] * p["n2"] * measured[b]
                    wsq += (p["n2"] * mwidth[b]) ** 2
                else:
                    assert "n2" not in p and p["n1"] >= 2 and p["order"] == p["n1"], p
                tol = tolerance * 0.5 * np.sqrt(p["width"] ** 2 + wsq)
                assert abs(p["predicted"] - pred) <= 1e-12 * abs(pred), (p, pred)
                assert abs(abs(p["frequency"] - p["predicted"]) - p["error"]) <= 1e-12 * p["frequency"], p
                assert abs(p["tolerance"] - tol) <= 1e-9 * tol and p["error"] <= tol * (1 + 1e-9), (p, tol)
    return j
# Three-disk model, random kicks: at 1e-16 the two strongest peaks are w1 and w2, each
# within one resolution of the dense eigenfrequencies (harmonic: no shift, no mixing).
j = check("fig5-6-three-disk", 4, 0.1)
low = [e for e in j["peaks"] if e["energy_per_particle"] == 1e-16]
assert {e["group"] for e in low} == {"/vibrate/alpha1.5_single/packing0", "/vibrate/alpha1.5_double/packing0"}, low
with h5py.File(f"{out}/fig5-6-three-disk/fig5-6-three-disk.h5", "r") as f:
    for e in low:
        w = f[e["group"]]["eigenfrequencies"][()]
        top = sorted(e["peaks"], key=lambda p: -p["height"])[:2]
        assert sorted(p["label"] for p in top) == ["w1", "w2"], top
        for p in top:
            assert abs(p["frequency"] - w[p["mode1"] - 1]) <= e["resolution"], p
# Fig. 3, mode-12 kick: at 1e-16 the strongest peak is w12 for both laws, at the argmax of
# the stored D(omega^v) to one grid step and within one resolution of the dense w12.
j = check("fig3-mode12-sweep", 2, 0.05)
with h5py.File(f"{out}/fig3-mode12-sweep/fig3-mode12-sweep.h5", "r") as f:
    for law in ("alpha1_single", "alpha1.5_single"):
        grp = f"/sweep/{law}/packing0"
        e = [e for e in j["peaks"] if e["group"] == grp and e["run"] == 0]
        assert e and e[0]["energy_per_particle"] == 1e-16, grp
        top = max(e[0]["peaks"], key=lambda p: p["height"])
        om, d = f[grp]["vacf_omega"][()], f[grp]["vacf_density"][0]
        w12 = f[grp]["eigenfrequencies"][11]
        assert top["label"] == "w12" and top["mode1"] == 12 and top["omega_mode1"] == w12, top
        assert abs(top["frequency"] - om[np.argmax(d)]) <= om[1] - om[0], (top, om[np.argmax(d)])
        assert abs(top["frequency"] - w12) <= e[0]["resolution"], (top, w12)
print("peak labels in run --json: ok")
PY
# The figure script on a result without what the figure shows: status 2, one line naming
# the file and the figure, no output left behind.
set +e
msg=$(/usr/bin/python3 "$root/apps/plot/jamvib_plot.py" "$out/fig3-mode12-sweep/fig3-mode12-sweep.h5" "$out/wrong" \
      --figure fig6 --formats png 2>&1)
rc=$?
set -e
test "$rc" = 2
echo "$msg" | grep -q "fig3-mode12-sweep.h5: cannot make --figure fig6"
test ! -e "$out/wrong.png" && test ! -e "$out/wrong.tmp.png"
for s in fig2-dos-three-ways fig4-all-modes-sweep; do
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --no-figures --json > /dev/null
  test -s "$out/$s/$s.h5"
done
# Fig. 1 CI variant: the shipped scene with a smaller system.
sed -e 's/^n = 64/n = 16/; s/^count = 4/count = 1/; s/^delta_phi = \[1e-5, 1e-4, 1e-3, 1e-2\]/delta_phi = [1e-3, 1e-2]/' \
  "$root/data/scenes/fig1-dos-forces-gamma.toml" > "$out/fig1-ci.toml"
grep -q '^n = 16' "$out/fig1-ci.toml"
"$jamvib" run "$out/fig1-ci.toml" --output-dir "$out/fig1" --json > /dev/null
test -s "$out/fig1/fig1-dos-forces-gamma.png"
# Fig. 1 at large N, CI variant: N = 200 (quick is N = 1000), KPM, every pair.
sed -e 's/^n = 1000$/n = 200/' "$root/data/scenes/fig1-large-n.toml" > "$out/fig1-large-n-ci.toml"
grep -q '^n = 200$' "$out/fig1-large-n-ci.toml"
"$jamvib" run "$out/fig1-large-n-ci.toml" --output-dir "$out/fig1ln" --json > /dev/null
test -s "$out/fig1ln/fig1-large-n.png"
/usr/bin/python3 - "$out/fig1ln/fig1-large-n.h5" <<'PY'
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
assert f.attrs["ensemble_uses_identical_networks_only"] == 0
for law in ("alpha1_single", "alpha1.5_single"):
    for d in range(2):
        g = f[f"laws/{law}/dphi{d}"]
        assert g.attrs["method"] in (b"kpm", "kpm") and g.attrs["packings"] == 1, (law, d)
        w, D = g["dos_omega"][()], g["dos_density"][()]
        assert abs(np.sum(D) * (w[1] - w[0]) - 1) < 1e-9, (law, d)  # integral of D is 1
print("fig1-large-n ok")
PY
# Every HDF5 file the scenes wrote (results, cached stages) is H5MD 1.1 (data/README.md).
find "$out" -name '*.h5' -print0 | xargs -0 /usr/bin/python3 "$root/tests/cli/h5md_check.py"
# A broken scene exits with status 2 and names file, line and key.
printf '[scene]\nname = "x"\n[system]\nkind = "generate"\nnn = 3\n' > "$out/bad.toml"
set +e
msg=$("$jamvib" plan "$out/bad.toml" 2>&1)
rc=$?
set -e
test "$rc" = 2
echo "$msg" | grep -q "bad.toml:5:1: \[system\] unknown key 'nn'"
echo "scene CLI tests passed"
