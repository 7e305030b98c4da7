#!/usr/bin/env bash
# Scene stages spread over MPI ranks: the default scene (Fig. 3 sweep) on 1 and on 2 ranks
# must give bit-identical results (every dataset but wall times), and a rerun on 2 ranks
# must find everything cached. 39 stages: 2 packings, 2 modes, 32 sweep runs, one E_c/E_1
# energy search per law, the result file (figures off).
set -euo pipefail
jamvib=$1
root=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
scene="$root/data/scenes/fig3-mode12-sweep.toml"
"$jamvib" run "$scene" --output-dir "$out/one" --no-figures --json > /dev/null
mpirun -n 2 --oversubscribe "$jamvib" run "$scene" --output-dir "$out/two" --no-figures --json > "$out/two.json"
grep -q '"stages_run":39' "$out/two.json" || { echo "FAIL: 2-rank run did not run the 39 stages: $(cat "$out/two.json")"; exit 1; }
mpirun -n 2 --oversubscribe "$jamvib" run "$scene" --output-dir "$out/two" --no-figures --json | grep -q '"stages_run":0'
/usr/bin/python3 - "$out/one/fig3-mode12-sweep.h5" "$out/two/fig3-mode12-sweep.h5" <<'PY'
import sys, h5py, numpy as np
a, b = h5py.File(sys.argv[1]), h5py.File(sys.argv[2])
differ = []
def visit(name, obj):
    if isinstance(obj, h5py.Dataset) and not name.endswith("seconds"):
        x, y = a[name][()], b[name][()]
        same = np.array_equal(x, y, equal_nan=True) if x.dtype.kind in "fiu" else np.array_equal(x, y)
        if not same:
            differ.append(name)
a.visititems(visit)
assert not differ, f"1 vs 2 ranks differ in {differ[:5]}"
PY
echo "scene_mpi: 1 and 2 ranks identical"
