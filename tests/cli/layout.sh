#!/bin/bash
# jamvib modes --layout / --memory-per-rank / --plan: the plan solves nothing and writes
# nothing; auto takes the replicated layout where it fits the budget and the distributed one
# where only that fits (a range, whose slices are the smaller distributed); both layouts and
# auto on 2 ranks give the dense eigenvalues; bad values of the new flags exit 2 naming the
# flag and leave no output.
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
mpi="mpirun -n 2 --oversubscribe"
"$jamvib" pack -n 600 --delta-phi 1e-2 --seed 4 -o "$dir/p.h5" >/dev/null || fail "pack"
P=$dir/p.h5

# The plan: one line of JSON on 1 rank (one layout) and on 2 ranks (both, replicated first).
"$jamvib" modes "$P" --lowest 10 --solver slepc --plan --json >"$dir/plan1" || fail "--plan on 1 rank"
$mpi "$jamvib" modes "$P" --lowest 10 --solver slepc --plan --json >"$dir/plan2" || fail "--plan on 2 ranks"
expect_status 0 "$jamvib" modes "$P" --lowest 10 --solver slepc --plan
grep -q "predicted peak" "$dir/out" && grep -q "why:" "$dir/out" || fail "--plan text: $(cat "$dir/out")"
/usr/bin/python3 - "$dir/plan1" "$dir/plan2" <<'PY' || fail "plan JSON"
import json, sys
one, two = (json.load(open(f)) for f in sys.argv[1:3])
assert one["plan"] and one["ranks"] == 1 and len(one["candidates"]) == 1, one
assert one["solver"] == "shift-invert" and one["route"] == "row-split" and one["fits"], one
assert two["ranks"] == 2 and [c["layout"] for c in two["candidates"]] == ["replicated", "distributed"], two
# A 600-disk problem fits any node: auto takes the faster, replicated layout.
assert two["layout"] == "replicated" and two["fits"] and two["memory_per_rank_bytes"] > 0, two
assert two["rows"] % 2 == 0 and two["nonzeros"] > two["rows"] and two["factor_entries"] > two["rows"], two
PY
[ -z "$(ls "$dir" | grep -v '^p.h5$\|^plan\|^out$\|^err$')" ] || fail "--plan wrote a file: $(ls "$dir")"

# A budget between the two predictions: auto takes the smaller layout, and says why; below
# both, the smaller, also said. For a range (slicing), each replicated rank holds a slice's
# basis whole, so distributed is the smaller on 2 ranks.
R="--range 0:0.25 --solver slicing"
$mpi "$jamvib" modes "$P" $R --plan --json >"$dir/planr" || fail "--plan of a range on 2 ranks"
read -r rep dist < <(/usr/bin/python3 -c 'import json,sys; c=json.load(open(sys.argv[1]))["candidates"]; print(int(c[0]["predicted_peak_bytes_per_rank"]), int(c[1]["predicted_peak_bytes_per_rank"]))' "$dir/planr")
[ "$dist" -lt "$rep" ] || fail "slicing: distributed predicted no smaller than replicated ($dist >= $rep)"
mid=$(( (rep + dist) / 2 ))
$mpi "$jamvib" modes "$P" $R --plan --json --memory-per-rank "$mid" >"$dir/plan3" || fail "plan mid"
/usr/bin/python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); assert j["layout"]=="distributed" and j["fits"] and "replicated would need" in j["reason"], j' "$dir/plan3" ||
  fail "budget between: $(cat "$dir/plan3")"
$mpi "$jamvib" modes "$P" --lowest 10 --solver slepc --plan --memory-per-rank 1K >"$dir/out" || fail "plan 1K"
grep -q "no layout fits" "$dir/out" || fail "budget below both: $(cat "$dir/out")"

# Both layouts on 2 ranks and auto with the middle budget against dense: equal to 1e-9 k_max,
# as the MPI spectrum tests (rounding of the factorizations ~1e-15 k_max, iterative tolerance
# 1e-12 relative).
"$jamvib" modes "$P" --lowest 10 --solver dense --output "$dir/d.h5" >/dev/null || fail "dense"
for layout in replicated distributed; do
  $mpi "$jamvib" modes "$P" --lowest 10 --solver slepc --layout $layout --output "$dir/$layout.h5" --json >"$dir/$layout.json" ||
    fail "--layout $layout on 2 ranks"
done
"$jamvib" modes "$P" --range 0:0.25 --solver dense --output "$dir/dr.h5" >/dev/null || fail "dense range"
$mpi "$jamvib" modes "$P" $R --memory-per-rank "$mid" --output "$dir/auto.h5" --json >"$dir/auto.json" ||
  fail "auto with a budget"
/usr/bin/python3 - "$dir" <<'PY' || fail "layouts against dense"
import json, sys, h5py, numpy as np
d = sys.argv[1]
with h5py.File(d + "/d.h5") as f:
    kd = f["/modes/eigenvalues"][()]; kmax = f["/modes"].attrs["k_max"]
with h5py.File(d + "/dr.h5") as f:
    kr = f["/modes/eigenvalues"][()]
assert kr.size >= 10, kr.size  # enough modes that a missed or extra one shows
for name, layout, ref in (("replicated", "replicated", kd), ("distributed", "distributed", kd),
                          ("auto", "distributed", kr)):
    j = json.load(open(f"{d}/{name}.json"))
    assert j["layout"] == layout and j["ranks"] == 2 and len(j["peak_memory_bytes_per_rank"]) == 2, j
    assert all(p > 0 for p in j["peak_memory_bytes_per_rank"]), j
    with h5py.File(f"{d}/{name}.h5") as f:
        k = f["/modes/eigenvalues"][()]
    assert k.shape == ref.shape and np.max(np.abs(k - ref)) < 1e-9 * kmax, (name, k.shape, ref.shape)
PY

# Bad values: status 2, the flag named, no output file.
for m in -1 0 nan inf -inf abc 1X 1e400 "" "2 G" 0.1; do
  expect_status 2 "$jamvib" modes "$P" --lowest 5 --memory-per-rank "$m" --output "$dir/x.h5"
  grep -q -- "--memory-per-rank" "$dir/err" || fail "--memory-per-rank '$m': $(cat "$dir/err")"
done
for l in bogus "" Replicated "auto "; do
  expect_status 2 "$jamvib" modes "$P" --lowest 5 --layout "$l" --output "$dir/x.h5"
  grep -q -- "--layout" "$dir/err" || fail "--layout '$l': $(cat "$dir/err")"
done
expect_status 2 "$jamvib" modes "$P" --lowest 5 --plan --output "$dir/x.h5"
grep -q -- "--plan" "$dir/err" || fail "--plan with --output: $(cat "$dir/err")"
expect_status 2 "$jamvib" modes "$P" --lowest 5 --plan --output "$P"
grep -q -- "--plan" "$dir/err" || fail "--plan with --output = input: $(cat "$dir/err")"
expect_status 2 $mpi "$jamvib" modes "$P" --lowest 5 --plan --layout sideways
grep -q -- "--layout" "$dir/err" || fail "--layout on 2 ranks: $(cat "$dir/err")"
expect_status 2 "$jamvib" modes "$dir/missing.h5" --plan
grep -q "missing.h5" "$dir/err" || fail "--plan of a missing file: $(cat "$dir/err")"
[ -e "$dir/x.h5" ] && fail "bad input left an output file"
/usr/bin/python3 -c 'import h5py,sys; h5py.File(sys.argv[1])["/particles"]' "$P" || fail "the input was damaged"
"$jamvib" modes --help | grep -q -- "--memory-per-rank" || fail "--help"
echo OK
