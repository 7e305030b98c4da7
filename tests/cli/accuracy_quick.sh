#!/bin/bash
# jamvib-bench-accuracy --quick (issue 5): runs in CI, writes a JSON report and a Markdown
# table with every knob, marks defaults and Pareto points; the plot script reads the JSON.
set -u
jamvib=$1
bench="$(dirname "$jamvib")/jamvib-bench-accuracy"
[ -x "$bench" ] || { echo "FAIL: $bench not built"; exit 1; }
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
# No wall-clock assertion: how long --quick takes is a benchmark figure, not a test result
# (the CTest timeout guards against a hang).
"$bench" --quick --output-dir "$dir" >"$dir/stdout" || fail "bench exited with $?"
/usr/bin/python3 - "$dir/accuracy.json" <<'PY' || fail "report content"
import json, sys
j = json.load(open(sys.argv[1]))
rows = j["rows"]
knobs = {r["knob"].split("_N")[0].rstrip("0123456789.").replace("_alpha", "") for r in rows}
for k in ["md_timestep", "record_length", "covariance_length", "eigensolver_tolerance", "solver_method", "minimizer"]:
    assert k in knobs, (k, knobs)
for r in rows:
    assert r["seconds"] > 0 and r["error"] >= 0, r
# Every knob has exactly one default row (solver crossover: one per size).
from collections import Counter
c = Counter(r["knob"] for r in rows if r["default"])
assert all(v == 1 for v in c.values()) and len(c) == len({r["knob"] for r in rows}), c
# Where the defaults sit on the fronts is decided by wall times, which a shared CI machine
# cannot reproduce: that is a property of the recorded reports (docs/benchmarks.md), not of
# this run. Here every row must carry the front flag the plot and the tables read.
assert all(isinstance(r["pareto"], bool) for r in rows), rows
# Minimizer: the omega_1 floor is the max over 48 Newton-at-the-floor draws; the maxima of
# its two halves of 24 agreed within 1.6x in every run measured (and 8 disjoint sets of 48
# within 1.4x / 1.7x), so halves more than 3x apart mean the floor is no stable measure.
# Extended precision is the default plus refine_extended: its force balance (the second
# error, in double-double) must be orders of magnitude below the default's (2e-8 against
# 3e-23 and 1e-16 in the recorded report), or the row does not measure the refinement.
for a in ["minimizer_alpha1", "minimizer_alpha1.5"]:
    m = {r["setting"]: r for r in rows if r["knob"] == a}
    h = m["Newton, tol 1e-13 (default)"]["extra"]["omega_1_floor_halves"]
    assert max(h) <= 3 * min(h), (a, "floor unstable across draws", h)
    assert m["Newton + extended precision"]["error2"] < 1e-3 * m["Newton, tol 1e-13 (default)"]["error2"], (a, m)
# record_length measures resolution and noise; both must be there and finite.
rl = [r for r in rows if r["knob"] == "record_length"]
assert rl and all(r["error"] > 0 and r["error2"] is not None and r["error2"] > 0 for r in rl), rl
# Every row says its N, and rows timed over repeats their spread.
assert all(r["n"] > 0 and r["seconds_spread"] >= 0 and r["repeats"] >= 1 for r in rows), rows
# Hard cases: extended precision balances forces near onset where double stalls, and the
# degenerate crystal's lowest 40 come out complete against dense LAPACK.
hd = {r["setting"]: r for r in rows if r["knob"] == "hard_delta_phi1e-08"}
assert hd["protocol + extended precision"]["error"] < 1e-14 < hd["protocol, Newton tol 1e-13 (default)"]["error"], hd
assert all(r["error2"] == 0 for r in rows if r["knob"] == "hard_degenerate_crystal"), "crystal: missed eigenvalues"
# E_c: the bisection bounds the error by half its tolerance (rows of the critical_energy knob).
for r in rows:
    if r["knob"] == "critical_energy":
        assert r["error"] <= r["value"] / 2 + 1e-5, r
# Extended precision reaches the 1e-12 target where double stalls (minimizer rows).
ext = [r for r in rows if r["knob"].startswith("minimizer") and "extended" in r["setting"]]
assert ext and all(r["extra"]["force_residual_dd"] <= 1e-12 for r in ext), ext
PY
grep -q "| knob | setting |" "$dir/accuracy.md" || fail "markdown table"
/usr/bin/python3 "$2/apps/bench/accuracy_plot.py" "$dir/accuracy.json" "$dir/pareto.png" || fail "plot"
[ -s "$dir/pareto.png" ] || fail "no png"
echo OK
