#!/usr/bin/env bash
# Installs jamvib into a scratch prefix and uses it as a user would: the installed CLI
# starts from another directory without LD_LIBRARY_PATH, finds its scenes, packings, format
# document and plot script, and the installed Fig. 3 scene writes its figures.
# usage: run.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=$1 work=$2
rm -rf "$work"; mkdir -p "$work"
prefix="$work/prefix with space"
cmake --install "$build" --prefix "$prefix" >/dev/null
fail() { echo "FAIL: $*"; exit 1; }
cd "$work"  # neither the source nor the build tree
unset LD_LIBRARY_PATH JAMVIB_PLOT_DIR
jamvib="$prefix/bin/jamvib"
"$jamvib" --help >/dev/null || fail "installed jamvib does not start"
"$jamvib" --version | grep -Eq '^jamvib [0-9]+[.][0-9]+[.][0-9]+ [(]commit ([0-9a-f]{12}([+]dirty)?|unknown), [A-Za-z]+ build[)]$' ||
  fail "--version does not name the version, commit and build type: $("$jamvib" --version)"
share="$prefix/share/jamvib"
for f in README.md plot/jamvib_plot.py scenes/fig3-mode12-sweep.toml; do
  [[ -f "$share/$f" ]] || fail "not installed: share/jamvib/$f"
done
ls "$share"/packings/*.h5 >/dev/null || fail "no packing installed in share/jamvib/packings"
"$jamvib" run "$share/scenes/fig3-mode12-sweep.toml" --output-dir out >run.log 2>&1 ||
  fail "installed scene failed: $(cat run.log)"
ls out/*.png >/dev/null 2>&1 || fail "installed scene wrote no PNG: $(cat run.log)"
# A rerun computes nothing; a changed plot script redraws the figures from the cached data.
"$jamvib" run "$share/scenes/fig3-mode12-sweep.toml" --output-dir out >rerun.log 2>&1 || fail "$(cat rerun.log)"
grep -q ": 0 stages run" rerun.log || fail "an unchanged rerun ran stages: $(cat rerun.log)"
echo "# edited" >>"$share/plot/jamvib_plot.py"
"$jamvib" run "$share/scenes/fig3-mode12-sweep.toml" --output-dir out >redraw.log 2>&1 || fail "$(cat redraw.log)"
grep -q ": 1 stages run" redraw.log || fail "a changed plot script did not redraw (only) the figures: $(cat redraw.log)"
# The installed tree, not the source checkout, served the plot script: move it away and
# the run must say so instead of finding one elsewhere.
mv "$share/plot" "$share/plot.away"
"$jamvib" run "$share/scenes/fig3-mode12-sweep.toml" --output-dir out2 >run2.log 2>&1 || fail "$(cat run2.log)"
grep -q "plot script not found" run2.log || fail "the plot script was found outside the prefix: $(cat run2.log)"
# The Python module, when it was built: imported from the prefix alone (PYTHONPATH), it loads
# the installed libjamvib through its RPATH and computes.
if [[ -n "${JAMVIB_PYTHON_MODULE_INTERPRETER:-}" ]]; then
  site="$prefix/lib/python3/dist-packages"
  [[ -f "$site/jamvib/__init__.py" ]] || fail "Python package not installed in lib/python3/dist-packages/jamvib"
  PYTHONPATH="$site" "$JAMVIB_PYTHON_MODULE_INTERPRETER" -c '
import sys, jamvib
assert jamvib.__file__.startswith(sys.argv[1]), jamvib.__file__
p = jamvib.read_packing(sys.argv[2])
s = jamvib.spectrum(p, lowest=3)
assert len(s) == 3 and s.frequencies[0] > 0, s.frequencies
print("python: jamvib", jamvib.__version__, "from", jamvib.__file__)
' "$site" "$(ls "$share"/packings/*.h5 | head -1)" >python.log 2>&1 || fail "installed Python module: $(cat python.log)"
fi
echo "install: OK"
