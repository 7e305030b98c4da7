#!/usr/bin/python3
"""Figures of a jamvib scene, read only from its HDF5 result file.

usage: jamvib_plot.py RESULT.h5 PREFIX [--figure auto|fig1..fig6] [--formats png,pdf] [--dpi 110]
Writes PREFIX.<format> for each format. Layouts follow the paper's panels and captions:
  fig1  (a) D(omega_bar^d) per law at the smallest (solid) and largest (dashed) delta_phi,
        (b) P(F/<F>) with the same lines, (c) gamma_omega (circles), gamma_F (squares) vs
        delta_phi with fitted and reference slopes 0.25 (solid) and 0.5 (dotted)
  fig2  binned D(omega_bar^d) (black), D(omega_bar^c) (red), D(omega_bar^v) (blue) at 0 %
        (dashed) and ~50 % (dotted) missing contacts; (a) linear, (b) Hertz
  fig3/fig4  N_c(E/N) ((a) linear, (c) Hertz) over log10 D(omega_bar^v) ((b), (d)) on a
        shared E/N axis; E_c (solid) and E_1 (dashed); fig3 adds omega_12 (solid), its
        harmonics (dotted) and an inset over E_c < E < E_1 with the dynamical-matrix lines
  validation  large N: (a) D(omega^v) of the equipartition kicks (one colour per E/N) against
        D(omega^d) from KPM or SLQ (black), each with its +-1 sigma band (grey: the probes'
        standard error; coloured: the kick's); (b) the difference per bin in combined standard
        errors, +-3 (dashed) the threshold, bins beyond it marked; from a scene's /validation or
        a `validate --random -o` file's /dos_validation
  fig5/fig6  three-disk model: (a) schematic, (b) single- and (c) double-sided |sum F| maps
        with contact regions; Fig. 6 (a)-(c) double-sided D(omega^v) at each energy, (d)
        single-sided at the highest, with the labelled peaks of the result file
Frequencies are in sqrt(eps/(m sigma_s^2)); Hertz frequencies are scaled as in the paper,
omega_bar = omega / gamma_omega with gamma_omega = <omega^d>_1.5 / <omega^d>_1 of the packing.
E/N is the energy per mobile disk, in eps.
"""
import argparse
import os
import sys

import h5py
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from mpl_toolkits.axes_grid1.inset_locator import inset_axes  # noqa: E402

LAW_COLOR = {"1": "black", "1.5": "red"}
ENERGY_LABEL = r"$E/N$ ($\varepsilon$; $N$ = mobile disks)"
KIND_EIGEN, KIND_HARMONIC, KIND_BEAT = 0, 1, 2


def alpha_of(tag):
    return tag[len("alpha"):].split("_")[0]


def law_label(tag):
    a, s = tag[len("alpha"):].split("_")
    name = {"1": "linear", "1.5": "Hertz"}.get(a, "alpha=" + a)
    return f"{name}, {s}-sided"


def by_alpha(tags):
    return sorted(tags, key=lambda t: (float(alpha_of(t)), t))


def law_color(tag):
    return LAW_COLOR.get(alpha_of(tag), "blue")


def text(x):
    return x.decode() if isinstance(x, bytes) else str(x)


def frequency_scale(f, tag):
    """gamma_omega of a law relative to alpha = 1 for the scene's packing (1 if unknown)."""
    if alpha_of(tag) == "1" or "laws" not in f:
        return 1.0
    laws = f["laws"]
    ref = [t for t in laws if alpha_of(t) == "1"]
    if not ref or tag not in laws:
        return 1.0
    return float(laws[tag]["dphi0"].attrs["mean_frequency"] / laws[ref[0]]["dphi0"].attrs["mean_frequency"])


def omega_symbol(scaled, sup="v"):
    up = f"^{sup}" if sup else ""
    return rf"$\bar\omega{up}$" if scaled else rf"$\omega{up}$"


def omega_axis_label(scaled, sup="v"):
    up = f"^{sup}" if sup else ""
    if scaled:
        return rf"$\bar\omega{up} = \omega{up}/\gamma_\omega$ ($\sqrt{{\varepsilon/m\sigma_s^2}}$)"
    return rf"$\omega{up}$ ($\sqrt{{\varepsilon/m\sigma_s^2}}$)"


def panel_letter(ax, letter):
    # outside the axes, above the y axis: never over data, insets or titles
    ax.text(-0.02, 1.015, f"({letter})", transform=ax.transAxes, fontsize=11, fontweight="bold", va="bottom",
            ha="right")


def binned_from_samples(values, edges, total):
    """The paper's binned density [N(w + dw) - N(w)] / (N(inf) dw) of a set of frequencies."""
    h, _ = np.histogram(values, bins=edges)
    return h / (total * np.diff(edges))


def binned_from_density(omega, density, edges):
    """A sampled density D(omega) (integral 1 over its grid) averaged over each bin."""
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(omega))])
    total = cum[-1] if cum[-1] > 0 else 1.0
    at = np.interp(edges, omega, cum)
    return np.diff(at) / (total * np.diff(edges))


def step(ax, edges, values, **kw):
    ax.stairs(values, edges, **kw)


# ---------------------------------------------------------------------------- Fig. 1
def fig1(f):
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.4))
    dphis = f["delta_phi"][:]
    show = [0, len(dphis) - 1] if len(dphis) > 1 else [0]
    styles = ["-", "--"]
    for tag in by_alpha(f["laws"]):
        g = f["laws"][tag]
        for k, d in enumerate(show):
            dg = g[f"dphi{d}"]
            key = "dos_scaled" if "dos_scaled_omega" in dg else "dos"
            lab = f"{law_label(tag).split(',')[0]}, $\\Delta\\phi$ = {dphis[d]:.0e}"
            if key + "_omega" in dg:
                x = dg[key + "_omega"][:]
                width = x[1] - x[0] if len(x) > 1 else 1.0
                step(ax[0], np.concatenate([x - width / 2, [x[-1] + width / 2]]), dg[key + "_density"][:],
                     ls=styles[k], color=law_color(tag), lw=1.5, label=lab)
            if "force_x" in dg:
                x = dg["force_x"][:]
                width = x[1] - x[0] if len(x) > 1 else 1.0
                step(ax[1], np.concatenate([x - width / 2, [x[-1] + width / 2]]), dg["force_density"][:],
                     ls=styles[k], color=law_color(tag), lw=1.5, label=lab)
    ax[0].set_xlabel(r"$\bar\omega^d$ ($\sqrt{\varepsilon/m\sigma_s^2}$; Hertz scaled by $\gamma_\omega$)")
    ax[0].set_ylabel(r"$D(\bar\omega^d)$")
    ax[0].set_xlim(0, None)
    ax[0].legend(fontsize=7, loc="upper right")
    ax[1].set_xlabel(r"$F_{ij}/\langle F_{ij}\rangle$")
    ax[1].set_ylabel(r"$P(F_{ij}/\langle F_{ij}\rangle)$")
    ax[1].set_xlim(0, None)
    ax[1].legend(fontsize=7, loc="upper right")
    # Packings per law and delta_phi (the same for every law: only identical pairs are used).
    t0 = next(iter(f["laws"]))
    used = [int(f["laws"][t0][f"dphi{d}"].attrs.get("packings", 0)) for d in range(len(dphis))]
    n = int(f.attrs["n"]) if "n" in f.attrs else None
    g0 = f["laws"][t0]["dphi0"]
    method = g0.attrs.get("method", b"exact")
    method = method.decode() if isinstance(method, bytes) else method
    how = (f"D by KPM ({int(g0.attrs['moments'])} moments, {int(g0.attrs['probes'])} probes)"
           if method == "kpm" else "")
    if n or how:
        ax[0].set_title(", ".join(x for x in (f"N = {n}" if n else "", how) if x), fontsize=9)
    if "gamma" in f:
        for tag in f["gamma"]:
            g = f["gamma"][tag]
            x = g["delta_phi"][:]
            go, gf = g["gamma_omega"][:], g["gamma_force"][:]
            ax[2].loglog(x, go, "o", color=law_color(tag), ms=7, label=r"$\gamma_\omega$")
            ax[2].loglog(x, gf, "s", mfc="none", color=law_color(tag), ms=7, label=r"$\gamma_F$")
            xs = np.geomspace(x.min(), x.max(), 20)
            lines = []
            for y, ref, ls, name in ((go, 0.25, "-", r"\gamma_\omega"), (gf, 0.5, ":", r"\gamma_F")):
                ok = (y > 0) & np.isfinite(y)
                if ok.sum() >= 2:
                    slope, icpt = np.polyfit(np.log10(x[ok]), np.log10(y[ok]), 1)
                    # reference slope through the data's geometric centre, as the paper's guide lines
                    cx, cy = np.mean(np.log10(x[ok])), np.mean(np.log10(y[ok]))
                    ax[2].loglog(xs, 10 ** (cy + ref * (np.log10(xs) - cx)), ls, color="gray", lw=1.2)
                    lines.append(f"${name}$: fitted slope {slope:.3f} (reference {ref})")
            shown = int(np.sum(np.isfinite(go) & (go > 0)))
            ax[2].text(0.03, 0.97, "\n".join(lines + [f"{shown} values of $\\Delta\\phi$"]), transform=ax[2].transAxes,
                       va="top", fontsize=8)
        ax[2].legend(handles=[Line2D([], [], marker="o", ls="", color="k", label=r"$\gamma_\omega$"),
                              Line2D([], [], marker="s", ls="", mfc="none", color="k", label=r"$\gamma_F$"),
                              Line2D([], [], ls="-", color="gray", label="slope 0.25"),
                              Line2D([], [], ls=":", color="gray", label="slope 0.5")],
                     fontsize=7, loc="lower right")
        ax[2].set_xlabel(r"$\Delta\phi$")
        ax[2].set_ylabel(r"$\gamma_\omega,\ \gamma_F$")
    # The paper compares the laws on identical contact networks: say where none survived, or,
    # for a scene with networks = "all", how much of the network re-minimization changed.
    if "packings_identical_network" in f and "packings_rejected_network" in f:
        kept, lost = f["packings_identical_network"][:], f["packings_rejected_network"][:]
        identical_only = int(f.attrs.get("ensemble_uses_identical_networks_only", 1)) == 1
        per_dphi = ", ".join(f"{used[d]} at $\\Delta\\phi$ = {dphis[d]:.0e}" for d in range(len(dphis)))
        if identical_only:
            empty = [f"$\\Delta\\phi$ = {dphis[d]:.0e} (0 of {int(kept[d] + lost[d])} pairs)"
                     for d in range(min(len(dphis), len(kept))) if kept[d] == 0]
            notes = ["Packings per law (identical-network pairs): " + per_dphi]
            if empty:
                notes.append("Not shown, no linear/Hertz pair kept its contact network: " + ", ".join(empty))
        else:
            notes = ["Packings per law (every pair, networks not required identical): " + per_dphi]
            if "network_changed_fraction" in f and "network_used" in f:
                frac = f["network_changed_fraction"][:][f["network_used"][:] == 1]
                frac = frac[np.isfinite(frac)]
                if frac.size:
                    notes.append(f"Contacts changed by re-minimization: at most {100 * frac.max():.2g} % "
                                 f"(mean {100 * frac.mean():.2g} %)")
        if "packings_failed_jamming" in f:
            unjammed = f["packings_failed_jamming"][:]
            if unjammed.sum() > 0:
                notes.append("Seeds that did not jam, replaced by spare seeds: " +
                             ", ".join(f"{int(unjammed[d])} at $\\Delta\\phi$ = {dphis[d]:.0e}"
                                       for d in range(min(len(dphis), len(unjammed))) if unjammed[d] > 0))
        if notes:
            fig.text(0.5, 0.005, ". ".join(notes), ha="center", fontsize=8)
    for a, letter in zip(ax, "abc"):
        panel_letter(a, letter)
    return fig


# ---------------------------------------------------------------------------- Fig. 2
def fig2(f):
    laws = by_alpha(f["vibrate"])
    fig, ax = plt.subplots(1, len(laws), figsize=(6.2 * len(laws), 4.6), squeeze=False)
    for i, tag in enumerate(laws):
        a = ax[0][i]
        g = f["vibrate"][tag]["packing0"]  # the scene has one packing; the caption shows one
        gamma = frequency_scale(f, tag)
        scaled = alpha_of(tag) != "1"
        wd = g["eigenfrequencies"][:]
        wd = wd[wd > 0] / gamma
        e = g["energy_per_particle"][:]
        missing = g["contacts_missing_mean"][:] / max(1, int(g.attrs["contacts_initial"]))
        wv = g["vacf_omega"][:] / gamma if "vacf_omega" in g else None
        # the frequency range the spectra occupy: the dynamical matrix's, widened to hold
        # 99.5 % of every measured D(omega^v)
        hi = 1.15 * wd.max()
        if wv is not None:
            for k in range(len(e)):
                d = g["vacf_density"][k]
                cum = np.cumsum(d)
                if cum[-1] > 0:
                    hi = max(hi, wv[min(np.searchsorted(cum, 0.995 * cum[-1]), len(wv) - 1)])
        edges = np.linspace(0, hi, 26)
        step(a, edges, binned_from_samples(wd, edges, len(wd)), color="black", lw=2.2, zorder=5)
        styles = ["--", ":", "-.", (0, (5, 1, 1, 1))]
        for k in range(len(e)):
            ls = styles[k % len(styles)]
            if "covariance_frequencies" in g:
                wc = g["covariance_frequencies"][k] / gamma
                wc = wc[np.isfinite(wc) & (wc > 0)]
                if len(wc):
                    step(a, edges, binned_from_samples(wc, edges, len(wc)), color="red", ls=ls, lw=1.4)
            if wv is not None:
                step(a, edges, binned_from_density(wv, g["vacf_density"][k] * gamma, edges), color="blue", ls=ls,
                     lw=1.4)
        handles = [Line2D([], [], color="black", lw=2.2, label=rf"$D({omega_symbol(scaled, 'd')[1:-1]})$ dynamical matrix"),
                   Line2D([], [], color="red", label=rf"$D({omega_symbol(scaled, 'c')[1:-1]})$ displacement covariance"),
                   Line2D([], [], color="blue", label=rf"$D({omega_symbol(scaled, 'v')[1:-1]})$ velocity autocorrelation")]
        for k in range(len(e)):
            handles.append(Line2D([], [], color="gray", ls=styles[k % len(styles)],
                                  label=f"E/N = {e[k]:.1e}: {100 * missing[k]:.0f} % contacts missing"))
        a.legend(handles=handles, fontsize=7, loc="upper right")
        a.set_xlim(0, hi)
        a.set_ylim(0, None)
        a.set_xlabel(omega_axis_label(scaled, ""))
        a.set_ylabel(r"$D(\bar\omega)$" if scaled else r"$D(\omega)$")
        a.set_title(f"{law_label(tag)}" + (f", $\\gamma_\\omega$ = {gamma:.4f}" if scaled else ""), fontsize=9)
        panel_letter(a, "ab"[i] if i < 2 else str(i))
    return fig


# ---------------------------------------------------------------------------- Figs. 3, 4
def log_edges(e):
    """Cell edges for centres e on a log axis (geometric midpoints, ends mirrored)."""
    le = np.log10(e)
    mid = 0.5 * (le[1:] + le[:-1])
    return 10 ** np.concatenate([[le[0] - (mid[0] - le[0])], mid, [le[-1] + (le[-1] - mid[-1])]])


def lin_edges(w):
    mid = 0.5 * (w[1:] + w[:-1])
    return np.concatenate([[w[0] - (mid[0] - w[0])], mid, [w[-1] + (w[-1] - mid[-1])]])


def fig34(f, kind):
    laws = by_alpha(f["sweep"])
    ncol = len(laws)
    fig = plt.figure(figsize=(6.3 * ncol + 0.8, 8.6))
    gs = fig.add_gridspec(2, ncol + 1, width_ratios=[1] * ncol + [0.045], height_ratios=[1, 1.6], hspace=0.3,
                          wspace=0.28)
    mode_sweep = kind == "fig3"
    heat = []
    for i, tag in enumerate(laws):
        g = f["sweep"][tag]["packing0"]
        gamma = frequency_scale(f, tag)
        scaled = alpha_of(tag) != "1"
        e = g["energy_per_particle"][:]
        top = fig.add_subplot(gs[0, i])
        bot = fig.add_subplot(gs[1, i], sharex=top)
        top.semilogx(e, g["contacts_mean"][:], "o-", color=law_color(tag), ms=4)
        top.axhline(int(g.attrs["contacts_initial"]), color="gray", lw=0.6, ls="-.")
        top.set_ylabel(r"$N_c$")
        top.set_title(law_label(tag), fontsize=10)
        top.tick_params(labelbottom=True)
        ec, e1 = g.attrs["E_c"], g.attrs["E_1"]
        w_eig = g["eigenfrequencies"][:] / gamma
        wd = g.attrs["omega_driven"] / gamma
        if "vacf_density" in g:
            w = g["vacf_omega"][:] / gamma
            d = g["vacf_density"][:] * gamma  # D(omega_bar) = gamma D(omega): integral stays 1
            wmax = 1.1 * w_eig.max()
            if mode_sweep and np.isfinite(wd):
                wmax = max(wmax, 4.5 * wd)
            sel = (w >= 0) & (w <= wmax)
            logd = np.log10(np.maximum(d[:, sel], 1e-12))
            im = bot.pcolormesh(log_edges(e), lin_edges(w[sel]), logd.T, shading="flat", cmap="viridis",
                                vmin=-4, vmax=max(2.0, np.percentile(logd, 99.9)), rasterized=True)
            heat.append(im)
            bot.set_ylim(0, wmax)
            if mode_sweep and np.isfinite(wd):
                bot.axhline(wd, color="white", lw=1.2)
                for n in (2, 3, 4):
                    bot.axhline(n * wd, color="white", lw=0.9, ls=":")
            # inset: E_c < E < E_1 (one energy either side when the sweep has fewer inside)
            if np.isfinite(ec) and np.isfinite(e1) and e1 > ec:
                inside = np.where((e >= ec) & (e <= e1))[0]
                lo = max(0, (inside[0] if len(inside) else np.searchsorted(e, ec)) - 1)
                hi = min(len(e) - 1, (inside[-1] if len(inside) else np.searchsorted(e, e1) - 1) + 1)
                if hi > lo:
                    ins = inset_axes(bot, width="38%", height="40%", loc="upper left", borderpad=1.6)
                    ins.pcolormesh(log_edges(e)[lo:hi + 2], lin_edges(w[sel]), logd[lo:hi + 1].T, shading="flat",
                                   cmap="viridis", norm=im.norm, rasterized=True)
                    ins.set_xscale("log")
                    ins.set_xlim(max(ec, log_edges(e)[lo]), min(e1, log_edges(e)[hi + 1]))
                    ins.set_ylim(0, 1.05 * w_eig.max())
                    if mode_sweep:
                        for x in w_eig:
                            ins.axhline(x, color="white", lw=0.3, alpha=0.55)
                    ins.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
                    ins.tick_params(labelsize=6, colors="white", which="both")
                    ins.set_title(r"$E_c < E < E_1$", fontsize=7, color="white", pad=2)
                    for sp in ins.spines.values():
                        sp.set_color("white")
        for a, col in ((top, "gray"), (bot, "white")):
            if np.isfinite(ec):
                a.axvline(ec, color=col, ls="-", lw=1.1)
            if np.isfinite(e1):
                a.axvline(e1, color=col, ls="--", lw=1.1)
        bot.set_xscale("log")
        bot.set_xlim(log_edges(e)[0], log_edges(e)[-1])
        bot.set_xlabel(ENERGY_LABEL)
        bot.set_ylabel(omega_axis_label(scaled))
        top.set_xlabel(ENERGY_LABEL, fontsize=8)
        panel_letter(top, "ac"[i] if i < 2 else str(i))
        panel_letter(bot, "bd"[i] if i < 2 else str(i))
        if i == 0:
            h = [Line2D([], [], color="gray", ls="-", label=r"$E_c$: first contact breaks"),
                 Line2D([], [], color="gray", ls="--", label=r"$E_1$: one contact missing on average"),
                 Line2D([], [], color="gray", ls="-.", lw=0.6, label=r"$N_c$ at $E = 0$")]
            top.legend(handles=h, fontsize=7, loc="lower left")
            if mode_sweep:
                h = [Line2D([], [], color="k", lw=1.2, label=r"$\omega_{12}$ (driving)"),
                     Line2D([], [], color="k", lw=0.9, ls=":", label=r"$2\omega_{12}, 3\omega_{12}, 4\omega_{12}$"),
                     Line2D([], [], color="k", lw=0.5, label="inset: dynamical-matrix $\\omega_l$")]
                bot.legend(handles=h, fontsize=7, loc="upper right", framealpha=0.85)
    if heat:
        cax = fig.add_subplot(gs[1, ncol])
        fig.colorbar(heat[-1], cax=cax, label=r"$\log_{10} D(\bar\omega^v)$")
    what = "mode 12" if mode_sweep else "a superposition of all eigenmodes"
    fig.text(0.5, 0.005, f"Perturbed along {what}; Hertz frequencies scaled, $\\bar\\omega = \\omega/\\gamma_\\omega$; "
             "vertical solid / dashed lines: $E_c$ / $E_1$", ha="center", fontsize=8)
    return fig


# ---------------------------------------------------------------------------- Figs. 5, 6
def schematic(ax, g):
    """Fig. 5(a): the fixed disks, the mobile disk at its minimum, bonds and bond angles."""
    fixed = g["fixed_position"][:]
    eq = g["equilibrium"][:]
    sigma = float(g.attrs["contact_distance"])  # centre distance at contact = one diameter
    for k, (x, y) in enumerate(fixed):
        ax.add_patch(plt.Circle((x, y), sigma / 2, facecolor="lightgray", edgecolor="black"))
        ax.text(x, y, str(k + 1), ha="center", va="center", fontsize=12)
        ax.plot([eq[0], x], [eq[1], y], "k-", lw=0.8)
    ax.add_patch(plt.Circle(eq, sigma / 2, facecolor="tab:blue", edgecolor="black", alpha=0.3))
    ax.text(eq[0], eq[1] - 0.12 * sigma, "$i$", ha="center", va="top", fontsize=11)
    ang = np.arctan2(fixed[:, 1] - eq[1], fixed[:, 0] - eq[0])
    for a, b in ((0, 1), (1, 2), (2, 0)):
        start, end = ang[a], ang[b]
        span = (end - start) % (2 * np.pi)
        # each bond angle is the arc between consecutive bonds not containing the third
        other = (ang[3 - a - b] - start) % (2 * np.pi)
        if other < span:
            start, end, span = end, start, 2 * np.pi - span
        t = np.linspace(start, start + span, 40)
        r = 0.25 * sigma
        ax.plot(eq[0] + r * np.cos(t), eq[1] + r * np.sin(t), color="tab:red", lw=1)
        mid = start + span / 2
        # the bisector points into the gap between the two fixed disks of the angle
        ax.text(eq[0] + 0.85 * sigma * np.cos(mid), eq[1] + 0.85 * sigma * np.sin(mid),
                rf"$\theta_{{{a + 1}{b + 1}}}$ = {np.degrees(span):.1f}°", ha="center", va="center", fontsize=8,
                color="tab:red")
    ax.set_aspect("equal")
    pad = 0.6 * sigma
    ax.set_xlim(min(fixed[:, 0].min(), eq[0]) - pad, max(fixed[:, 0].max(), eq[0]) + pad)
    ax.set_ylim(min(fixed[:, 1].min(), eq[1]) - pad, max(fixed[:, 1].max(), eq[1]) + pad)
    ax.set_xlabel(r"$x$ ($\sigma$)")
    ax.set_ylabel(r"$y$ ($\sigma$)")
    ax.set_title(f"fixed disks 1-3, mobile disk $i$, $\\Delta$ = {g.attrs['compression']:.0e}", fontsize=9)


def force_map(fig, ax, g, tag):
    x, y = g["x"][:], g["y"][:]
    eq = g["equilibrium"][:]
    delta = float(g.attrs["compression"])
    # displacements in units of the compression, forces in a power of ten: plain tick labels
    xs, ys = (x - eq[0]) / delta, (y - eq[1]) / delta
    m = g["force_magnitude"][:]
    p10 = np.floor(np.log10(m.max())) if m.max() > 0 else 0.0
    m = m / 10 ** p10
    levels = np.linspace(0, np.percentile(m, 99), 16)[1:]
    cs = ax.contour(xs, ys, m, levels=levels, cmap="viridis", linewidths=0.8)
    c = g["contacts"][:]
    ax.contour(xs, ys, c, levels=[0.5, 1.5, 2.5], colors="red", linewidths=1.2)
    for n in (1, 2, 3):
        idx = np.argwhere(c == n)
        if len(idx):
            # the label at the region's point farthest from its edge keeps it inside the region
            iy, ix = idx[np.argmin(np.abs(idx[:, 0] - idx[:, 0].mean()) + np.abs(idx[:, 1] - idx[:, 1].mean()))]
            if c[iy, ix] != n:
                iy, ix = idx[len(idx) // 2]
            ax.text(xs[ix], ys[iy], str(n), color="red", fontsize=12, fontweight="bold", ha="center", va="center")
    ax.set_aspect("equal")
    ax.set_xlabel(r"$(x - x')/\Delta\sigma$")
    ax.set_ylabel(r"$(y - y')/\Delta\sigma$")
    ax.set_title(f"{law_label(tag)}, $\\Delta$ = {delta:.0e}", fontsize=9)
    cb = fig.colorbar(cs, ax=ax, fraction=0.046, pad=0.03, format="%.2f")
    cb.set_label(rf"$|\sum_j \vec F_{{ij}}|$ ($10^{{{int(p10)}}}\,\varepsilon/\sigma$)", fontsize=8)
    cb.ax.tick_params(labelsize=7)


def spectrum_panel(ax, g, k):
    w1 = g.attrs["omega_1"]
    om = g["vacf_omega"][:] / w1
    d = np.maximum(g["vacf_density"][k], 1e-14)
    sel = om <= 5.0
    ax.semilogy(om[sel], d[sel], "b-", lw=0.7)
    lo = max(np.percentile(d[sel], 1), d[sel].max() * 1e-14)
    ax.set_ylim(lo, d[sel].max() * 1e4)  # headroom above the lines for the labels
    for w in g["eigenfrequencies"][:]:
        ax.axvline(w / w1, color="k", lw=1.0)
    pg = f"peaks/{k}"
    if pg in g:
        p = g[pg]
        labels = [text(x) for x in p.attrs.get("labels", [])]
        placed = []
        for fr, kind, lab in sorted(zip(p["frequency"][:] / w1, p["kind"][:], labels)):
            if fr > 5.0 or kind not in (KIND_EIGEN, KIND_HARMONIC, KIND_BEAT):
                continue
            if kind == KIND_HARMONIC:
                ax.axvline(fr, color="k", ls="--", lw=0.8)
            elif kind == KIND_BEAT:
                ax.axvline(fr, color="k", ls=":", lw=0.9)
            else:
                ax.plot([fr], [d[sel].max() * 3], "v", color="tab:green", ms=4)  # the measured line
            row = 0
            while any(abs(fr - q) < 0.17 and r == row for q, r in placed):
                row += 1
            placed.append((fr, row))
            ax.text(fr, 0.985 - 0.13 * row, lab.replace("w", r"$\omega$"), rotation=90, fontsize=6, ha="center",
                    va="top", transform=ax.get_xaxis_transform(),
                    bbox=dict(facecolor="white", edgecolor="none", alpha=0.75, pad=0.3))
    ax.set_xlim(0, 5)
    ax.set_xlabel(r"$\omega^v/\omega^d_1$")
    ax.set_ylabel(r"$D(\omega^v)$")


def fig56(f):
    maps = f["force_map"] if "force_map" in f else {}
    vib = f["vibrate"] if "vibrate" in f else {}
    fig = plt.figure(figsize=(17, 9.5))
    gs = fig.add_gridspec(2, 12, height_ratios=[1, 1], hspace=0.42, wspace=1.2)
    tags = sorted(maps, key=lambda t: ("single" not in t, t))  # (b) single-sided, (c) double-sided
    if tags:
        ax = fig.add_subplot(gs[0, 0:4])
        schematic(ax, maps[tags[0]])
        panel_letter(ax, "a")
    for i, tag in enumerate(tags[:2]):
        ax = fig.add_subplot(gs[0, 4 * (i + 1):4 * (i + 2)])
        force_map(fig, ax, maps[tag], tag)
        panel_letter(ax, "bc"[i])
    fig.text(0.04, 0.71, "Fig. 5", rotation=90, fontsize=13, fontweight="bold", va="center")
    fig.text(0.04, 0.29, "Fig. 6", rotation=90, fontsize=13, fontweight="bold", va="center")
    # Fig. 6: double-sided at every energy, then single-sided at the highest.
    panels = []
    for tag in sorted(vib, key=lambda t: "double" not in t):
        g = vib[tag]["packing0"]
        ne = len(g["energy_per_particle"])
        if "double" in tag:
            panels += [(tag, k) for k in range(ne)]
        elif ne:
            panels.append((tag, ne - 1))
    span = 12 // max(len(panels), 1)
    for i, (tag, k) in enumerate(panels[:12]):
        g = vib[tag]["packing0"]
        ax = fig.add_subplot(gs[1, span * i:span * (i + 1)])
        spectrum_panel(ax, g, k)
        e = g["energy_per_particle"][k]
        nc = g["contacts_mean"][k]
        panel_letter(ax, "abcdefghijkl"[i])
        ax.set_title(f"{law_label(tag)}\n$E/N$ = {e:.0e} $\\varepsilon$, "
                     f"$\\langle N_c\\rangle$ = {nc:.2f}", fontsize=9, pad=4)
    fig.text(0.5, 0.01, "Fig. 6: solid vertical lines, the dynamical-matrix $\\omega_l$; dashed, harmonics; dotted, "
             "beats, each at its measured peak (labels from the result file's /peaks; triangles: the measured "
             "fundamental lines). $E/N$ per mobile disk.", ha="center", fontsize=8)
    return fig


# ---------------------------------------------------------------------------- large-N validation
def validation_groups(f):
    if "dos_validation" in f:
        return [("", f["dos_validation"])]
    out = []
    for tag in by_alpha(list(f["validation"])):
        for name in sorted(f["validation"][tag]):
            out.append((f"{law_label(tag)}, {name.replace('_', ' ')}", f["validation"][tag][name]))
    return out


def validation(f):
    groups = validation_groups(f)
    fig, axes = plt.subplots(2, len(groups), figsize=(6.4 * len(groups), 7.2), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1]})
    for col, (title, g) in enumerate(groups):
        e = g["edges"][()]
        hd, he = g["harmonic_density"][()], np.nan_to_num(g["harmonic_error"][()])
        md, me, flags = g["md_density"][()], g["md_error"][()], g["exceeding"][()]
        energies, holds = g["energy_per_particle"][()], g["holds"][()]
        method = text(g.attrs["method"]).upper()
        ax, dx = axes[0][col], axes[1][col]
        ax.stairs(hd + he, e, baseline=hd - he, fill=True, color="0.75", lw=0)
        ax.stairs(hd, e, color="black", lw=1.6,
                  label=rf"$D(\omega^d)$, {method} ({g.attrs['moments']} moments, {g.attrs['probes']} probes)")
        colors = plt.cm.viridis(np.linspace(0.0, 0.85, max(1, len(energies))))
        for k, en in enumerate(energies):
            ax.stairs(md[k] + me[k], e, baseline=md[k] - me[k], fill=True, color=colors[k], alpha=0.25, lw=0)
            verdict = ("holds" if holds[k] else r"$D$ holds, an MS contact opened" if g["spectrum_holds"][k]
                       else r"$D$ fails ($\chi^2$)")
            ax.stairs(md[k], e, color=colors[k], lw=1.2,
                      label=rf"$D(\omega^v)$, $E/N$ = {en:.1e} $\varepsilon$ ({verdict}, "
                            rf"$W_1/\omega_{{top}}$ = {g['wasserstein'][k]:.1e})")
            sigma = np.sqrt(he ** 2 + me[k] ** 2)
            z = np.where(sigma > 0, (md[k] - hd) / np.where(sigma > 0, sigma, 1), 0.0)
            centers = 0.5 * (e[1:] + e[:-1])
            dx.plot(centers, z, "o-", ms=3, lw=0.8, color=colors[k])
            bad = flags[k] > 0
            dx.plot(centers[bad], z[bad], "x", ms=8, mew=2, color="red")
        for y in (-3, 3):
            dx.axhline(y, color="black", ls="--", lw=0.8)
        dx.axhline(0, color="0.5", lw=0.5)
        ax.set_xlim(0, e[-1])
        dx.set_xlim(0, e[-1])
        # headroom above the curves for the legend, which would otherwise cover the peak
        ax.set_ylim(0, 1.5 * max(np.max(hd + he), np.max(md + me)))
        ax.set_ylabel(r"$D(\omega)$ ($\sqrt{m\sigma_s^2/\varepsilon}$; $\int D\,d\omega = 1$)")
        dx.set_xlabel(r"$\omega$ ($\sqrt{\varepsilon/(m\sigma_s^2)}$)")
        dx.set_ylabel(r"$(D_v - D_d)/\sigma$ per bin")
        ax.legend(fontsize=7, loc="upper left")
        n = int(g.attrs["n"])
        ax.set_title((title + "\n" if title else "") + f"N = {n}, random kick, {len(e) - 1} bins", fontsize=9)
        panel_letter(ax, "ab"[0] if len(groups) == 1 else f"a{col + 1}")
        panel_letter(dx, "ab"[1] if len(groups) == 1 else f"b{col + 1}")
    return fig



def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("result")
    ap.add_argument("prefix")
    ap.add_argument("--figure", default="auto")
    ap.add_argument("--formats", default="png,pdf")
    ap.add_argument("--dpi", type=int, default=110)
    a = ap.parse_args()
    try:
        return plot(a)
    except (OSError, KeyError, ValueError) as e:
        # a missing or unreadable result, or one without the datasets this figure needs
        print(f"jamvib_plot.py: {a.result}: cannot make --figure {a.figure}: {e}", file=sys.stderr)
        return 2


def plot(a):
    with h5py.File(a.result, "r") as f:
        kind = a.figure
        if kind == "auto" and ("validation" in f or "dos_validation" in f):
            kind = "validation"
        if kind == "auto":
            kind = "fig6" if "force_map" in f else "fig3" if "sweep" in f else "fig2" if "vibrate" in f else "fig1"
        makers = {"fig1": fig1, "fig2": fig2, "fig3": lambda h: fig34(h, "fig3"), "fig4": lambda h: fig34(h, "fig4"),
                  "fig5": fig56, "fig6": fig56, "validation": validation}
        if kind not in makers:
            print(f"jamvib_plot.py: --figure {kind!r} is not one of auto, {', '.join(makers)}", file=sys.stderr)
            return 2
        need = {"fig1": "laws", "fig2": "vibrate", "fig3": "sweep", "fig4": "sweep", "fig5": "force_map",
                "fig6": "force_map",  # Figs. 5 and 6 are one three-disk layout
                "validation": "dos_validation" if "dos_validation" in f else "validation"}[kind]
        if need not in f:
            raise KeyError(f"no /{need} group (the scene did not compute what {kind} shows)")
        fig = makers[kind](f)
        if "scene" in f.attrs:
            fig.suptitle(f"{text(f.attrs['scene'])} ({text(f.attrs['profile'])})", fontsize=10)
        if kind in ("fig1", "fig2", "validation"):
            # keep the panels' own titles clear of the scene's title above them
            fig.tight_layout(rect=(0, 0, 1, 0.97) if "scene" in f.attrs else (0, 0, 1, 1))
        for fmt in a.formats.split(","):
            # write beside the target and rename, so a reader never sees a partial figure
            tmp = f"{a.prefix}.tmp.{fmt}"
            fig.savefig(tmp, dpi=a.dpi, format=fmt, bbox_inches="tight")
            os.replace(tmp, f"{a.prefix}.{fmt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
