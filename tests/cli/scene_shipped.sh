#!/bin/bash
# Every shipped scene in quick mode (Figs. 2-6 as shipped; Fig. 1 as a documented smaller CI
# variant: N = 16, one packing per delta_phi), then a rerun that must be fully cached.
# $1 = jamvib executable, $2 = repository root.
set -euo pipefail
jamvib=$1
root=$2
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export JAMVIB_PLOT_DIR="$root/apps/plot"
for s in fig5-6-three-disk fig3-mode12-sweep; do
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json > "$out/$s.json"
  test -s "$out/$s/$s.h5"
  test -s "$out/$s/$s.png"
  test -s "$out/$s/$s.pdf"
  # Rerun: every stage cached.
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json | grep -q '"stages_run":0'
  "$jamvib" plan "$root/data/scenes/$s.toml" --output-dir "$out/$s" --json | grep -q '"to_run":0'
done
for s in fig2-dos-three-ways fig4-all-modes-sweep; do
  "$jamvib" run "$root/data/scenes/$s.toml" --output-dir "$out/$s" --no-figures --json > /dev/null
  test -s "$out/$s/$s.h5"
done
# Fig. 1 CI variant: the shipped scene with a smaller system.
sed -e 's/^n = 64/n = 16/; s/^count = 4/count = 1/; s/^delta_phi = \[1e-5, 1e-4, 1e-3, 1e-2\]/delta_phi = [1e-3, 1e-2]/' \
  "$root/data/scenes/fig1-dos-forces-gamma.toml" > "$out/fig1-ci.toml"
grep -q '^n = 16' "$out/fig1-ci.toml"
"$jamvib" run "$out/fig1-ci.toml" --output-dir "$out/fig1" --json > /dev/null
test -s "$out/fig1/fig1-dos-forces-gamma.png"
# A broken scene exits with status 2 and names file, line and key.
printf '[scene]\nname = "x"\n[system]\nkind = "generate"\nnn = 3\n' > "$out/bad.toml"
set +e
msg=$("$jamvib" plan "$out/bad.toml" 2>&1)
rc=$?
set -e
test "$rc" = 2
echo "$msg" | grep -q "bad.toml:5:1: \[system\] unknown key 'nn'"
echo "scene CLI tests passed"
