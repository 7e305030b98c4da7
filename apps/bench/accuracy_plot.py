#!/usr/bin/python3
"""Pareto plots of jamvib-bench-accuracy: one panel per knob, error against wall time.

Usage: accuracy_plot.py accuracy.json output.png
Defaults are drawn as filled stars, points on the measured Pareto front as circles,
dominated points as crosses."""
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
    knobs = []
    for r in rows:
        if r["knob"] not in knobs:
            knobs.append(r["knob"])
    cols = 3
    nrows = (len(knobs) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(5 * cols, 3.8 * nrows), squeeze=False)
    for ax, knob in zip(axes.flat, knobs):
        pts = [r for r in rows if r["knob"] == knob]
        for r in pts:
            err = max(r["error"], 1e-17)
            marker = "*" if r["default"] else ("o" if r["pareto"] else "x")
            ax.loglog(r["seconds"], err, marker, ms=12 if r["default"] else 7,
                      color="C3" if r["default"] else ("C0" if r["pareto"] else "C7"))
            ax.annotate(r["setting"], (r["seconds"], err), fontsize=6, xytext=(3, 3), textcoords="offset points")
        front = sorted((r for r in pts if r["pareto"]), key=lambda r: r["seconds"])
        ax.loglog([r["seconds"] for r in front], [max(r["error"], 1e-17) for r in front], "-", color="C0", lw=0.8)
        ax.set_title(knob, fontsize=9)
        ax.set_xlabel("wall time [s]")
        ax.set_ylabel(pts[0]["error_name"], fontsize=7)
    for ax in list(axes.flat)[len(knobs):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
