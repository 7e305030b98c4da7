#!/usr/bin/env bash
# jamvib export: the LAMMPS data file gives LAMMPS the same system (its potential energy,
# from the exported table and input script, equals jamvib's), extended XYZ and text hold the
# same positions and diameters; both XYZ and LAMMPS files read back as packings; bad input is
# refused (exit 2, nothing written).
set -u
jamvib=$1
root=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
packing="$root/data/packings/n32-dphi1e-4-seed16.h5"
mkdir -p "$dir/a folder"
expect_status 0 "$jamvib" pack -n 64 --delta-phi 1e-3 --seed 2 --alpha 1.5 --output "$dir/hertz.h5"
for p in "$packing" "$dir/hertz.h5"; do
  out="$dir/a folder/it's.data"
  expect_status 0 "$jamvib" export "$p" --format lammps-data --output "$out" --json
  energy=$(/usr/bin/python3 -c 'import json,sys; print(repr(json.load(open(sys.argv[1]))["potential_energy"]))' "$dir/out")
  for f in "$out" "$out.table" "$out.in"; do [[ -s $f ]] || fail "lammps-data did not write $f"; done
  if command -v lmp >/dev/null; then
    # Tolerance 1e-10 relative: the spline table's interpolation error is (h/delta)^4 of the
    # energy with h = 2 delta_max sigma / 4000, far below 1e-10; what remains is the
    # rounding of the two sums over ~100 pairs (~1e-14).
    (cd "$dir/a folder" && lmp -in "it's.data.in" -log none -echo none) > "$dir/lmp.out" 2>&1 || fail "lmp failed: $(tail -5 "$dir/lmp.out")"
    /usr/bin/python3 - "$dir/lmp.out" "$energy" <<'PY' || fail "LAMMPS energy differs from jamvib's for $p"
import sys
lines = open(sys.argv[1]).read().splitlines()
k = next(i for i, l in enumerate(lines) if l.split()[:2] == ["Step", "PotEng"])
pe, want = float(lines[k + 1].split()[1]), float(sys.argv[2])
assert abs(pe / want - 1) < 1e-10, (pe, want)
print("lammps pe", pe, "jamvib", want)
PY
  else
    echo "lmp not installed: LAMMPS energy not compared"
  fi
done
expect_status 0 "$jamvib" export "$packing" --format xyz --output "$dir/p.xyz"
expect_status 0 "$jamvib" export "$packing" --format text --output "$dir/p.txt"
/usr/bin/python3 - "$packing" "$dir/p.xyz" "$dir/p.txt" <<'PY' || fail "xyz or text content"
import sys, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
x = f["particles/all/position"][()]
L = f["particles/all/box/edges"][()]
d = f["particles/all/diameter"][()]
lines = open(sys.argv[2]).read().splitlines()
lattice = [float(v) for v in lines[1].split('Lattice="')[1].split('"')[0].split()]
assert int(lines[0]) == len(d) and 'pbc="T T F"' in lines[1] and lattice == [L[0], 0, 0, 0, L[1], 0, 0, 0, 1], lines[1]
rows = [l.split() for l in lines[2:]]
xyz = np.array([[float(r[1]), float(r[2])] for r in rows])
assert np.array_equal(xyz, x - L * np.floor(x / L)) and np.array_equal([float(r[4]) for r in rows], d)
t = np.loadtxt(sys.argv[3])
assert np.array_equal(t[:, :2], x) and np.array_equal(t[:, 2], d)  # %.17g: exact round trip
print("xyz and text ok")
PY
# Import: every reading command takes the exported extended XYZ and LAMMPS data files (the
# contacts and rattlers recomputed from the positions, the source recorded). Positions
# round-trip exactly, so the spectrum is the HDF5 file's to rounding (1e-12 relative: the
# same matrix assembled from the same doubles; the network recomputed from them is the
# stored one).
expect_status 0 "$jamvib" export "$packing" --format lammps-data --output "$dir/p.data"
expect_status 0 "$jamvib" modes "$packing" --output "$dir/m-h5.h5"
for f in "$dir/p.xyz" "$dir/p.data"; do
  expect_status 0 "$jamvib" info "$f" --json
  expect_status 0 "$jamvib" modes "$f" --output "$dir/m-imp.h5"
  /usr/bin/python3 - "$dir/m-h5.h5" "$dir/m-imp.h5" <<'PY' || fail "modes of imported $f differ"
import sys, h5py, numpy as np
a, b = (h5py.File(x, "r")["modes/eigenvalues"][()] for x in sys.argv[1:3])
assert a.shape == b.shape and np.max(np.abs(b / a - 1)) < 1e-12, np.max(np.abs(b / a - 1))
PY
done
expect_status 0 "$jamvib" pack --from "$dir/p.xyz" --alpha 1.5 --output "$dir/from-xyz.h5"
/usr/bin/python3 -c 'import h5py,sys; a=h5py.File(sys.argv[1])["parameters"].attrs["imported_from"]; assert (a.decode() if isinstance(a, bytes) else a).startswith("xyz:"), a' "$dir/from-xyz.h5" ||
  fail "pack --from an XYZ file does not record its source"
# Files that lie: more disks declared than lines; an atomic LAMMPS file without diameters.
{ echo 40; sed -n 2p "$dir/p.xyz"; sed -n '3,10p' "$dir/p.xyz"; } > "$dir/short.xyz"
expect_status 2 "$jamvib" info "$dir/short.xyz"
grep -q "short.xyz" "$dir/err" && grep -q "ends after 8 of 40" "$dir/err" || fail "short XYZ: $(cat "$dir/err")"
sed 's/  # diameter.*$//; 1s/diameters:.*$//' "$dir/p.data" > "$dir/nodiam.data"
expect_status 2 "$jamvib" info "$dir/nodiam.data"
grep -q "no diameter for type" "$dir/err" || fail "LAMMPS file without diameters: $(cat "$dir/err")"
# Bad input: unknown format, output = input, a double-sided law, a quote in a LAMMPS file name.
expect_status 2 "$jamvib" export "$packing" --format pdb --output "$dir/x.pdb"
grep -q -- "--format" "$dir/err" || fail "unknown format not named"
cp "$packing" "$dir/in.h5"
before=$(md5sum < "$dir/in.h5")
expect_status 2 "$jamvib" export "$dir/in.h5" --format xyz --output "$dir/in.h5"
[[ $(md5sum < "$dir/in.h5") == "$before" ]] || fail "export overwrote its input"
expect_status 2 "$jamvib" export "$packing" --format lammps-data --output "$dir/q\"uote.data"
[[ ! -e "$dir/q\"uote.data" ]] || fail "a refused export left a file"
expect_status 2 "$jamvib" export "$packing" --format xyz --output "$dir/no/such/dir/p.xyz"
echo "export: ok"
