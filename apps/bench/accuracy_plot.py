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


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: accuracy_plot.py accuracy.json output.png")
    with open(sys.argv[1]) as f:
        rows = json.load(f)["rows"]
    panels = []  # (knob, error field, error name field)
    for r in rows:
        if (r["knob"], "error", "error_name") not in panels:
            panels.append((r["knob"], "error", "error_name"))
        if r.get("error2") is not None and (r["knob"], "error2", "error2_name") not in panels:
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
        ax.set_title(knob + (" (second objective)" if field == "error2" else ""), fontsize=9)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(pts[0][name], fontsize=7)
    for ax in list(axes.flat)[len(knobs):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
