#!/usr/bin/env bash
# --accuracy fast|default|paper (issue 30): each preset sets what the command line left unset
# (explicit flags win), the output files carry the level and the expected errors, scenes take
# [accuracy] preset or target, and bad input exits 2 with one message naming flag or key.
set -u
jamvib=$1
src=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
packing="$src/data/packings/n32-dphi1e-4-seed16.h5"
attr() {  # attr FILE NAME: a root attribute
  /usr/bin/python3 -c "import h5py,sys; v=h5py.File(sys.argv[1],'r').attrs[sys.argv[2]]; print(v.decode() if isinstance(v, bytes) else v)" "$1" "$2"
}

# pack: paper refines in extended precision (position_low stored) and says so.
expect_status 0 "$jamvib" pack -n 16 --delta-phi 1e-3 --seed 2 --accuracy paper --output "$dir/paper.h5" --json
grep -q '"extended_precision"' "$dir/out" || fail "pack --accuracy paper did not refine in extended precision"
[ "$(attr "$dir/paper.h5" accuracy)" = paper ] || fail "pack: accuracy attribute"
/usr/bin/python3 - "$dir/paper.h5" <<'PY' || fail "pack: expected errors"
import h5py, sys
f = h5py.File(sys.argv[1], "r")
assert "position_low" in f["particles/all"], list(f["particles/all"])
# The paper row of lib/core/accuracy.cpp: P to 1.5e-4 (Δφ tolerance 1e-4 times α <= 1.5).
assert abs(f.attrs["expected_error_pressure"] - 1.5e-4) < 1e-12, dict(f.attrs)
assert f.attrs["expected_error_force_balance"] > 0
PY
expect_status 0 "$jamvib" pack -n 16 --delta-phi 1e-3 --seed 2 --accuracy fast --output "$dir/fast.h5" --json
/usr/bin/python3 - "$dir/out" <<'PY' || fail "pack --accuracy fast: delta_phi outside its tolerance (1e-2)"
import json, sys
j = json.load(open(sys.argv[1]))
assert "extended_precision" not in j and abs(j["delta_phi"] / 1e-3 - 1) <= 1e-2, j
PY
[ "$(attr "$dir/fast.h5" accuracy)" = fast ] || fail "pack --accuracy fast: attribute"

# modes: the preset's tolerance unless --tolerance is given.
expect_status 0 "$jamvib" modes "$packing" --lowest 4 --solver slepc --accuracy fast --output "$dir/m.h5" --json
grep -q '"tolerance":1e-08' "$dir/out" || fail "modes --accuracy fast: tolerance $(cat "$dir/out")"
expect_status 0 "$jamvib" modes "$packing" --lowest 4 --solver slepc --accuracy fast --tolerance 1e-10 \
  --output "$dir/m.h5" --json
grep -q '"tolerance":1e-10' "$dir/out" || fail "modes: an explicit --tolerance must win over --accuracy"
[ "$(attr "$dir/m.h5" accuracy)" = fast ] || fail "modes: accuracy attribute"
attr "$dir/m.h5" expected_error_frequencies >/dev/null || fail "modes: expected error attribute"

# vibrate: dt from the preset, an explicit --dt-fraction wins. The file's timestep and
# omega_max give the fraction back: dt = fraction * 2 pi / omega_max.
frac() { /usr/bin/python3 -c "import h5py,math,sys; f=h5py.File(sys.argv[1],'r'); print('%.6f' % (f.attrs['timestep']*f.attrs['omega_max']/(2*math.pi)))" "$1"; }
expect_status 0 "$jamvib" vibrate "$packing" --mode 3 --energy 1e-12 --periods 2 --accuracy fast -o "$dir/v.h5"
[ "$(frac "$dir/v.h5")" = 0.033333 ] || fail "vibrate --accuracy fast: dt fraction $(frac "$dir/v.h5"), expected 1/30"
[ "$(attr "$dir/v.h5" accuracy)" = fast ] || fail "vibrate: accuracy attribute"
expect_status 0 "$jamvib" vibrate "$packing" --mode 3 --energy 1e-12 --periods 2 --accuracy fast --dt-fraction 0.01 \
  -o "$dir/v.h5"
[ "$(frac "$dir/v.h5")" = 0.010000 ] || fail "vibrate: explicit --dt-fraction must win, got $(frac "$dir/v.h5")"

# sweep: the preset's bisection tolerance, or the explicit one.
expect_status 0 "$jamvib" sweep "$packing" --mode 12 --energies 1e-12:1e-10:3 --periods 4 --accuracy fast -o "$dir/s.h5"
[ "$(attr "$dir/s.h5" bisection_tolerance)" = 0.03 ] || fail "sweep --accuracy fast: bisection tolerance"
expect_status 0 "$jamvib" sweep "$packing" --mode 12 --energies 1e-12:1e-10:3 --periods 4 --accuracy fast \
  --bisection-tolerance 0.05 -o "$dir/s.h5"
[ "$(attr "$dir/s.h5" bisection_tolerance)" = 0.05 ] || fail "sweep: explicit --bisection-tolerance must win"
attr "$dir/s.h5" expected_error_critical_energy >/dev/null || fail "sweep: expected E_c error attribute"

# Under mpirun the distributed solvers and the sweep's ranks write one file, with its attributes.
mpirun -n 2 --oversubscribe "$jamvib" modes "$packing" --lowest 4 --solver slepc --accuracy paper \
  --output "$dir/m2.h5" --json > "$dir/m2.json" 2> "$dir/m2.err" || fail "mpirun modes --accuracy: $(cat "$dir/m2.err")"
grep -q '"tolerance":1e-14' "$dir/m2.json" || fail "mpirun modes --accuracy paper: tolerance"
[ "$(attr "$dir/m2.h5" accuracy)" = paper ] || fail "mpirun modes: accuracy attribute"
mpirun -n 2 --oversubscribe "$jamvib" sweep "$packing" --mode 12 --energies 1e-12:1e-10:3 --periods 4 --accuracy paper \
  -o "$dir/s2.h5" > /dev/null 2> "$dir/s2.err" || fail "mpirun sweep --accuracy: $(cat "$dir/s2.err")"
[ "$(attr "$dir/s2.h5" bisection_tolerance)" = 0.001 ] || fail "mpirun sweep --accuracy paper: bisection tolerance"
# A preset changes nothing about which files may be written: the input is never the output.
cp "$dir/paper.h5" "$dir/in.h5"
expect_status 2 "$jamvib" pack --from "$dir/in.h5" --accuracy paper --output "$dir/in.h5"
cmp -s "$dir/paper.h5" "$dir/in.h5" || fail "pack --from X --output X --accuracy paper changed its input"

# --help states the expected errors of each level.
for sub in pack modes vibrate sweep run plan; do
  expect_status 0 "$jamvib" $sub --help
  grep -q "Expected relative errors: fast:" "$dir/out" || fail "$sub --help lacks the expected errors"
done

# Hostile values: an unknown level, an empty one.
for bad in turbo "" "FAST" "paper;rm"; do
  expect_status 2 "$jamvib" modes "$packing" --accuracy "$bad" --output "$dir/bad.h5"
  grep -q -- "--accuracy" "$dir/err" || fail "modes --accuracy '$bad': the message does not name the flag"
done
[ -e "$dir/bad.h5" ] && fail "a refused --accuracy left an output file"
expect_status 2 "$jamvib" modes "$packing" --lowest 4 --tolerance nan --output "$dir/bad.h5"
expect_status 2 "$jamvib" modes "$packing" --lowest 4 --tolerance -1 --output "$dir/bad.h5"
expect_status 2 "$jamvib" pack -n 16 --delta-phi 1e-3 --accuracy turbo --output "$dir/bad.h5"

# Scenes: [accuracy] target picks the cheapest preset whose expected error of the headline
# (E_c for a sweep) is within it; plan prints it with the predicted time.
scene() {  # scene FILE ACCURACY-LINES
  cat > "$1" <<TOML
[scene]
name = "acc"
description = "accuracy presets"
[system]
kind = "files"
files = ["$packing"]
[sweep]
perturbation = "mode"
mode = 12
energy_min = 1e-16
energy_max = 1e-5
points = 8
periods = 16
segment_periods = 8
[output]
figures = false
$2
TOML
}
for case in "1e-3 paper" "1e-2 default" "2e-2 fast"; do
  set -- $case
  scene "$dir/t.toml" "[accuracy]
target = $1"
  expect_status 0 "$jamvib" plan "$dir/t.toml" --output-dir "$dir" --json
  /usr/bin/python3 - "$dir/out" "$2" "$1" <<'PY' || fail "plan with target $1: $(cat "$dir/out")"
import json, sys
j = json.load(open(sys.argv[1]))
a = j["accuracy"]
assert a["level"] == sys.argv[2] and a["headline"] == "critical_energy", a
assert a["expected_error"] <= float(sys.argv[3]) and a["target"] == float(sys.argv[3]), a
assert j["predicted_seconds"] > 0 and all(s["predicted_seconds"] > 0 for s in j["stages"]), j
PY
done
# The text plan names the settings and the expected error; --accuracy replaces the table.
expect_status 0 "$jamvib" plan "$dir/t.toml" --output-dir "$dir" --accuracy paper
grep -q "accuracy paper (--accuracy paper)" "$dir/out" || fail "plan --accuracy: $(cat "$dir/out")"
grep -q "expected relative error of critical_energy: 0.0005" "$dir/out" || fail "plan: expected error line"
grep -q "predicted time" "$dir/out" || fail "plan: predicted time"
# run --accuracy replaces the scene's table too, and the result file says which level ran.
mkdir -p "$dir/run"
expect_status 0 "$jamvib" run "$dir/t.toml" --output-dir "$dir/run" --accuracy fast --json
grep -q '"accuracy":"fast"' "$dir/out" || fail "run --accuracy fast: $(cat "$dir/out")"
[ "$(attr "$dir/run/acc.h5" accuracy)" = fast ] || fail "run --accuracy fast: result attribute"
[ "$(attr "$dir/run/acc.h5" expected_error_critical_energy)" = 0.015 ] || fail "run: expected E_c error attribute"
# plan answers in well under a second of CPU (wall time on a loaded machine is not its own).
cpu=$( { /usr/bin/time -f "%U %S" "$jamvib" plan "$dir/t.toml" --output-dir "$dir" >/dev/null; } 2>&1 | tail -1)
/usr/bin/python3 -c "import sys; u, s = map(float, sys.argv[1:]); sys.exit(0 if u + s < 1 else 1)" $cpu ||
  fail "plan took $cpu s of CPU"

# Hostile [accuracy] tables: exit 2, "FILE:LINE:COLUMN: [accuracy] ..." naming the key.
while IFS='|' read -r lines want; do
  scene "$dir/bad.toml" "$(printf '[accuracy]\n%b' "$lines")"
  expect_status 2 "$jamvib" plan "$dir/bad.toml" --output-dir "$dir"
  grep -qF -- "$want" "$dir/err" || fail "[accuracy] '$lines': message '$(cat "$dir/err")' lacks '$want'"
  grep -q "bad.toml:" "$dir/err" || fail "[accuracy] '$lines': the message does not name the file"
done <<'CASES'
target = 0|[accuracy] target: expected a relative error > 0, got 0
target = -1e-3|[accuracy] target: expected a relative error > 0
target = nan|[accuracy] target: expected a relative error > 0, got nan
target = inf|[accuracy] target: expected a relative error > 0, got inf
target = "1e-3"|[accuracy] target: expected a number
target = 2|(>= 1) asks for nothing
target = 1e-9|is below what the paper accuracy reaches (critical_energy 0.0005)
preset = "turbo"|[accuracy] preset
preset = 3|[accuracy] preset
preset = "fast"\ntarget = 1e-3|give preset or target, not both
precision = 1e-3|[accuracy] unknown key 'precision'
|expected preset
CASES
echo OK
