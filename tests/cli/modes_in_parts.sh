#!/bin/bash
# jamvib modes --layout distributed under mpirun reads the packing in parts (read_packing_slab,
# place_slab): no rank holds it whole. Hostile files are refused as the whole reader refuses
# them; valid files give the one-rank eigenvalues, including a file without rattler flags
# (found in parts) and an output path with spaces and quotes; the output naming the input is
# refused and the input left intact.
set -u
jamvib=$1
src=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
corpus=$src/tests/fuzz/corpus
export PMIX_MCA_gds=hash
# A few of the corpus through the command (the whole corpus against read_packing is
# tests/mpi/hessian): exit 2, the whole reader's message up to which instance it names (the
# parts check side by side and the lowest failing rank reports), no output.
shape() { head -1 "$1" | sed -E 's/[0-9][0-9.e+-]*/#/g'; }
for name in rattler-all-ones contacts-half-missing position-nan param-phi; do
  f=$corpus/$name.h5
  expect_status 2 "$jamvib" modes "$f" --lowest 2 --solver slepc --output "$dir/whole.h5"
  cp "$dir/err" "$dir/whole.err"
  expect_status 2 mpirun -n 2 --oversubscribe "$jamvib" modes "$f" --lowest 2 --solver slepc --layout distributed \
    --output "$dir/parts.h5"
  [[ "$(shape "$dir/err")" == "$(shape "$dir/whole.err")" ]] \
    || fail "$name: '$(head -1 "$dir/err")', the whole reader: '$(head -1 "$dir/whole.err")'"
  [[ ! -e "$dir/parts.h5" && ! -e "$dir/whole.h5" ]] || fail "$name: an output was written"
done

# A valid packing with rattlers, written with and without its network and rattler flags.
"$jamvib" pack -n 600 --delta-phi 1e-3 --seed 4 -o "$dir/p.h5" >/dev/null || fail "pack"
/usr/bin/python3 - "$dir" <<'PY' || fail "strip the network"
import sys, h5py
d = sys.argv[1]
with h5py.File(d + "/p.h5") as a, h5py.File(d + "/bare.h5", "w") as b:
    a.copy("/particles", b)
    for k, v in a.attrs.items(): b.attrs[k] = v
    a.copy("/parameters", b)
    del b["/particles/all/rattler"]
PY
before=$(md5sum <"$dir/p.h5")
"$jamvib" modes "$dir/p.h5" --lowest 20 --solver slepc --output "$dir/one.h5" >/dev/null || fail "1 rank"
mkdir "$dir/out dir"
for f in p bare; do
  mpirun -n 2 --oversubscribe "$jamvib" modes "$dir/$f.h5" --lowest 20 --solver slepc --layout distributed \
    --output "$dir/out dir/it's \"$f\".h5" --json >"$dir/$f.json" || fail "$f on 2 ranks"
done
# Eigenvalues to 1e-9 of the largest of them (Krylov–Schur at tolerance 1e-12 on both routes).
/usr/bin/python3 - "$dir" <<'PY' || fail "in parts against one rank"
import json, sys, h5py, numpy as np
d = sys.argv[1]
k1 = h5py.File(d + "/one.h5")["/modes/eigenvalues"][()]
n_rattlers = h5py.File(d + "/one.h5")["/modes"].attrs["n_rattlers"]
assert n_rattlers > 0
for f in ("p", "bare"):
    j = json.load(open(f"{d}/{f}.json"))
    assert j["layout"] == "distributed" and j["ranks"] == 2 and j["n_rattlers"] == n_rattlers, j
    k2 = h5py.File(f'{d}/out dir/it\'s "{f}".h5')["/modes/eigenvalues"][()]
    assert np.abs(k1 - k2).max() <= 1e-9 * k1.max(), (f, np.abs(k1 - k2).max())
PY
# The output naming the input: refused before anything is read, the input unchanged.
expect_status 2 mpirun -n 2 --oversubscribe "$jamvib" modes "$dir/p.h5" --lowest 5 --layout distributed --output "$dir/p.h5"
grep -q "p.h5" "$dir/err" || fail "output = input: $(cat "$dir/err")"
[[ $(md5sum <"$dir/p.h5") == "$before" ]] || fail "the input was changed"
echo OK
