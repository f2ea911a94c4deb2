"""Small dense linear algebra of the controller layers: LAPACK (scipy.linalg.lapack) called directly.

Every control period solves a 3x3, a 6x6 (10 right-hand sides) and a 10x10 system and takes one 3x3 SVD;
numpy.linalg's per-call wrappers (array checks, type dispatch, errstate) cost several times the
factorisation at these sizes. Same algorithms (LU with partial pivoting, divide-and-conquer SVD), same
errors (numpy.linalg.LinAlgError on a singular matrix or a failed SVD).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def solve(A, B) -> np.ndarray:
    """A^-1 B for a square A (n, n) and B (n,) or (n, k), as numpy.linalg.solve."""
    _, _, x, info = lapack.dgesv(A, B)
    if info > 0:
        raise np.linalg.LinAlgError("Singular matrix")
    if info < 0:
        raise ValueError(f"dgesv: illegal argument {-info}")
    return x


def singular_values(A) -> np.ndarray:
    """Singular values of A, in descending order, as numpy.linalg.svd(A, compute_uv=False)."""
    _, s, _, info = lapack.dgesdd(A, compute_uv=0)
    if info > 0:
        raise np.linalg.LinAlgError("SVD did not converge")
    if info < 0:
        raise ValueError(f"dgesdd: illegal argument {-info}")
    return s
