#!/bin/bash
# jamvib modes / dos: outputs, JSON, and bad input (exit status 2 naming the flag or file).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
"$jamvib" pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/p.h5" >/dev/null || fail "pack"
"$jamvib" pack --from "$dir/p.h5" --alpha 1.5 -o "$dir/h.h5" >/dev/null || fail "pack --from"
out=$("$jamvib" modes "$dir/p.h5" --vectors --output "$dir/m.h5" --json) || fail "modes --all"
echo "$out" | /usr/bin/python3 -c 'import json,sys; j=json.load(sys.stdin); assert j["solver"]=="dense" and j["n_zero_removed"]==2 and j["max_relative_residual"]<1e-10, j' || fail "json"
/usr/bin/python3 - "$dir/m.h5" <<'PY' || fail "mode file layout"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1]) as f:
    k = f["/modes/eigenvalues"][()]; v = f["/modes/eigenvectors"][()]
    assert np.all(np.diff(k) >= 0) and v.shape == (k.size, 64), v.shape
    assert np.allclose(np.sqrt(k), f["/modes/frequencies"][()])
    assert f["/modes"].attrs["solver"] in (b"dense", "dense")
PY
"$jamvib" modes "$dir/p.h5" --lowest 5 --solver slepc --output "$dir/l.h5" --json >/dev/null || fail "slepc lowest"
"$jamvib" modes "$dir/p.h5" --range 0.1:0.5 --solver slicing --unstressed --output "$dir/r.h5" >/dev/null || fail "slicing"
"$jamvib" dos "$dir/p.h5" "$dir/h.h5" --bins 20 --output "$dir/d.h5" --json >/dev/null || fail "dos"
/usr/bin/python3 - "$dir/d.h5" <<'PY' || fail "dos layout"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1]) as f:
    g = f["/dos/group_0"]; e = g["density_edges"][()]; d = g["density"][()]
    assert abs((d * np.diff(e)).sum() - 1) < 1e-12
    assert f["/dos"].attrs["n_groups"] == 2
PY
# Bad input: status 2 and a message naming the problem.
"$jamvib" modes "$dir/p.h5" --lowest 0 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--lowest" "$dir/err" || fail "--lowest 0"
"$jamvib" modes "$dir/p.h5" --range 2:1 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--range" "$dir/err" || fail "--range 2:1"
"$jamvib" modes "$dir/p.h5" --solver lapack --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--solver" "$dir/err" || fail "--solver"
"$jamvib" modes "$dir/missing.h5" --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q "missing.h5" "$dir/err" || fail "missing file"
"$jamvib" modes "$dir/p.h5" --lowest 5 --solver slepc -jamvib_block -1 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "-jamvib_block" "$dir/err" || fail "-jamvib_block -1"
"$jamvib" dos "$dir/p.h5" --bins 0 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--bins" "$dir/err" || fail "--bins 0"
# Certification (issue 28): a --lowest K on one shift is counted by inertia, recorded in the
# JSON and the mode file; --no-certify skips it and says so.
# SLEPc's own slicing (-eps_all) returns the same range as jamvib's; -eps_interval and
# -eps_all with --lowest are refused (exit 2, naming the option). PETSc options go last (a
# PETSc option takes the next word as its value).
"$jamvib" pack -n 1200 --delta-phi 1e-3 --seed 2 -o "$dir/c.h5" >/dev/null || fail "pack c"
out=$("$jamvib" modes "$dir/c.h5" --lowest 8 --solver slepc --output "$dir/c1.h5" --json) || fail "certified lowest"
echo "$out" | /usr/bin/python3 -c 'import json,sys; j=json.load(sys.stdin); assert j["certified"] and j["inertia_below"]==10 and j["inertia_shift"]>0 and j["residual_bound"]>0, j' || fail "certified json"
/usr/bin/python3 - "$dir/c1.h5" <<'PY' || fail "certified attributes"
import sys, h5py
with h5py.File(sys.argv[1]) as f:
    a = f["/modes"].attrs
    assert a["certified"] == 1 and a["inertia_below"] == 10, dict(a)
    assert f["/modes/residuals"][()].max() <= a["residual_bound"]
PY
out=$("$jamvib" modes "$dir/c.h5" --lowest 8 --solver slepc --no-certify --output "$dir/c2.h5" --json) || fail "--no-certify"
echo "$out" | /usr/bin/python3 -c 'import json,sys; j=json.load(sys.stdin); assert not j["certified"] and j["inertia_below"]==-1, j' || fail "--no-certify json"
"$jamvib" modes "$dir/c.h5" --range 0:0.05 --solver slicing --output "$dir/s1.h5" >/dev/null || fail "jamvib slicing"
"$jamvib" modes "$dir/c.h5" --range 0:0.05 --solver slicing --output "$dir/s2.h5" -eps_all >/dev/null || fail "SLEPc slicing"
/usr/bin/python3 - "$dir/s1.h5" "$dir/s2.h5" <<'PY' || fail "SLEPc slicing = jamvib slicing"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1]) as a, h5py.File(sys.argv[2]) as b:
    ka, kb = a["/modes/eigenvalues"][()], b["/modes/eigenvalues"][()]
    bound = a["/modes"].attrs["residual_bound"] + b["/modes"].attrs["residual_bound"]
    assert ka.size == kb.size and ka.size > 5, (ka.size, kb.size)
    assert np.abs(ka - kb).max() <= bound, np.abs(ka - kb).max()
PY
# On 2 ranks: SLEPc's slicing (solved once, on the team's first rank) and a certified lowest K
# on one MUMPS factor shared by the ranks give the one-rank modes.
mpirun -n 2 --oversubscribe "$jamvib" modes "$dir/c.h5" --range 0:0.05 --solver slicing --output "$dir/s3.h5" -eps_all >/dev/null || fail "SLEPc slicing on 2 ranks"
out=$(mpirun -n 2 --oversubscribe "$jamvib" modes "$dir/c.h5" --lowest 8 --solver slepc --output "$dir/c3.h5" --json) || fail "certified lowest on 2 ranks"
echo "$out" | /usr/bin/python3 -c 'import json,sys; j=json.load(sys.stdin); assert j["certified"] and j["inertia_below"]==10 and j["ranks"]==2, j' || fail "certified json on 2 ranks"
/usr/bin/python3 - "$dir/s1.h5" "$dir/s3.h5" "$dir/c1.h5" "$dir/c3.h5" <<'PY' || fail "2 ranks = 1 rank"
import sys, h5py, numpy as np
for one, two in ((sys.argv[1], sys.argv[2]), (sys.argv[3], sys.argv[4])):
    with h5py.File(one) as a, h5py.File(two) as b:
        ka, kb = a["/modes/eigenvalues"][()], b["/modes/eigenvalues"][()]
        bound = a["/modes"].attrs["residual_bound"] + b["/modes"].attrs["residual_bound"]
        assert ka.size == kb.size and np.abs(ka - kb).max() <= bound, (one, ka.size, kb.size)
PY
"$jamvib" modes "$dir/c.h5" --range 0:0.05 --solver slicing --output "$dir/x.h5" -eps_interval 0,0.0025 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "-eps_interval" "$dir/err" || fail "-eps_interval"
"$jamvib" modes "$dir/c.h5" --lowest 8 --solver slepc --output "$dir/x.h5" -eps_all 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--lowest" "$dir/err" || fail "-eps_all --lowest"
[ ! -e "$dir/x.h5" ] || fail "a refused run left an output"
# dos --method kpm: the same layout plus the method's attributes and error bars; its D(omega)
# against the exact one of the same packings (N = 300, 2 packings, W1 below 1 % of the range:
# the kernel's width ~2.2/moments and the probes' noise ~1/sqrt(probes 2N), see test_kpm);
# the same numbers on 2 ranks (rank-independent probes; only the order of the dot products'
# partial sums differs); bad --method / --moments refused.
"$jamvib" pack -n 300 --delta-phi 1e-3 --seed 1 -o "$dir/k1.h5" >/dev/null || fail "pack k1"
"$jamvib" pack -n 300 --delta-phi 1e-3 --seed 2 -o "$dir/k2.h5" >/dev/null || fail "pack k2"
"$jamvib" dos "$dir/k1.h5" "$dir/k2.h5" --bins 200 --output "$dir/de.h5" >/dev/null || fail "dos exact"
"$jamvib" dos "$dir/k1.h5" "$dir/k2.h5" --bins 200 --method kpm --output "$dir/dk.h5" --json > "$dir/kj" || fail "dos kpm"
mpirun -n 2 --oversubscribe "$jamvib" dos "$dir/k1.h5" "$dir/k2.h5" --bins 200 --method kpm --output "$dir/dk2.h5" >/dev/null ||
  fail "dos kpm on 2 ranks"
/usr/bin/python3 - "$dir/de.h5" "$dir/dk.h5" "$dir/dk2.h5" "$dir/kj" <<'PY' || fail "dos --method kpm"
import json, sys, h5py, numpy as np
e, k, k2 = (h5py.File(x, "r")["/dos/group_0"] for x in sys.argv[1:4])
j = json.load(open(sys.argv[4]))
text = lambda v: v.decode() if isinstance(v, bytes) else v
assert j["method"] == "kpm" and text(k.attrs["method"]) == "kpm" and text(e.attrs["method"]) == "exact"
assert k.attrs["moments"] == 256 and k.attrs["probes"] == 16 and k.attrs["n_packings"] == 2
ke, kd, err = k["density_edges"][()], k["density"][()], k["density_error"][()]
assert abs(np.sum(kd * np.diff(ke)) - 1) < 1e-12 and np.all(err > 0) and len(err) == len(kd)
# exact frequencies as a cumulative on the kpm edges, from the exact file's fine histogram
ee, ed = e["density_edges"][()], e["density"][()]
ce = np.concatenate([[0], np.cumsum(ed * np.diff(ee))])
cexact = np.interp(ke, ee, ce, right=1.0)
ck = np.concatenate([[0], np.cumsum(kd * np.diff(ke))])
w1 = np.sum(np.abs(ck - cexact)[1:] * np.diff(ke)) / ke[-1]
assert w1 < 0.01, w1
assert abs(k.attrs["mean_frequency"] / e.attrs["mean_frequency"] - 1) < 0.01
assert np.allclose(k2["density"][()], kd, rtol=1e-9, atol=1e-12), np.max(np.abs(k2["density"][()] - kd))
print("kpm ok: W1/omega_max =", w1)
PY
# dos --method slq: the same layout (kernel gauss), the same probes and matrix-vector products
# as kpm; its D(omega) against the exact one by the same W1 bound (no kernel: only the probes'
# noise and the node spacing, test_slq), its <omega> by Gauss quadrature of sqrt(lambda) within
# 1 % (the probes' noise 1/sqrt(16 * 2 * 600) = 0.7 %), and on 2 ranks the same estimate:
# Lanczos without reorthogonalization amplifies the rounding of the other order of partial sums
# in its unconverged nodes, which move within the quadrature's own spread, so single bins
# differ while integrals of smooth functions agree to rounding: <omega> to 1e-8, and the
# cumulative to W1 < 1e-3 of the range (a tenth of the bound against exact; measured 1.7e-4).
"$jamvib" dos "$dir/k1.h5" "$dir/k2.h5" --bins 200 --method slq --output "$dir/ds.h5" --json > "$dir/sj" || fail "dos slq"
mpirun -n 2 --oversubscribe "$jamvib" dos "$dir/k1.h5" "$dir/k2.h5" --bins 200 --method slq --output "$dir/ds2.h5" >/dev/null ||
  fail "dos slq on 2 ranks"
/usr/bin/python3 - "$dir/de.h5" "$dir/ds.h5" "$dir/ds2.h5" "$dir/sj" <<'PY' || fail "dos --method slq"
import json, sys, h5py, numpy as np
e, k, k2 = (h5py.File(x, "r")["/dos/group_0"] for x in sys.argv[1:4])
j = json.load(open(sys.argv[4]))
text = lambda v: v.decode() if isinstance(v, bytes) else v
assert j["method"] == "slq" and text(k.attrs["method"]) == "slq" and text(k.attrs["kernel"]) == "gauss"
assert k.attrs["moments"] == 256 and k.attrs["probes"] == 16 and k.attrs["n_packings"] == 2
ke, kd, err = k["density_edges"][()], k["density"][()], k["density_error"][()]
assert abs(np.sum(kd * np.diff(ke)) - 1) < 1e-12 and len(err) == len(kd) and np.all(err >= 0)
ee, ed = e["density_edges"][()], e["density"][()]
assert ke[-1] >= ee[-1] * (1 - 1e-9), (ke[-1], ee[-1])  # the Lanczos bound lies above k_max
ce = np.concatenate([[0], np.cumsum(ed * np.diff(ee))])
cexact = np.interp(ke, ee, ce, right=1.0)
ck = np.concatenate([[0], np.cumsum(kd * np.diff(ke))])
w1 = np.sum(np.abs(ck - cexact)[1:] * np.diff(ke)) / ke[-1]
assert w1 < 0.01, w1
assert abs(k.attrs["mean_frequency"] / e.attrs["mean_frequency"] - 1) < 0.01
assert abs(k2.attrs["mean_frequency"] / k.attrs["mean_frequency"] - 1) < 1e-8
c2 = np.concatenate([[0], np.cumsum(k2["density"][()] * np.diff(ke))])
w12 = np.sum(np.abs(ck - c2)[1:] * np.diff(ke)) / ke[-1]
assert w12 < 1e-3, w12
print("slq ok: W1/omega_max =", w1, "; 1 against 2 ranks:", w12)
PY
"$jamvib" dos "$dir/k1.h5" --method slq --moments 7 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--moments" "$dir/err" || fail "slq --moments 7"
"$jamvib" dos "$dir/k1.h5" --method SLQ --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "'SLQ'" "$dir/err" || fail "--method SLQ"
"$jamvib" dos "$dir/k1.h5" --method lanczos --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--method" "$dir/err" || fail "--method lanczos"
"$jamvib" dos "$dir/k1.h5" --method kpm --moments 7 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--moments" "$dir/err" || fail "--moments 7"
"$jamvib" dos "$dir/k1.h5" --method kpm --probes 0 --output "$dir/x.h5" 2>"$dir/err"; [ $? -eq 2 ] && grep -q -- "--probes" "$dir/err" || fail "--probes 0"
[ -e "$dir/x.h5" ] && fail "bad input left an output file"
"$jamvib" modes --help >/dev/null || fail "--help"
echo OK
