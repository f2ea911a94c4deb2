"""Errors against their bounds, shared by the metrics and the figures (pure numpy)."""

from __future__ import annotations

import numpy as np


def effective_bounds(e_lower, e_upper, M_lo=None, M_hi=None):
    """Status bounds, with the scenario's where a status bound is not > 0 (or not finite)."""
    lo = np.array(e_lower, dtype=float, copy=True)
    hi = np.array(e_upper, dtype=float, copy=True)
    if M_lo is not None:
        bad = ~(np.isfinite(lo) & (lo > 0))
        lo[bad] = np.broadcast_to(M_lo, lo.shape)[bad]
    if M_hi is not None:
        bad = ~(np.isfinite(hi) & (hi > 0))
        hi[bad] = np.broadcast_to(M_hi, hi.shape)[bad]
    return lo, hi


def error_ratio(e, e_lower, e_upper):
    """e_i / e_upper_i where e_i >= 0, -e_i / e_lower_i where e_i < 0 (elementwise, same shape as e).

    A bound that is not > 0 gives inf for a non-zero error on its side (0 for e_i == 0).
    """
    e = np.asarray(e, dtype=float)
    bound = np.where(e >= 0, np.asarray(e_upper, float), np.asarray(e_lower, float))
    mag = np.abs(e)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(bound > 0, mag / np.where(bound > 0, bound, 1.0), np.where(mag > 0, np.inf, 0.0))
    return np.where(np.isnan(e), np.nan, r)
