#!/bin/bash
# jamvib modes --vectors under mpirun: each rank keeps its own disks' entries and the ranks
# write the mode file together (write_modes_collective, parallel HDF5). The 2-rank files of
# both layouts against the 1-rank file; hostile cases: an output path with spaces and quotes,
# the output naming the input packing (refused, the input intact), a missing directory or a
# directory as the output, SIGTERM to mpirun midway (no temporary left, no output).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
mpi="mpirun -n 2 --oversubscribe"
# Δφ = 1e-3: a packing with rattlers (their entries must stay 0 in every rank's share).
"$jamvib" pack -n 600 --delta-phi 1e-3 --seed 4 -o "$dir/p.h5" >/dev/null || fail "pack"
P=$dir/p.h5
before=$(md5sum <"$P")
"$jamvib" modes "$P" --lowest 20 --vectors --solver slepc --output "$dir/serial.h5" >/dev/null || fail "1 rank"
"$jamvib" modes "$P" --all --solver dense --output "$dir/dense.h5" >/dev/null || fail "dense (the gaps)"
mkdir "$dir/out dir" || fail "mkdir"
for layout in distributed replicated; do
  $mpi "$jamvib" modes "$P" --lowest 20 --vectors --solver slepc --layout $layout \
    --output "$dir/out dir/it's \"$layout\" modes.h5" --json >"$dir/$layout.json" || fail "--layout $layout on 2 ranks"
done
# Eigenvalues to 1e-9 k_max (Krylov–Schur at tolerance 1e-12, as the MPI spectrum tests);
# vectors up to sign within the Davis–Kahan bound sin θ ≤ ‖r‖/δ of both solves' residuals and
# each mode's gap δ to the others (from the dense spectrum), plus 1e-12 for the rounding of
# unit vectors; rattler entries exactly 0; the same attributes as the 1-rank file.
/usr/bin/python3 - "$dir" <<'PY' || fail "2-rank files against the 1-rank file"
import json, sys, h5py, numpy as np
d = sys.argv[1]
with h5py.File(d + "/dense.h5") as f:
    kd = f["/modes/eigenvalues"][()]; kmax = f["/modes"].attrs["k_max"]
with h5py.File(d + "/p.h5") as f:
    r = f["/particles/all/rattler"][()]
    rattler = (r if r.ndim == 1 else r[-1]).astype(bool)
assert rattler.sum() > 0, "the packing has no rattlers"
with h5py.File(d + "/serial.h5") as a:
    ka, va, ra = a["/modes/eigenvalues"][()], a["/modes/eigenvectors"][()], a["/modes/residuals"][()]
    attrs_a, root_a = dict(a["/modes"].attrs), dict(a.attrs)
gap = np.minimum(np.r_[np.inf, np.diff(kd)][:20], np.diff(kd)[:20])
for layout in ("distributed", "replicated"):
    j = json.load(open(f"{d}/{layout}.json"))
    assert j["layout"] == layout and j["ranks"] == 2 and j["modes"] == 20, j
    with h5py.File(f'{d}/out dir/it\'s "{layout}" modes.h5') as b:
        kb, vb, rb = b["/modes/eigenvalues"][()], b["/modes/eigenvectors"][()], b["/modes/residuals"][()]
        attrs_b, root_b = dict(b["/modes"].attrs), dict(b.attrs)
    assert vb.shape == va.shape == (20, 1200), vb.shape
    assert np.abs(ka - kb).max() < 1e-9 * kmax, np.abs(ka - kb).max()
    sign = np.sign(np.sum(va * vb, axis=1))
    worst = np.abs(va - sign[:, None] * vb).max(axis=1)
    bound = 2 * (ra + rb) / gap + 1e-12
    assert np.all(worst <= bound), (layout, worst, bound)
    assert np.all(vb.reshape(20, 600, 2)[:, rattler] == 0), layout
    for key in ("n_particles", "n_rattlers", "n_dof", "n_zero_removed", "solver", "packing", "certified"):
        assert attrs_a[key] == attrs_b[key], (layout, key, attrs_a[key], attrs_b[key])
    assert root_a == root_b, (root_a, root_b)  # accuracy and expected_error_* (rank 0 adds them)
PY
[[ $(ls -A "$dir/out dir" | wc -l) == 2 ]] || fail "left in the output directory: $(ls -A "$dir/out dir")"

# The output naming the input (also by another spelling of its path): refused before the
# solve, exit 2 naming the file, the input unchanged.
ln -s "$P" "$dir/link.h5" || fail "ln"
for same in "$P" "$dir/./p.h5" "$dir/link.h5"; do
  expect_status 2 $mpi "$jamvib" modes "$P" --lowest 20 --vectors --solver slepc --layout distributed --output "$same"
  grep -q "input file" "$dir/err" || fail "output = input ($same): $(cat "$dir/err")"
done
[[ $(md5sum <"$P") == "$before" ]] || fail "the input packing was changed"
# An output in a missing directory, or naming a directory: exit 2 on 2 ranks, named once.
expect_status 2 $mpi "$jamvib" modes "$P" --lowest 5 --vectors --layout distributed --output "$dir/missing/m.h5"
grep -q "directory $dir/missing does not exist" "$dir/err" || fail "missing directory: $(cat "$dir/err")"
[[ $(grep -c "jamvib modes: error" "$dir/err") == 1 ]] || fail "the error is not printed once: $(cat "$dir/err")"
expect_status 2 $mpi "$jamvib" modes "$P" --lowest 5 --vectors --layout distributed --output "$dir/out dir"
grep -q "is a directory" "$dir/err" || fail "output is a directory: $(cat "$dir/err")"

# SIGTERM to mpirun midway (it passes the signal on to the ranks): each rank removes the
# temporaries it registered, nothing is left under the output's name.
mkdir "$dir/killed" || fail "mkdir"
# Every mode by slices: the longest solve of this packing (about 1.5 s after the temporary
# appears), so that the signal lands before the commit.
$mpi "$jamvib" modes "$P" --range 0:1e9 --vectors --solver slepc --layout distributed \
  --output "$dir/killed/k.h5" >/dev/null 2>&1 &
pid=$!
for _ in $(seq 3000); do  # up to 30 s: mpirun starts slowly on a loaded machine
  compgen -G "$dir/killed/.k.h5.tmp.*" >/dev/null && break
  sleep 0.01
done
compgen -G "$dir/killed/.k.h5.tmp.*" >/dev/null || fail "no temporary appeared"
sleep 0.1
kill -TERM "$pid"
wait "$pid"
status=$?
[[ $status != 0 ]] || fail "the run ended before the signal (status 0): the test is void"
sleep 0.5  # ranks may still be exiting after mpirun
[[ -z $(ls -A "$dir/killed") ]] || fail "SIGTERM left: $(ls -A "$dir/killed")"

# MUMPS controls that are no number, or outside MUMPS's domain for the order and the
# workspace: exit 2 naming the option, before any factor (a negative relaxation once gave
# wrong inertia counts), and no output.
for bad in "-mat_mumps_icntl_7 99" "-mat_mumps_icntl_14 -5" "-mat_mumps_icntl_14 abc" "-st_mat_mumps_cntl_1 nan"; do
  expect_status 2 $mpi "$jamvib" modes "$P" --lowest 20 --layout distributed --output "$dir/bad opt.h5" $bad
  grep -q -- "${bad%% *}" "$dir/err" || fail "$bad: the message does not name the option: $(cat "$dir/err")"
  [[ ! -e "$dir/bad opt.h5" ]] || fail "$bad: an output was written"
done
echo OK
