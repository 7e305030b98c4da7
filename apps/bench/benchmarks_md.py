#!/usr/bin/python3
"""Renders docs/benchmarks.md from the recorded benchmark reports docs/benchmarks/*.json.

usage: benchmarks_md.py [--check]

Accuracy reports (docs/benchmarks/accuracy*.json) also get one paragraph per knob, generated
from their rows, and their Pareto figure docs/figures/NAME.png (apps/bench/accuracy_plot.py).

Each report (written by record.py) carries its command, date, commit and machine; this
script only formats them, so the page cannot disagree with the measurements. --check
exits 1 if docs/benchmarks.md differs from what the reports give (a stale page).
"""
import glob
import json
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOCS = os.path.join(ROOT, "docs")


def g(x, digits=3):
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(g(c).replace("|", "\\|") for c in r) + " |" for r in rows]  # a | splits a cell
    return out


def render_pack(res):
    cases = res if isinstance(res, list) else res.get("cases", [])
    return table(["N", "α", "Δφ (mean)", "seeds", "median s", "max s", "isostatic", "worst residual / bound"],
                 [[c.get("n"), c.get("alpha"), c.get("delta_phi"), c.get("seeds"), c.get("median_seconds"),
                   c.get("max_seconds"), c.get("isostatic_fraction"), c.get("worst_residual_over_bound")]
                  for c in cases])


def render_md(res):
    out = ["Time per particle-step of the NVE integrator; LAMMPS on the same configuration, "
           "velocities and timestep (" + res.get("lammps_pair_style", "not run") + ").", ""]
    out += table(["N", "α", "sides", "ns / particle-step", "steps / s", "LAMMPS ns", "LAMMPS / jamvib"],
                 [[t.get("n"), t.get("alpha"), t.get("sides"), t.get("ns_per_particle_step"),
                   t.get("steps_per_second"), t.get("lammps_ns_per_particle_step"),
                   t.get("ratio_lammps_over_jamvib")] for t in res.get("timings", [])])
    if res.get("drift"):
        out += ["", "Relative energy drift at the default timestep (N = 32):", ""]
        out += table(["α", "sides", "steps", "drift (shadow energy)", "drift (plain energy)", "fluctuation"],
                     [[d.get("alpha"), d.get("sides"), d.get("steps"), d.get("drift"), d.get("plain_drift"),
                       d.get("fluctuation")] for d in res["drift"]])
    return out


def render_spectrum(res):
    out = []
    if "dense" in res:
        d = res["dense"]
        np_s = d.get("numpy", {}).get("seconds")
        out += ["Dense (all modes and vectors):", ""]
        out += table(["N", "rows", "modes", "jamvib s", "numpy eigh s", "numpy / jamvib", "max residual / k_max"],
                     [[d.get("n"), d.get("rows"), d.get("modes"), d.get("seconds"), np_s, d.get("numpy_over_jamvib"),
                       d.get("max_residual_over_kmax")]])
        out.append("")
    for key, title in (("shift_invert", "Lowest modes (shift-invert)"), ("slicing", "Spectrum slicing")):
        if key not in res:
            continue
        items = res[key] if isinstance(res[key], list) else [res[key]]
        out += [title + f" on {res.get('ranks', 1)} rank(s):", ""]
        rows = []
        for x in items:
            mem = x.get("peak_memory", {}).get("sum_gb")
            scipy = x.get("scipy", {}).get("seconds") if isinstance(x.get("scipy"), dict) else None
            rows.append([x.get("n"), x.get("modes"), x.get("seconds"), mem, scipy, x.get("pairs_per_second"),
                         x.get("max_residual_over_kmax")])
        out += table(["N", "modes", "s", "peak GB (sum)", "scipy eigsh s", "pairs / s", "max residual / k_max"], rows)
        out.append("")
    return out


def render_cli(res):
    """A jamvib subcommand's own --json summary: its scalar facts, nested ones flattened by '.'."""
    rows = []

    def walk(prefix, x):
        if isinstance(x, dict):
            for k in sorted(x):
                walk(prefix + "." + k if prefix else k, x[k])
        elif isinstance(x, list) and x and all(isinstance(v, dict) for v in x):
            for i, v in enumerate(x):
                walk(f"{prefix}[{i}]", v)
        elif isinstance(x, list):
            if x and len(x) <= 8 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in x):
                rows.append([prefix, ", ".join(g(v) for v in x)])
        elif x is not None and not (isinstance(x, str) and (x.startswith("/") or len(x) > 60)):
            rows.append([prefix, x])

    walk("", res)
    return ["The command's `--json` summary (paths left out):", ""] + table(["field", "value"], rows)


# Why each knob's default sits where it does: prose only, every number comes from the rows.
KNOB_NOTES = {
    "md_timestep": "Velocity Verlet's energy error falls as dt squared while the cost grows as 1/dt; the default "
                   "is the largest step whose energy fluctuation stays far below what D(omega^v) resolves.",
    "record_length": "The segment length sets the resolution (omega_1 / segment) and the number of segments the "
                     "noise. The VACF buffer holds 2N' components x one segment's samples and is refused above "
                     "1.2 GB, so from N = 1e4 on only short segments fit at the default Nyquist (4 omega_max); "
                     "Nyquist = omega_max, alias-free for a harmonic run, holds segments four times as long.",
    "covariance_length": "omega^c converges with the sampled window; the default window is the vibrate default, so "
                         "a run that observes both pays once.",
    "eigensolver_tolerance": "The tolerance bounds the residuals and the eigenvalues converge past it, so tighter "
                             "tolerances cost a few iterations and buy accuracy only down to rounding.",
    "eigensolver_block": "Blocks turn the Krylov basis work into BLAS-3; the automatic block is the default.",
    "slice_size": "Slices trade factorizations (one per slice) against basis size; every size must find the same "
                  "modes, which the second error checks.",
    "solver_method": "The automatic choice is dense while every mode is cheap and shift-invert beyond; slicing is "
                     "for a band of modes.",
    "minimizer": "Newton to the rounding floor is the default: omega_1 and force balance both depend on it, and "
                 "extended precision is the only way below the floor.",
    "jamming_tolerance": "The pressure scales as delta_phi^alpha, so the delta_phi tolerance sets the pressure's "
                         "error directly. From N = 5000 on the tangent moves can land well inside the tolerance; an "
                         "error of 0 means the row stopped at the reference's own state (its distance from the "
                         "target delta_phi is in the record's extra).",
    "critical_energy": "E_c is the midpoint of a bracket, so its error is at most half the bisection tolerance; the "
                       "timestep moves it far less.",
    "dos_matvec": "Small sizes read W1 of the whole D(omega) against the dense spectrum, the sizes users run the "
                  "count of modes below omega_cut against the exact count. The count needs more moments while the "
                  "kernel's resolution (pi sqrt(a/2) / moments; resolution_over_omega_cut in the record) is a "
                  "sizeable part of omega_cut, and more probes beyond (the stochastic error falls as 1/sqrt(probes "
                  "2N)). KPM and SLQ at one setting spend the same matrix-vector products.",
    "hard": "The hard regime: what keeping the result accurate costs, at the defaults and with extended precision or "
            "tighter settings (the defaults are not chosen here).",
}


def knob_family(knob):
    for k in sorted(KNOB_NOTES, key=len, reverse=True):
        if knob.startswith(k):
            return k
    return None


def knob_paragraph(knob, rows):
    """One paragraph per knob, generated from its rows: the front, what a second buys, the default."""
    first = rows[0]
    sizes = sorted({r.get("n") for r in rows if r.get("n")})
    head = f"**{knob}** (N = {', '.join(g(n) for n in sizes) or '?'}; error: {first.get('error_name')}"
    head += f"; second error: {first.get('error2_name')})." if first.get("error2_name") else ")."
    front = sorted((r for r in rows if r.get("pareto")), key=lambda r: r["seconds"])
    out = [head]
    if front:
        out.append("On the measured front: " + "; ".join(
            f"{r['setting']}: {g(r['error'])} in {g(r['seconds'])} s" for r in front) + ".")
    if len(front) >= 2:
        cheap = front[0]
        best = min(front, key=lambda r: (max(r["error"], r.get("error_floor") or 0), r["seconds"]))
        extra = best["seconds"] - cheap["seconds"]
        if best is not cheap and extra > 0 and best["error"] > 0 and cheap["error"] > best["error"]:
            import math
            decades = math.log10(cheap["error"] / best["error"])
            out.append(f"From the cheapest front point to the most accurate, {g(extra)} s more buys a factor "
                       f"{g(cheap['error'] / best['error'])} in error ({g(decades / extra)} decades per second).")
    default = next((r for r in rows if r.get("default")), None)
    if default:
        where = "on the front" if default.get("pareto") else "off the front"
        spread = (f", spread {g(default.get('seconds_spread'))} s over {default.get('repeats')} runs"
                  if (default.get("repeats") or 1) > 1 else "")
        out.append(f"The default ({default['setting']}: {g(default['error'])} in {g(default['seconds'])} s{spread}) "
                   f"is {where}.")
    else:
        out.append("No row runs the library default.")
    family = knob_family(knob)
    if family:
        out.append(KNOB_NOTES[family])
    return " ".join(out)


def render_accuracy(res, name=None):
    rows = res.get("rows", [])
    out = [f"Size selection `{res.get('size', 'small')}`{' (quick)' if res.get('quick') else ''}; every row's "
           "error is against a converged reference computed in the same run, its time the best of its repeats.", ""]
    if name:
        out += [f"![Pareto fronts of {name}](figures/{name}.png)", ""]
    knobs = []
    for r in rows:
        if r["knob"] not in knobs:
            knobs.append(r["knob"])
    for k in knobs:
        out += [knob_paragraph(k, [r for r in rows if r["knob"] == k]), ""]
    out += table(["knob", "setting", "N", "error measure", "error", "seconds", "spread s", "repeats", "default",
                  "on the front"],
                 [[r.get("knob"), r.get("setting"), r.get("n"), r.get("error_name"), r.get("error"), r.get("seconds"),
                   r.get("seconds_spread"), r.get("repeats"), r.get("default"), r.get("pareto")] for r in rows])
    return out


RENDER = {"pack": render_pack, "md": render_md, "spectrum": render_spectrum, "accuracy": render_accuracy,
          "cli": render_cli}


def render():
    lines = ["# Benchmarks", "",
             "Generated by `apps/bench/benchmarks_md.py` from the reports in `docs/benchmarks/*.json`, each "
             "recorded by `apps/bench/record.py NAME -- COMMAND`. Do not edit by hand: re-run the benchmark "
             "and the script.", ""]
    for path in sorted(glob.glob(os.path.join(DOCS, "benchmarks", "*.json"))):
        with open(path) as f:
            rec = json.load(f)
        m = rec.get("machine", {})
        kind = rec["name"].split("-")[0]
        lines += [f"## {rec['name']}", "",
                  f"- command: `{rec.get('command', '?')}`",
                  f"- date: {rec.get('date', '?')}, commit {rec.get('commit', '?')}",
                  f"- machine: {m.get('cpu', '?')}, {m.get('cores', '?')} cores, {m.get('memory_gib', '?')} GiB, "
                  f"{m.get('os', '?')}, {m.get('compiler', '?')}",
                  f"- load average before / after: {rec.get('load_average_before')} / {rec.get('load_average_after')}"]
        if "wall_seconds" in rec:
            lines.append(f"- wall time {g(rec['wall_seconds'])} s; peak resident set {g(rec['peak_rss_gb'])} GiB "
                         "(the largest process: one rank under mpirun)")
        lines.append("")
        if kind == "accuracy":
            lines += render_accuracy(rec["result"], rec["name"])
        else:
            lines += RENDER.get(kind, lambda r: ["```", json.dumps(r, indent=1)[:4000], "```"])(rec["result"])
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def main():
    text = render()
    target = os.path.join(DOCS, "benchmarks.md")
    if sys.argv[1:] == ["--check"]:
        current = open(target).read() if os.path.exists(target) else ""
        sys.exit(0 if current == text else "docs/benchmarks.md is stale: run apps/bench/benchmarks_md.py")
    tmp = target + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, target)
    # The accuracy reports' Pareto figures, from the same JSON (apps/bench/accuracy_plot.py).
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import accuracy_plot
    for path in sorted(glob.glob(os.path.join(DOCS, "benchmarks", "accuracy*.json"))):
        with open(path) as f:
            rec = json.load(f)
        figure = os.path.join(DOCS, "figures", rec["name"] + ".png")
        os.makedirs(os.path.dirname(figure), exist_ok=True)
        accuracy_plot.plot(rec["result"]["rows"], figure + ".tmp.png")
        os.replace(figure + ".tmp.png", figure)


if __name__ == "__main__":
    main()
