"""jamvib from Python, notebook style: each `# %%` cell can run on its own in Jupyter or VS Code.

A jammed packing, its density of vibrational states, and a constant-energy run along one mode
whose velocity spectrum peaks at the mode's harmonic frequency (the paper's linear-response
check, Schreck, O'Hern & Shattuck). Units: epsilon = 1, small-disk diameter 1, mass 1;
omega in sqrt(epsilon / (m sigma_s^2)); energies per mobile disk.

usage: python3 example.py [--output-dir DIR]   (writes DIR/example-dos.png, DIR/example-vacf.png)
"""
# %% Setup
import argparse
import os

import numpy as np

import jamvib

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--output-dir", default=".", help="where the figures go (default: here)")
args, _ = parser.parse_known_args()  # tolerate the arguments a notebook kernel passes
os.makedirs(args.output_dir, exist_ok=True)

# %% A mechanically stable packing: 128 bidisperse disks (ratio 1.4), delta_phi = 1e-3 above onset
p = jamvib.pack(n=128, delta_phi=1e-3, seed=2, alpha=1.0)
info = p.summary()
print(p)
print(f"contacts {info['contacts']} (isostatic {info['isostatic_contacts']}), rattlers {info['rattlers']}, "
      f"E/N = {info['energy_per_particle']:.3e} per mobile disk, P = {info['pressure']:.3e}")

# %% All modes (dense) and the density of states D(omega), normalized to int D domega = 1
s = jamvib.spectrum(p)
counts, edges = np.histogram(s.frequencies, bins=30, density=True)
print(f"{len(s)} modes, omega in [{s.frequencies[0]:.4f}, {s.frequencies[-1]:.4f}], "
      f"int D domega = {np.sum(counts * np.diff(edges)):.6f}")

# %% Perturb mode 12 at E/N = 1e-12 (far below contact breaking) and integrate at constant energy
mode = 12
r = jamvib.vibrate(p, mode=mode, energy=1e-12, observe=["vacf", "contacts"])
peak = r.vacf_omega[np.argmax(r.vacf_density)]
offset_bins = abs(peak - r.omega_mode) / r.vacf_resolution
print(f"mode {mode}: omega = {r.omega_mode:.5f}, VACF peak at {peak:.5f} ({offset_bins:.2f} native bins off), "
      f"{100 * r.weight_at_mode:.2f} % of D(omega^v) within 3 bins; energy drift {r.energy_drift:.1e}, "
      f"contacts {r.contacts_mean:.1f} of {r.contacts_initial}")

# %% Figures (if matplotlib is installed)
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    plt = None
if plt is not None:
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    ax.stairs(counts, edges)
    ax.set_xlabel(r"$\omega$")
    ax.set_ylabel(r"$D(\omega)$")
    ax.set_title(f"N = {p.n}, $\\Delta\\phi$ = {p.delta_phi:.0e}")
    fig.tight_layout()
    fig.savefig(os.path.join(args.output_dir, "example-dos.png"), dpi=120)
    fig, ax = plt.subplots(figsize=(4.5, 3.2))
    ax.semilogy(r.vacf_omega, np.maximum(r.vacf_density, 1e-12))
    ax.axvline(r.omega_mode, color="k", ls=":", label=rf"$\omega_{{{mode}}}$")
    ax.set_xlim(0, 2 * r.omega_mode)
    ax.set_xlabel(r"$\omega^v$")
    ax.set_ylabel(r"$D(\omega^v)$")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(args.output_dir, "example-vacf.png"), dpi=120)
    print(f"figures in {args.output_dir}")

# %% In the harmonic regime the measured peak sits within one native bin of the predicted omega
if offset_bins > 1 or r.contact_broken:
    raise SystemExit("unexpected: the response is not harmonic")
