#!/usr/bin/env bash
# Files other tools read (issue 29, parts 3-4): every output file jamvib writes passes an
# H5MD 1.1 structure check written from the specification (h5md_check.py: /h5md, author,
# creator with the commit, units, connectivity reference); `vibrate --trajectory EVERY`
# streams /particles/all/{position,velocity}/{value,step,time} (frame 0 = the packing,
# time = step x dt, frames of two intervals agree where they share a step, the last frame
# = the final state of the run); hostile --trajectory and --author values exit 2 and leave
# no output; a killed run leaves nothing under the final name; mpirun -n 2 writes the same.
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
py=/usr/bin/python3
check="$(dirname "${BASH_SOURCE[0]}")/h5md_check.py"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
commit=$("$jamvib" --version | sed -n 's/.*commit \([0-9a-f]*\).*/\1/p')
[[ -n "$commit" ]] || fail "no commit in --version"

sp="$dir/with space 'and' \"quotes\""
mkdir -p "$sp"
expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-4 --seed 1 --output "$sp/p.h5"
expect_status 0 "$jamvib" modes "$sp/p.h5" --vectors --output "$dir/m.h5"
expect_status 0 "$jamvib" dos "$sp/p.h5" --bins 10 --output "$dir/d.h5"
expect_status 0 "$jamvib" model three-disk --output "$dir/three.h5" --force-map "$dir/map.h5"
expect_status 0 "$jamvib" sweep "$sp/p.h5" --mode 3 --energies 1e-16:1e-12:2 --periods 8 --bisection-tolerance 0 \
  --output "$dir/s.h5" --checkpoints "$dir/points" --keep-points
expect_status 0 "$jamvib" vibrate "$sp/p.h5" --mode 3 --energy 1e-14 --steps 4000 --output "$dir/v.h5"
$py "$check" --commit "$commit" "$sp/p.h5" "$dir/m.h5" "$dir/d.h5" "$dir/three.h5" "$dir/map.h5" "$dir/s.h5" \
  "$dir"/points/*.h5 "$dir/v.h5" || fail "H5MD check of the output files"

# The author: --author over $JAMVIB_AUTHOR over the login name.
expect_status 0 env JAMVIB_AUTHOR="Env Author" "$jamvib" pack -n 16 --delta-phi 1e-3 --output "$dir/a1.h5"
$py "$check" --author "Env Author" "$dir/a1.h5" || fail "\$JAMVIB_AUTHOR not recorded"
expect_status 0 env JAMVIB_AUTHOR="Env Author" "$jamvib" modes "$sp/p.h5" --author "O'Neil \"Q\" Smith" --output "$dir/a2.h5"
$py "$check" --author "O'Neil \"Q\" Smith" "$dir/a2.h5" || fail "--author not recorded"
for bad in "" "two
lines" "   " "$(printf 'a%.0s' {1..300})"; do
  expect_status 2 "$jamvib" pack -n 16 --delta-phi 1e-3 --author "$bad" --output "$dir/bad.h5"
  grep -q -- "--author" "$dir/err" || fail "--author '$bad': message does not name the flag: $(cat "$dir/err")"
  [[ -e "$dir/bad.h5" ]] && fail "--author '$bad' left an output"
done
expect_status 2 env JAMVIB_AUTHOR=$'tab\there' "$jamvib" pack -n 16 --delta-phi 1e-3 --output "$dir/bad.h5"
grep -q 'JAMVIB_AUTHOR' "$dir/err" || fail "\$JAMVIB_AUTHOR: message does not name the variable"

# Trajectories: two intervals of one run (37 is off the observers' sample grid).
run=(vibrate "$sp/p.h5" --mode 3 --energy 1e-14 --steps 4000 --observe vacf)
expect_status 0 "$jamvib" "${run[@]}" --trajectory 37 --output "$dir/t37.h5" --json
cp "$dir/out" "$dir/t37.json"
expect_status 0 "$jamvib" "${run[@]}" --trajectory 1000 --output "$dir/t1000.h5" --json
$py "$check" --commit "$commit" "$dir/t37.h5" "$dir/t1000.h5" || fail "H5MD check of the trajectories"
$py - "$sp/p.h5" "$dir/t37.h5" "$dir/t1000.h5" "$dir/t37.json" <<'PY' || fail "trajectory contents"
import json, sys, h5py, numpy as np
j = json.load(open(sys.argv[4]))
with h5py.File(sys.argv[1], "r") as p, h5py.File(sys.argv[2], "r") as a, h5py.File(sys.argv[3], "r") as b:
    x0 = p["/particles/all/position"][()]
    steps, dt = int(a.attrs["steps"]), float(a.attrs["timestep"])
    assert steps == j["steps"] >= 4000 and a.attrs["trajectory_every"] == 37  # whole sample intervals
    assert j["trajectory_frames"] == len(range(0, steps + 1, 37)) + (1 if steps % 37 else 0)
    for f, every in ((a, 37), (b, 1000)):
        for e in ("position", "velocity"):
            g = f["/particles/all/" + e]
            s, t, v = g["step"][()], g["time"][()], g["value"]
            want = list(range(0, steps + 1, every)) + ([steps] if steps % every else [])
            assert list(s) == want, (e, list(s)[:5], len(s))
            assert v.shape == (len(want), 32, 2) and v.chunks is not None and v.compression == "gzip"
            assert np.array_equal(t, s * dt), e                     # time = step x dt
        assert np.array_equal(f["/particles/all/position/value"][0], x0)  # frame 0 = the packing
        assert np.array_equal(f["/particles/all/diameter"][()], p["/particles/all/diameter"][()])
        assert np.array_equal(f["/particles/all/box/edges"][()], p["/particles/all/box/edges"][()])
        v0 = f["/particles/all/velocity/value"][0]
        # the kick: E = N (E/N) of kinetic energy at step 0, m = 1
        assert abs(0.5 * np.sum(v0 ** 2) / (32 * 1e-14) - 1) < 1e-12
    # Shared steps of the two files: the same state up to the rounding of split kicks
    # (1e-9 of the velocity scale; MdOptions::trajectory). The last frame of both is the
    # final state, reached by different splittings.
    va, vb = a["/particles/all/velocity/value"], b["/particles/all/velocity/value"]
    sa = list(a["/particles/all/velocity/step"][()])
    scale = np.abs(va[0]).max()
    for k, step in enumerate(b["/particles/all/velocity/step"][()]):
        if step in sa:
            assert np.abs(va[sa.index(step)] - vb[k]).max() < 1e-9 * scale, step
    assert np.abs(va[-1] - vb[-1]).max() < 1e-9 * scale
    xa, xb = a["/particles/all/position/value"][-1], b["/particles/all/position/value"][-1]
    assert np.abs(xa - xb).max() < 1e-12
    # Unwrapped positions: the motion is continuous (no jump by a box length).
    xs = a["/particles/all/position/value"][()]
    assert np.abs(np.diff(xs, axis=0)).max() < 1e-3
PY

# Hostile intervals: exit 2 naming the flag, no output.
for bad in 0 -1 1.5 nan inf abc 1e3 "" 99999999999999999999; do
  expect_status 2 "$jamvib" "${run[@]}" --trajectory "$bad" --output "$dir/bad.h5"
  grep -q -- "--trajectory" "$dir/err" || fail "--trajectory '$bad': message does not name the flag: $(cat "$dir/err")"
  [[ -e "$dir/bad.h5" ]] && fail "--trajectory '$bad' left an output"
done
# The output may not be the input, even with a trajectory.
expect_status 2 "$jamvib" "${run[@]}" --trajectory 10 --output "$sp/p.h5"
$py "$check" "$sp/p.h5" || fail "the input was touched"

# A killed run leaves nothing under the final name (the trajectory streams into a
# temporary), and the next writer of that name removes the dead run's temporary.
"$jamvib" vibrate "$sp/p.h5" --mode 3 --energy 1e-14 --steps 200000000 --observe none --trajectory 1000 \
  --output "$dir/killed.h5" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 100); do
  compgen -G "$dir/.killed.h5.tmp.*" >/dev/null && break
  sleep 0.1
done
sleep 1
kill -9 $pid; wait $pid 2>/dev/null
[[ -e "$dir/killed.h5" ]] && fail "a killed run left its output"
expect_status 0 "$jamvib" "${run[@]}" --trajectory 500 --output "$dir/killed.h5"
compgen -G "$dir/.killed.h5.tmp.*" >/dev/null && fail "the dead run's temporary was not removed"

# mpirun -n 2: rank 0 runs and writes; the file equals the serial one.
expect_status 0 mpirun -n 2 "$jamvib" "${run[@]}" --trajectory 1000 --output "$dir/t1000-np2.h5"
$py - "$dir/t1000.h5" "$dir/t1000-np2.h5" <<'PY' || fail "mpirun -n 2 trajectory differs"
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "r") as a, h5py.File(sys.argv[2], "r") as b:
    for k in ("position/value", "position/step", "velocity/value", "velocity/time"):
        assert np.array_equal(a["/particles/all/" + k][()], b["/particles/all/" + k][()]), k
PY
echo "h5md: ok"
