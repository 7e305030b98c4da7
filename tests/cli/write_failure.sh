# An output that cannot be written (here: a file-size limit, ulimit -f) is a failure of the
# system, not of the input: exit status 1 with one message naming the output and the reason,
# no output and no temporary left, and no crash at exit (HDF5 1.10 used to crash in its
# shutdown after a failed close: status 139). On one rank and under mpirun -n 2.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
jamvib=$1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
# PMIx keeps its data in shared-memory files by default, which a file-size limit also stops.
export PMIX_MCA_gds=hash
out="$dir/with space/it's"
mkdir -p "$out"
P=$dir/p.h5
"$jamvib" pack -n 256 --delta-phi 1e-3 --seed 3 -o "$P" >/dev/null || fail "cannot make the packing"
# The full mode file of N = 256: 2N x 2N doubles, about 2 MB.
"$jamvib" modes "$P" --all --vectors -o "$dir/full.h5" >/dev/null || fail "modes without a limit"
[[ $(stat -c %s "$dir/full.h5") -gt 1000000 ]] || fail "the mode file is smaller than the limits below"

# limited KB LAUNCH OUTPUT command...: under ulimit -f KB, exit 1 with the output and "File too
# large" named once, nothing at OUTPUT and no temporary under $out.
limited() {
  local kb=$1 launch=$2 output=$3; shift 3
  if [[ $launch == one ]]; then
    (ulimit -f "$kb" && exec timeout 120 "$@") >"$dir/out" 2>"$dir/err"
  else
    # The limit inside each rank only (mpirun's own files are not limited), and no shared-memory
    # transport (its segments are files too).
    timeout 120 mpirun -n 2 --oversubscribe --mca btl self,tcp bash -c 'ulimit -f "$0" && exec "$@"' "$kb" "$@" \
      >"$dir/out" 2>"$dir/err"
  fi
  local got=$?
  [[ $got == 1 ]] || fail "[$launch, $kb KB] '$*' exited $got, expected 1: $(head -c 800 "$dir/err")"
  local name
  name=$(basename "$output")
  local n
  n=$(grep -F -- "$name" "$dir/err" | grep -cF "File too large")
  [[ $n == 1 ]] || fail "[$launch, $kb KB] '$*': the output and the reason are named $n times: $(head -c 800 "$dir/err")"
  [[ ! -e $output ]] || fail "[$launch, $kb KB] '$*' left its output"
  local left
  left=$(find "$out" -name '*.tmp.*')
  [[ -z $left ]] || fail "[$launch, $kb KB] '$*' left temporaries: $left"
}

for launch in one mpi; do
  # Limits that stop the file in its first metadata, in the vectors, and near its end.
  for kb in 8 200 1800; do
    limited $kb $launch "$out/m.h5" "$jamvib" modes "$P" --all --vectors -o "$out/m.h5"
  done
done
# A streamed output (the trajectory is written frame by frame) and a packing.
limited 100 one "$out/v.h5" "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --trajectory 1 --steps 400 -o "$out/v.h5"
limited 4 one "$out/k.h5" "$jamvib" pack -n 256 --delta-phi 1e-3 -o "$out/k.h5"
# Below the limit the same commands write their output (the limit is what fails them).
(ulimit -f 4000 && exec "$jamvib" modes "$P" --all --vectors -o "$out/m.h5") >/dev/null 2>"$dir/err" \
  || fail "under a limit above the file's size: $(cat "$dir/err")"
/usr/bin/python3 - "$out/m.h5" "$dir/full.h5" <<'EOF2' || fail "the file written under a limit differs from the one written without"
import sys, h5py, numpy as np
a, b = (h5py.File(p, "r") for p in sys.argv[1:])
for name in ("modes/eigenvalues", "modes/eigenvectors"):
    assert np.array_equal(a[name][()], b[name][()]), name  # the same solve, written twice
EOF2
echo "ok"
