"""jamvib: vibrations of jammed disk packings.

A thin layer over the jamvib C++ library. Units: epsilon = 1, small-disk diameter 1, mass 1;
frequencies omega in sqrt(epsilon / (m sigma_s^2)); energies are per mobile disk (E/N with N
the disks that are not fixed). Modes are numbered from 1 = the lowest non-trivial mode, after
removing rattlers and the two rigid translations.

    import jamvib
    p = jamvib.pack(n=64, delta_phi=1e-3, seed=2, alpha=1.0)
    p.positions, p.diameters, p.box, p.rattlers     # numpy arrays (N, 2), (N,), (2,), (N,) bool
    p.write("q.h5"); q = jamvib.read_packing("q.h5")
    s = jamvib.spectrum(p)                          # all modes (dense)
    s = jamvib.spectrum(p, lowest=10, vectors=True) # sparse route; s.eigenvectors (K, 2N)
    r = jamvib.vibrate(p, mode=12, energy=1e-12, observe=["vacf", "contacts"])
    K = jamvib.hessian(p)                           # scipy.sparse CSR matrix

Errors raise jamvib.Error with the library's message: jamvib.InputError (also a ValueError)
for bad input, jamvib.NumericalError / ExternalError / InternalError (also RuntimeErrors).
"""
from ._jamvib import (  # noqa: F401
    __version__,
    Error,
    ExternalError,
    InputError,
    InternalError,
    NumericalError,
    Packing,
    Spectrum,
    Validation,
    Vibration,
    author,
    forces,
    pack,
    read_packing,
    reminimize,
    set_author,
    spectrum,
    validate,
    vibrate,
)
from . import _jamvib

__all__ = [
    "Error", "InputError", "NumericalError", "ExternalError", "InternalError",
    "Packing", "Spectrum", "Vibration", "Validation",
    "pack", "read_packing", "reminimize", "forces", "hessian", "spectrum", "vibrate", "validate",
    "set_author", "author",
]


def hessian(packing, *, alpha=None, sides=None, unstressed=False, mass_weighted=True):
    """hessian(packing, *, alpha=None, sides=None, unstressed=False, mass_weighted=True) -> scipy.sparse.csr_matrix

    The dynamical matrix K = d^2 V / dx dx (paper Eq. 2) of the packing, 2N x 2N with rows and
    columns interleaved (x_0, y_0, x_1, y_1, ...), units epsilon / sigma_s^2 (divided by
    sqrt(m_i m_j) when mass_weighted, so that its eigenvalues are omega^2). Pairs touching a
    rattler are left out (their rows are zero). alpha/sides: the law (default: the packing's);
    unstressed: drop the tension term (V'/r)(I - nn). Needs scipy.
    """
    import scipy.sparse

    rows, cols, values, n = _jamvib._hessian_triplets(packing, alpha, sides, unstressed, mass_weighted)
    # COO sums the duplicate entries of the pair blocks.
    return scipy.sparse.coo_matrix((values, (rows, cols)), shape=(n, n)).tocsr()
