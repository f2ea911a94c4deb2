"""Small dense linear algebra of the controller layers: LAPACK (scipy.linalg.lapack) called directly.

Every control period solves a 3x3, a 6x6 and a 10x10 system; numpy.linalg's per-call wrappers (array
checks, type dispatch, errstate) cost several times the factorisation at these sizes. Same algorithm (LU
with partial pivoting), same error (numpy.linalg.LinAlgError on a singular matrix).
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
