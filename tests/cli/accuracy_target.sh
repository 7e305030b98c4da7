#!/usr/bin/env bash
# A scene's [accuracy] target (issue 30): jamvib plan picks the settings, and those settings
# reach the target. The scene is a quick Fig. 3 sweep (the shipped N = 32 packing, mode 12,
# linear law); its headline quantity is E_c. The converged reference is an independent route:
# `jamvib sweep` on the same packing and grid with a bisection 10x tighter than the paper
# level's and a timestep 4x shorter than the default's (E_c moves by < 1e-4 between them,
# measured: jamvib-bench-accuracy --knob critical_energy).
set -u
jamvib=$1
src=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
packing="$src/data/packings/n32-dphi1e-4-seed16.h5"
grid="1e-16:1e-5:8"
for target in 1e-3 2e-2; do
  out="$dir/t$target"
  mkdir -p "$out"
  cat > "$out/scene.toml" <<TOML
[scene]
name = "target"
description = "quick Fig. 3 sweep at an accuracy target"
[system]
kind = "files"
files = ["$packing"]
[law]
alpha = [1.0]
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
[accuracy]
target = $target
TOML
  expect_status 0 "$jamvib" plan "$out/scene.toml" --output-dir "$out" --json
  cp "$dir/out" "$out/plan.json"
  expect_status 0 "$jamvib" run "$out/scene.toml" --output-dir "$out" --json
done
expect_status 0 "$jamvib" sweep "$packing" --mode 12 --energies "$grid" --periods 16 --segment-periods 8 \
  --dt-fraction 0.004166666666666667 --bisection-tolerance 1e-4 -o "$dir/ref.h5" --json
cp "$dir/out" "$dir/ref.json"
/usr/bin/python3 - "$dir" <<'PY' || fail "accuracy target"
import h5py, json, sys
d = sys.argv[1]
ref = json.load(open(d + "/ref.json"))["E_c"]
levels = {}
for target in ["1e-3", "2e-2"]:
    plan = json.load(open(f"{d}/t{target}/plan.json"))["accuracy"]
    f = h5py.File(f"{d}/t{target}/target.h5", "r")
    ec = f["sweep/alpha1_single/packing0"].attrs["E_c"]
    err = abs(ec / ref - 1)
    levels[target] = plan["level"]
    # The chosen settings reach the target, and the file says at which level they ran.
    assert err <= float(target), (target, plan, ec, ref, err)
    assert f.attrs["accuracy"].decode() == plan["level"], dict(f.attrs)
    assert f.attrs["expected_error_critical_energy"] == plan["expected_error"] <= float(target), plan
    print(target, plan["level"], "E_c", ec, "reference", ref, "error", err)
# A looser target buys a cheaper level (1e-3 needs paper's bisection, 2e-2 fast's suffices).
assert levels == {"1e-3": "paper", "2e-2": "fast"}, levels
PY
echo OK
