#!/usr/bin/python3
"""Figures of a jamvib scene, read only from its HDF5 result file.

usage: jamvib_plot.py RESULT.h5 PREFIX [--figure auto|fig1..fig6] [--formats png,pdf]
Writes PREFIX.<format> for each format. Layouts follow the paper's panels:
  fig1  (a) D(omega_bar^d) per law and delta_phi, (b) P(F/<F>), (c) gamma_omega, gamma_F vs delta_phi
  fig2  D(omega^d), D(omega^c), D(omega^v) per law at each perturbation energy
  fig3/fig4  N_c(E/N) and log10 D(omega^v) over (E/N, omega) per law, omega_l, harmonics, E_c, E_1
  fig5/fig6  three-disk model: |sum F| maps with contact regions, D(omega^v) with labelled peaks
"""
import argparse
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LAW_COLOR = {"1": "black", "1.5": "red"}


def law_label(tag):
    a, s = tag[len("alpha"):].split("_")
    name = {"1": "linear", "1.5": "Hertz"}.get(a, "alpha=" + a)
    return f"{name}, {s}-sided"


def by_alpha(tags):
    return sorted(tags, key=lambda t: (float(t[len("alpha"):].split("_")[0]), t))


def law_color(tag):
    return LAW_COLOR.get(tag[len("alpha"):].split("_")[0], "blue")


def s(x):
    return x.decode() if isinstance(x, bytes) else str(x)


def fig1(f):
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    dphis = f["delta_phi"][:]
    styles = ["-", "--", ":", "-."]
    for tag in by_alpha(f["laws"]):
        g = f["laws"][tag]
        show = [0, len(dphis) - 1] if len(dphis) > 1 else [0]
        for k, d in enumerate(show):
            dg = g[f"dphi{d}"]
            key = "dos_scaled" if "dos_scaled_omega" in dg else "dos"
            if key + "_omega" in dg:
                ax[0].plot(dg[key + "_omega"][:], dg[key + "_density"][:], styles[k % 4], color=law_color(tag),
                           label=f"{law_label(tag)}, $\\Delta\\phi$={dphis[d]:.0e}")
            if "force_x" in dg:
                ax[1].plot(dg["force_x"][:], dg["force_density"][:], styles[k % 4], color=law_color(tag),
                           label=f"{law_label(tag)}, $\\Delta\\phi$={dphis[d]:.0e}")
    ax[0].set_xlabel(r"$\bar\omega^d$")
    ax[0].set_ylabel(r"$D(\bar\omega^d)$")
    ax[0].set_title("(a)")
    ax[0].legend(fontsize=7)
    ax[1].set_xlabel(r"$F_{ij}/\langle F_{ij}\rangle$")
    ax[1].set_ylabel(r"$P(F_{ij}/\langle F_{ij}\rangle)$")
    ax[1].set_title("(b)")
    ax[1].legend(fontsize=7)
    if "gamma" in f:
        for tag in f["gamma"]:
            g = f["gamma"][tag]
            x = g["delta_phi"][:]
            ax[2].loglog(x, g["gamma_omega"][:], "o", color=law_color(tag), label=r"$\gamma_\omega$")
            ax[2].loglog(x, g["gamma_force"][:], "s", mfc="none", color=law_color(tag), label=r"$\gamma_F$")
            xs = np.array([x.min(), x.max()])
            ax[2].loglog(xs, g["gamma_omega"][0] * (xs / x[0]) ** 0.25, "-", color="gray", label="slope 0.25")
            ax[2].loglog(xs, g["gamma_force"][0] * (xs / x[0]) ** 0.5, ":", color="gray", label="slope 0.5")
        ax[2].set_xlabel(r"$\Delta\phi$")
        ax[2].set_ylabel(r"$\gamma_\omega,\ \gamma_F$")
        ax[2].legend(fontsize=7)
    ax[2].set_title("(c)")
    return fig


def fig2(f):
    laws = by_alpha(f["vibrate"])
    fig, ax = plt.subplots(1, len(laws), figsize=(6 * len(laws), 4.5), squeeze=False)
    for i, tag in enumerate(laws):
        a = ax[0][i]
        for p in f["vibrate"][tag]:
            g = f["vibrate"][tag][p]
            w = g["eigenfrequencies"][:]
            w = w[w > 0]
            edges = np.linspace(0, w.max() * 1.5, 40)
            h, _ = np.histogram(w, bins=edges, density=True)
            a.plot(0.5 * (edges[1:] + edges[:-1]), h, "k-", label=r"$D(\omega^d)$" if p == "packing0" else None)
            e = g["energy_per_particle"][:]
            missing = g["contacts_missing_mean"][:] / max(1, g.attrs["contacts_initial"])
            ls = ["--", ":", "-.", "-"]
            for k in range(len(e)):
                lab = f"E/N={e[k]:.0e} ({100 * missing[k]:.0f}% missing)" if p == "packing0" else None
                if "covariance_frequencies" in g:
                    wc = g["covariance_frequencies"][k]
                    wc = wc[np.isfinite(wc) & (wc > 0)]
                    if len(wc):
                        hc, _ = np.histogram(wc, bins=edges, density=True)
                        a.plot(0.5 * (edges[1:] + edges[:-1]), hc, ls[k % 4], color="red",
                               label=r"$D(\omega^c)$ " + lab if lab else None)
                if "vacf_density" in g:
                    a.plot(g["vacf_omega"][:], g["vacf_density"][k], ls[k % 4], color="blue",
                           label=r"$D(\omega^v)$ " + lab if lab else None)
            break  # one packing per panel keeps the lines readable
        a.set_xlim(0, None)
        a.set_xlabel(r"$\omega$")
        a.set_ylabel(r"$D(\omega)$")
        a.set_title(f"({'ab'[i] if i < 2 else i}) {law_label(tag)}")
        a.legend(fontsize=7)
    return fig


def fig34(f):
    laws = by_alpha(f["sweep"])
    fig, ax = plt.subplots(2, len(laws), figsize=(6 * len(laws), 8), squeeze=False, sharex="col")
    for i, tag in enumerate(laws):
        g = f["sweep"][tag]["packing0"]
        e = g["energy_per_particle"][:]
        ax[0][i].semilogx(e, g["contacts_mean"][:], "o-", color=law_color(tag))
        ax[0][i].set_ylabel(r"$N_c$")
        ax[0][i].set_title(f"({'ac'[i] if i < 2 else i}) {law_label(tag)}")
        if "vacf_density" in g:
            w = g["vacf_omega"][:]
            d = g["vacf_density"][:]
            wmax = 4.5 * (g.attrs["omega_driven"] if np.isfinite(g.attrs["omega_driven"]) else g["eigenfrequencies"][-1] / 4)
            sel = (w > 0) & (w <= wmax)
            logd = np.log10(np.maximum(d[:, sel], 1e-12))
            im = ax[1][i].pcolormesh(e, w[sel], logd.T, shading="nearest", cmap="viridis", vmin=max(logd.min(), -6))
            fig.colorbar(im, ax=ax[1][i], label=r"$\log_{10} D(\omega^v)$")
            wd = g.attrs["omega_driven"]
            if np.isfinite(wd):
                ax[1][i].axhline(wd, color="white", lw=1)
                for n in (2, 3, 4):
                    ax[1][i].axhline(n * wd, color="white", lw=0.8, ls=":")
            ax[1][i].set_xscale("log")
            ax[1][i].set_ylabel(r"$\omega^v$")
        for a in (ax[0][i], ax[1][i]):
            if np.isfinite(g.attrs["E_c"]):
                a.axvline(g.attrs["E_c"], color="gray", ls="-")
            if np.isfinite(g.attrs["E_1"]):
                a.axvline(g.attrs["E_1"], color="gray", ls="--")
        ax[1][i].set_xlabel(r"$E/N$")
    return fig


def fig56(f):
    maps = list(f["force_map"]) if "force_map" in f else []
    vib = list(f["vibrate"]) if "vibrate" in f else []
    ne = max([len(f["vibrate"][t]["packing0"]["energy_per_particle"]) for t in vib] or [0])
    cols = max(len(maps), ne + (1 if len(vib) > 1 else 0), 1)
    fig, ax = plt.subplots(2, cols, figsize=(4.5 * cols, 8), squeeze=False)
    for i, tag in enumerate(maps):
        g = f["force_map"][tag]
        x, y = g["x"][:], g["y"][:]
        eq = g["equilibrium"][:]
        m = g["force_magnitude"][:]
        a = ax[0][i]
        a.contour((x - eq[0]), (y - eq[1]), m, levels=15, cmap="viridis")
        a.contour((x - eq[0]), (y - eq[1]), g["contacts"][:], levels=[0.5, 1.5, 2.5], colors="red", linewidths=1)
        c = g["contacts"][:]
        for n in (1, 2, 3):
            idx = np.argwhere(c == n)
            if len(idx):
                iy, ix = idx[len(idx) // 2]
                a.text(x[ix] - eq[0], y[iy] - eq[1], str(n), color="red")
        a.set_aspect("equal")
        a.set_xlabel(r"$x - x'$")
        a.set_ylabel(r"$y - y'$")
        a.set_title(f"Fig. 5 ({'bc'[i] if i < 2 else i}) {law_label(tag)}, $\\Delta$={g.attrs['compression']:.0e}")
    for i in range(len(maps), cols):
        ax[0][i].axis("off")
    # Fig. 6: double-sided at every energy, then single-sided at the highest.
    panels = []
    for tag in sorted(vib, key=lambda t: "double" not in t):
        g = f["vibrate"][tag]["packing0"]
        for k in range(len(g["energy_per_particle"])):
            panels.append((tag, k))
    panels = [p for p in panels if "double" in p[0]] + [p for p in panels if "single" in p[0]][-1:]
    for i, (tag, k) in enumerate(panels[:cols]):
        g = f["vibrate"][tag]["packing0"]
        w1 = g.attrs["omega_1"]
        a = ax[1][i]
        a.semilogy(g["vacf_omega"][:] / w1, np.maximum(g["vacf_density"][k], 1e-12), "b-", lw=0.8)
        for w in g["eigenfrequencies"][:]:
            a.axvline(w / w1, color="k", lw=1)
        if "peaks" in g and str(k) in g["peaks"]:
            p = g["peaks"][str(k)]
            labels = [s(x) for x in p.attrs.get("labels", [])]
            for fr, kind, lab in zip(p["frequency"][:], p["kind"][:], labels):
                if kind == 1:
                    a.axvline(fr / w1, color="k", ls="--", lw=0.8)
                elif kind == 2:
                    a.axvline(fr / w1, color="k", ls=":", lw=0.8)
                if kind in (1, 2):
                    a.text(fr / w1, a.get_ylim()[1] if False else 1.0, lab, rotation=90, fontsize=6, va="bottom",
                           transform=a.get_xaxis_transform())
        a.set_xlim(0, 5)
        a.set_xlabel(r"$\omega^v/\omega^d_1$")
        a.set_ylabel(r"$D(\omega^v)$")
        e = g["energy_per_particle"][k]
        a.set_title(f"Fig. 6 ({'abcd'[i] if i < 4 else i}) {law_label(tag)}, E/N={e:.0e}", fontsize=9)
    for i in range(len(panels), cols):
        ax[1][i].axis("off")
    return fig


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("result")
    ap.add_argument("prefix")
    ap.add_argument("--figure", default="auto")
    ap.add_argument("--formats", default="png,pdf")
    a = ap.parse_args()
    with h5py.File(a.result, "r") as f:
        kind = a.figure
        if kind == "auto":
            kind = "fig6" if "force_map" in f else "fig3" if "sweep" in f else "fig2" if "vibrate" in f else "fig1"
        fig = {"fig1": fig1, "fig2": fig2, "fig3": fig34, "fig4": fig34, "fig5": fig56, "fig6": fig56}[kind](f)
        fig.suptitle(f"{s(f.attrs['scene'])} ({s(f.attrs['profile'])})", fontsize=10)
        fig.tight_layout()
        for fmt in a.formats.split(","):
            fig.savefig(f"{a.prefix}.{fmt}", dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
