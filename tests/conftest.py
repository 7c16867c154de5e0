"""Shared fixtures: random sets with asymmetric limits and the named degenerate cases."""

from __future__ import annotations

import numpy as np
import pytest

from alloc import AttainableMomentSet


def random_set(k: int, m: int, seed: int, *, inside: bool = True) -> AttainableMomentSet:
    """A random set with asymmetric limits and an origin at a random interior point."""
    rng = np.random.default_rng(seed)
    B = rng.standard_normal((k, m))
    u_min = -rng.random(m) - 0.05
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.2, 0.8, m)) if inside else None
    return AttainableMomentSet(B, u_min, u_max, origin=origin)


def _degenerate_matrices() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(42)
    out = {}
    B = rng.standard_normal((3, 7))
    B[:, 3] = 2.5 * B[:, 0]
    out["parallel-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 5] = -0.7 * B[:, 2]
    out["antiparallel-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 2] = 0.3 * B[:, 0] - 1.7 * B[:, 1]
    B[:, 4] = B[:, 0] + B[:, 1]
    out["three-coplanar-columns"] = B
    B = rng.standard_normal((3, 7))
    B[:, 2] = 0.0
    out["zero-column"] = B
    out["small-integer"] = np.array(
        [[1, 1, 1, 1, 0, 0, 1], [1, -1, 0, 0, 1, 1, 0], [0, 0, 1, -1, 1, -1, 2]], dtype=float
    )
    out["octocopter-integer"] = np.array(
        [[1] * 8, [1, 1, 1, 1, -1, -1, -1, -1], [1, -1, 1, -1, 1, -1, 1, -1]], dtype=float
    )
    B = rng.standard_normal((3, 7))
    B[:, 1] = B[:, 0] + 1e-9 * rng.standard_normal(3)
    out["near-parallel-1e-9"] = B
    B = rng.standard_normal((4, 9))
    B[:, 4] = B[:, 0] - B[:, 1] + 0.5 * B[:, 2]
    B[:, 7] = -B[:, 3]
    out["4d-dependent-columns"] = B
    return out


DEGENERATE = _degenerate_matrices()


@pytest.fixture(params=sorted(DEGENERATE))
def degenerate_set(request) -> tuple[str, AttainableMomentSet]:
    B = DEGENERATE[request.param]
    rng = np.random.default_rng(7)
    m = B.shape[1]
    u_min = -rng.random(m) - 0.1
    u_max = rng.random(m) + 0.1
    origin = B @ (u_min + (u_max - u_min) * rng.uniform(0.3, 0.7, m))
    return request.param, AttainableMomentSet(B, u_min, u_max, origin=origin)
