#!/usr/bin/python3
"""Pareto plots of jamvib-bench-accuracy: one panel per knob, error against wall time.

Usage: accuracy_plot.py accuracy.json output.png
Defaults are drawn as filled stars, points on the measured Pareto front as circles,
dominated points as crosses. A knob with a second accuracy objective (error2, e.g. the
noise of D(omega^v) for record_length) gets a second panel; its front is judged on all
objectives at once, so it is drawn by markers only."""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.ticker


def plot(rows, output):
    """Writes the Pareto panels of \p rows (the report's "rows") to the PNG \p output."""
    panels = []  # (knob, error field, error name field)
    for r in rows:
        if (r["knob"], "error", "error_name") not in panels:
            panels.append((r["knob"], "error", "error_name"))
        # A second objective that is zero in every row (e.g. no eigenvalue missed) has nothing
        # to draw on a log axis; the table in docs/benchmarks.md lists it.
        nonzero = any((q.get("error2") or 0) > 0 for q in rows if q["knob"] == r["knob"])
        if nonzero and r.get("error2") is not None and (r["knob"], "error2", "error2_name") not in panels:
            panels.append((r["knob"], "error2", "error2_name"))
    knobs = panels
    cols = 3
    nrows = (len(knobs) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(5 * cols, 3.8 * nrows), squeeze=False)
    for ax, (knob, field, name) in zip(axes.flat, knobs):
        pts = [r for r in rows if r["knob"] == knob and r.get(field) is not None]
        multi = any(r.get("error2") is not None for r in pts)
        for r in pts:
            err = max(r[field], 1e-17)
            marker = "*" if r["default"] else ("o" if r["pareto"] else "x")
            ax.loglog(r["seconds"], err, marker, ms=12 if r["default"] else 7,
                      color="C3" if r["default"] else ("C0" if r["pareto"] else "C7"))
            ax.annotate(r["setting"], (r["seconds"], err), fontsize=6, xytext=(3, 3), textcoords="offset points")
        if not multi:
            front = sorted((r for r in pts if r["pareto"]), key=lambda r: r["seconds"])
            ax.loglog([r["seconds"] for r in front], [max(r[field], 1e-17) for r in front], "-", color="C0", lw=0.8)
        n = pts[0].get("n")
        ax.set_title(knob + (f" (N = {n})" if n else "") + (" (second objective)" if field == "error2" else ""),
                     fontsize=9)
        # Within less than a decade of wall time, log axes label their minor ticks until they
        # overlap: widen to one decade around the points and label the major ticks only.
        times = [r["seconds"] for r in pts if r["seconds"] > 0]
        if times and max(times) / min(times) < 10:
            mid = (max(times) * min(times)) ** 0.5
            ax.set_xlim(mid / 10**0.5, mid * 10**0.5)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("wall time [s] (best of repeats)")
        ax.set_ylabel(pts[0][name], fontsize=7)
    for ax in list(axes.flat)[len(knobs):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: accuracy_plot.py accuracy.json output.png")
    with open(sys.argv[1]) as f:
        plot(json.load(f)["rows"], sys.argv[2])


if __name__ == "__main__":
    main()
