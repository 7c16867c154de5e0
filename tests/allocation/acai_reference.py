"""An independent reference for ACAI: Du, Quan, Yang & Cai's published algorithm, written from their acai.m."""

from __future__ import annotations

import itertools

import numpy as np


def du_published(Bf: np.ndarray, fmin: np.ndarray, fmax: np.ndarray, G: np.ndarray) -> float:
    """Du, Quan, Yang & Cai's acai.m (2014), step by step: every (k-1)-subset of columns, its null vector xi,
    d_j = |xi' B_2j| (fmax - fmin)/2 - |xi' (B_f fc - G)|; min if all >= 0, else -min |d_j|."""
    from scipy.linalg import null_space

    k, m = Bf.shape
    fc = (fmin + fmax) / 2
    out = []
    for S in itertools.combinations(range(m), k - 1):
        xi = null_space(Bf[:, list(S)].T)[:, 0]
        rest = [j for j in range(m) if j not in S]
        out.append(np.abs(xi @ Bf[:, rest]) @ ((fmax - fmin) / 2)[rest] - abs(xi @ (Bf @ fc - G)))
    out = np.array(out)
    return float(out.min()) if out.min() >= 0 else -float(np.abs(out).min())
