#!/usr/bin/env bash
# What the shipped scenes store means what its name says (issue 24, points 2-5):
# Fig. 2's energies reach 0 % and 50 +- 5 % missing contacts for each law; Fig. 3's E_c is
# a 1 % bisection bracket that independent `jamvib vibrate` runs confirm; /delta_phi is the
# packing's; `dos` keeps packings of different N and delta_phi apart; `info` prints E/N;
# a seed that does not jam is counted and replaced by a spare seed.
set -u
jamvib=$1
root=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
packing="$root/data/packings/n32-dphi1e-4-seed16.h5"

expect_status 0 "$jamvib" run "$root/data/scenes/fig2-dos-three-ways.toml" --output-dir "$dir/fig2" --no-figures
expect_status 0 "$jamvib" plan "$root/data/scenes/fig2-dos-three-ways.toml" --output-dir "$dir/fig2"
grep -q "0% missing, E/N=[0-9]" "$dir/out" || fail "plan does not print the searched energies once known"
/usr/bin/python3 - "$dir/fig2/fig2-dos-three-ways.h5" "$packing" <<'PY' || fail "Fig. 2 energies or metadata wrong"
import sys, h5py, numpy as np
f, p = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
# /delta_phi is the packing file's own value, exactly.
assert np.array_equal(f["delta_phi"][()], [p["parameters"].attrs["delta_phi"]]), f["delta_phi"][()]
for law in ("alpha1_single", "alpha1.5_single"):
    g = f[f"vibrate/{law}/packing0"]
    e, frac = g["energy_per_particle"][()], g["contacts_missing_fraction"][()]
    assert list(g["missing_contacts_target"][()]) == [0.0, 0.5]
    # the fraction is the missing count over the MS contacts, recomputed here
    assert np.allclose(frac, g["contacts_missing_mean"][()] / g.attrs["contacts_initial"], rtol=1e-15)
    # 0 %: no MS contact opens at any sample, at an energy below this law's E_c
    assert frac[0] == 0.0 and g["contact_broken"][0] == 0 and e[0] < g.attrs["E_c"], (law, e, frac)
    # 50 +- 5 % (the paper's "about half"), at an energy above E_c
    assert abs(frac[1] - 0.5) <= 0.05 and e[1] > g.attrs["E_c"], (law, e, frac)
    lo, hi = g["E_c_bracket"][()]
    assert lo < g.attrs["E_c"] < hi and hi / lo - 1 <= 0.01 * (1 + 1e-12), (lo, hi)
print("fig2 ok")
PY

expect_status 0 "$jamvib" run "$root/data/scenes/fig3-mode12-sweep.toml" --output-dir "$dir/fig3" --no-figures
/usr/bin/python3 - "$dir/fig3/fig3-mode12-sweep.h5" > "$dir/brackets" <<'PY' || fail "Fig. 3 E_c / E_1 are not 1 % bisections"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
for law in ("alpha1_single", "alpha1.5_single"):
    g = f[f"sweep/{law}/packing0"]
    for name in ("E_c", "E_1"):
        lo, hi = g[f"{name}_bracket"][()]
        v = g.attrs[name]
        # a 1 % bracket inside the grid interval where the grid saw the change
        assert np.isfinite(v) and lo < v < hi and hi / lo - 1 <= 0.01 * (1 + 1e-12), (law, name, lo, v, hi)
        e = g["energy_per_particle"][()]
        k = np.searchsorted(e, v)
        assert 0 < k < len(e) and e[k - 1] <= lo and hi <= e[k], (law, name, e[k - 1], lo, hi, e[k])
    lo, hi = g["E_c_bracket"][()]
    print(law.replace("alpha", "").replace("_single", ""), repr(lo), repr(hi))
PY
# Independent route: the CLI's own runs at the bracket's ends (same kick, window and
# segment as the scene: mode 12, 64 t1, 16 t1) keep every contact at E_lo and break one at E_hi.
# The scene's Hertz packing is the shipped one re-minimized at the same phi (pack --from).
expect_status 0 "$jamvib" pack --from "$packing" --alpha 1.5 --output "$dir/hertz.h5"
while read -r alpha lo hi; do
  p=$([[ $alpha == 1 ]] && echo "$packing" || echo "$dir/hertz.h5")
  for e in "$lo" "$hi"; do
    expect_status 0 "$jamvib" vibrate "$p" --mode 12 --energy "$e" --periods 64 \
      --segment-periods 16 --observe contacts --json --output "$dir/v.h5"
    want=$([[ $e == "$lo" ]] && echo false || echo true)
    grep -q "\"contact_broken\":$want" "$dir/out" || fail "alpha $alpha E/N = $e: contact_broken is not $want"
  done
done < "$dir/brackets"

# dos: four packings of three systems (N, delta_phi) are three groups, each exactly what a dos of
# that subset alone reports (mean frequency to rounding: the same modes, pooled).
for spec in "16 1e-3 1" "16 1e-3 2" "16 1e-2 1" "24 1e-3 1"; do
  set -- $spec
  expect_status 0 "$jamvib" pack -n "$1" --delta-phi "$2" --seed "$3" --output "$dir/p-$1-$2-$3.h5"
done
expect_status 0 "$jamvib" dos "$dir"/p-*.h5 --bins 10 --output "$dir/dos.h5" --json
expect_status 0 "$jamvib" dos "$dir"/p-16-1e-3-*.h5 --bins 10 --output "$dir/dos-sub.h5"
/usr/bin/python3 - "$dir/dos.h5" "$dir/dos-sub.h5" <<'PY' || fail "dos mixes N or delta_phi"
import sys, h5py
f, sub = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
assert f["dos"].attrs["n_groups"] == 3, f["dos"].attrs["n_groups"]
groups = {(int(f[f"dos/group_{g}"].attrs["n"]), round(float(f[f"dos/group_{g}"].attrs["delta_phi"]), 6)): f[f"dos/group_{g}"]
          for g in range(3)}
assert set(groups) == {(16, 1e-3), (16, 1e-2), (24, 1e-3)}, groups.keys()
g = groups[(16, 0.001)]
s = sub["dos/group_0"]
assert g.attrs["n_packings"] == 2 and s.attrs["n_packings"] == 2
assert abs(g.attrs["mean_frequency"] / s.attrs["mean_frequency"] - 1) < 1e-14
for k in groups.values():
    assert k.attrs["n_packings"] >= 1 and k.attrs["reference_group"] < 3
print("dos ok")
PY

# info: E/N is the total V over the mobile disks, V recomputed here from the contacts.
expect_status 0 "$jamvib" info "$packing" --json
/usr/bin/python3 - "$packing" "$dir/out" <<'PY' || fail "info energy per particle wrong"
import json, sys, h5py, numpy as np
p, j = h5py.File(sys.argv[1], "r"), json.load(open(sys.argv[2]))
x, d = p["particles/all/position"][()], p["particles/all/diameter"][()]
L = p["particles/all/box/edges"][()]
a = p["parameters"].attrs["alpha"]
V = 0.0
for i in range(len(x)):
    for k in range(i + 1, len(x)):
        r = x[i] - x[k]
        r -= L * np.round(r / L)
        s = 0.5 * (d[i] + d[k])
        delta = 1 - np.hypot(*r) / s
        if delta > 0:
            V += delta ** (a + 1) / (a + 1)
# tolerance 1e-10: each overlap delta ~ 1e-4 is 1 - r/s with r/s ~ 1, so it carries ~1e-12
# relative rounding (1e-16 / 1e-4), ~2e-12 in delta^2; 1e-10 is that with a 50x margin
assert abs(j["energy"] / V - 1) < 1e-10, (j["energy"], V)
assert j["n_mobile"] == 32 and abs(j["energy_per_particle"] * 32 / j["energy"] - 1) < 1e-15, j
PY
expect_status 0 "$jamvib" info "$packing"
grep -q "energy per mobile disk E/N" "$dir/out" || fail "info does not say per mobile disk"
# Fig. 1 keeps only pairs with identical networks (paper: "the contact networks ... are
# identical"). A small variant (N = 16, three pairs wanted at 1e-5 and 1e-2, the scene's two
# spare seeds replacing rejected ones, so seeds 1-5 are made); the independent
# route is `pack --from` on the same packings, which reports network_identical itself.
sed -e 's/^n = 64/n = 16/; s/^count = 4/count = 3/; 0,/^delta_phi = /s/^delta_phi = .*/delta_phi = [1e-5, 1e-2]/' \
  "$root/data/scenes/fig1-dos-forces-gamma.toml" > "$dir/fig1.toml"
grep -q '^n = 16' "$dir/fig1.toml" && grep -q '^count = 3' "$dir/fig1.toml" && grep -q '^spare_seeds = 2' "$dir/fig1.toml" &&
  grep -q '^delta_phi = \[1e-5, 1e-2\]' "$dir/fig1.toml" || fail "fig1 variant not made"
expect_status 0 "$jamvib" run "$dir/fig1.toml" --output-dir "$dir/fig1" --no-figures
want=""
for d in 1e-5 1e-2; do
  for seed in 1 2 3 4 5; do
    expect_status 0 "$jamvib" pack -n 16 --delta-phi "$d" --seed "$seed" --output "$dir/l.h5"
    expect_status 0 "$jamvib" pack --from "$dir/l.h5" --alpha 1.5 --output "$dir/h.h5" --json
    want="$want$(grep -q '"network_identical":true' "$dir/out" && echo 1 || echo 0)"
  done
done
/usr/bin/python3 - "$dir/fig1/fig1-dos-forces-gamma.h5" "$want" <<'PY' || fail "Fig. 1 network identity not recorded or not applied"
import sys, h5py, numpy as np
f, want = h5py.File(sys.argv[1], "r"), [int(c) for c in sys.argv[2]]
same = list(f["network_identical"][()])
assert same == want, (same, want)
acc, rej = f["packings_identical_network"][()], f["packings_rejected_network"][()]
assert list(acc) == [sum(want[:5]), sum(want[5:])] and list(acc + rej) == [5, 5], (acc, rej)
# the first three identical pairs of each delta_phi in seed order, and nothing else
expect = []
for d in range(2):
    k = 0
    for ok in want[5 * d:5 * d + 5]:
        expect.append(1 if ok and k < 3 else 0)
        k += ok
assert list(f["network_used"][()]) == expect, (list(f["network_used"][()]), expect)
for law in ("alpha1_single", "alpha1.5_single"):
    for d in range(2):
        g = f[f"laws/{law}/dphi{d}"]
        used = g.attrs["packings"] if "packings" in g.attrs else 0
        assert used == min(3, acc[d]), (law, d, used, acc[d])   # only identical pairs enter the ensemble
print("fig1 networks ok:", same)
PY
# [law] networks = "all": every converged pair enters (the first three seeds of each
# delta_phi, whatever their networks), and the changed fraction is 0 wherever the networks
# are identical. A value other than
# "identical" or "all" is refused (exit 2).
sed 's/^alpha = \[1.0, 1.5\]/alpha = [1.0, 1.5]\nnetworks = "all"/' "$dir/fig1.toml" > "$dir/fig1-all.toml"
grep -q '^networks = "all"' "$dir/fig1-all.toml" || fail "fig1 networks=all variant not made"
expect_status 0 "$jamvib" run "$dir/fig1-all.toml" --output-dir "$dir/fig1all" --no-figures
/usr/bin/python3 - "$dir/fig1all/fig1-dos-forces-gamma.h5" <<'PY' || fail "[law] networks = all"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
assert f.attrs["ensemble_uses_identical_networks_only"] == 0
same, frac = f["network_identical"][()], f["network_changed_fraction"][()]
assert list(f["network_used"][()]) == [1, 1, 1, 0, 0] * 2, list(f["network_used"][()])
assert np.all(frac[same == 1] == 0) and np.all(same[frac > 0] == 0) and np.all((frac >= 0) & (frac <= 1)), (same, frac)
for law in ("alpha1_single", "alpha1.5_single"):
    for d in range(2):
        assert f[f"laws/{law}/dphi{d}"].attrs["packings"] == 3, (law, d)
print("networks = all ok:", list(frac))
PY
sed 's/^networks = "all"/networks = "some"/' "$dir/fig1-all.toml" > "$dir/fig1-bad.toml"
expect_status 2 "$jamvib" plan "$dir/fig1-bad.toml"
grep -q 'networks' "$dir/err" || fail "bad [law] networks not named: $(cat "$dir/err")"
# A seed whose jamming protocol does not converge (seed 147 of N = 128 at 1e-4: checked
# here with `pack` itself, exit 1) is a rejected seed: the scene completes, counts it in
# /packings_failed_jamming, and a spare seed takes its place in the ensemble.
expect_status 1 "$jamvib" pack -n 128 --delta-phi 1e-4 --seed 147 --output "$dir/p147.h5"
grep -q "did not converge" "$dir/err" || fail "pack seed 147 does not say that jamming did not converge"
[[ ! -e "$dir/p147.h5" ]] || fail "a failed pack left its output"
cat > "$dir/spare.toml" <<'EOF'
[scene]
name = "spare"
[system]
kind = "generate"
n = 128
delta_phi = [1e-4]
count = 1
first_seed = 147
spare_seeds = 3
[law]
alpha = [1.0, 1.5]
[dos]
bins = 10
[output]
figures = false
EOF
expect_status 0 "$jamvib" run "$dir/spare.toml" --output-dir "$dir/spare"
grep -q "1 seed did not jam and was replaced" "$dir/out" || fail "run does not report the replaced seed"
/usr/bin/python3 - "$dir/spare/spare.h5" <<'PY' || fail "a seed that did not jam is not replaced and counted"
import sys, h5py
f = h5py.File(sys.argv[1], "r")
assert list(f["packings_failed_jamming"][()]) == [1], f["packings_failed_jamming"][()]
failed, same, used = (list(f[k][()]) for k in ("network_failed_jamming", "network_identical", "network_used"))
assert failed == [1, 0, 0, 0] and same[0] == 0 and used[0] == 0, (failed, same, used)
# the ensemble holds count = 1 pair: the first later seed whose pair keeps its network
first = same.index(1)
assert used == [1 if k == first else 0 for k in range(4)], (same, used)
assert f["packings_identical_network"][0] + f["packings_rejected_network"][0] == 3
for law in ("alpha1_single", "alpha1.5_single"):
    assert f[f"laws/{law}/dphi0"].attrs["packings"] == 1
print("spare seed ok:", failed, same, used)
PY
# Run again: the failure is cached like any stage, and still reported.
expect_status 0 "$jamvib" run "$dir/spare.toml" --output-dir "$dir/spare"
grep -q "0 stages run" "$dir/out" && grep -q "1 seed did not jam" "$dir/out" || fail "cached failure not reused or not reported"
# [dos] method = "kpm": the same ensemble (the N = 16 variant above) without eigenpairs.
# Against the exact result: gamma_omega (a ratio of two KPM means) to 1 % and the DOS's W1
# below 2 % of its range: 64 probes of 3 packings x 30 degrees of freedom leave a relative
# noise ~1/sqrt(64 x 90) = 1.3 % in each mean, and the bins differ (the exact ones end at
# omega_max, the KPM ones at the Gershgorin bound). A scene that also needs modes is
# refused (exit 2).
sed 's/^scaled = true/scaled = true\nmethod = "kpm"\nprobes = 64/; s/^name = "fig1-dos-forces-gamma"/name = "fig1-kpm"/' \
  "$dir/fig1.toml" > "$dir/fig1-kpm.toml"
expect_status 0 "$jamvib" run "$dir/fig1-kpm.toml" --output-dir "$dir/fig1kpm" --no-figures
/usr/bin/python3 - "$dir/fig1/fig1-dos-forces-gamma.h5" "$dir/fig1kpm/fig1-kpm.h5" <<'PY' || fail "[dos] method = kpm"
import sys, h5py, numpy as np
e, k = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
ge, gk = e["gamma/alpha1.5_single/gamma_omega"][()], k["gamma/alpha1.5_single/gamma_omega"][()]
ok = np.isfinite(ge)
assert np.array_equal(ok, np.isfinite(gk)) and np.all(np.abs(gk[ok] / ge[ok] - 1) < 0.01), (ge, gk)
for law in ("alpha1_single", "alpha1.5_single"):
    a, b = e[f"laws/{law}/dphi0"], k[f"laws/{law}/dphi0"]
    assert b.attrs["method"] in (b"kpm", "kpm") and b.attrs["packings"] == a.attrs["packings"]
    assert "dos_density_error" in b and np.all(b["dos_density_error"][()] >= 0)
    def cumulative(g, top):
        w, d = g["dos_omega"][()], g["dos_density"][()]
        h = w[1] - w[0]
        x = np.concatenate([[0], w + h / 2])
        return np.interp(np.linspace(0, top, 2001), x, np.concatenate([[0], np.cumsum(d * h)]), right=1.0)
    top = b["dos_omega"][-1] + (b["dos_omega"][1] - b["dos_omega"][0]) / 2
    w1 = np.mean(np.abs(cumulative(a, top) - cumulative(b, top)))
    assert w1 < 0.02, (law, w1)
    print(law, "W1/range", w1)
print("kpm scene ok, gamma ratio", gk[ok] / ge[ok])
PY
sed 's/^\[dos\]/[sweep]\nmode = 1\nenergy_min = 1e-14\nenergy_max = 1e-12\npoints = 2\n\n[dos]\nmethod = "kpm"/' "$root/data/scenes/fig1-dos-forces-gamma.toml" > "$dir/kpm-sweep.toml"
expect_status 2 "$jamvib" plan "$dir/kpm-sweep.toml"
grep -q 'computes no modes' "$dir/err" || fail "kpm with [sweep] not refused: $(cat "$dir/err")"
echo "scene physics tests passed"
