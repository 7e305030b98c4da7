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
[ -e "$dir/x.h5" ] && fail "bad input left an output file"
"$jamvib" modes --help >/dev/null || fail "--help"
echo OK
