"""Shared fixtures: random sets with asymmetric limits and the named degenerate cases."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from alloc import AttainableMomentSet


@pytest.fixture(scope="session", autouse=True)
def _private_aero_cache(tmp_path_factory):
    """Tables built for test plants go to a folder of this test run, never to the user's cache (ALLOC_CACHE_DIR)."""
    import os

    previous = os.environ.get("ALLOC_CACHE_DIR")
    os.environ["ALLOC_CACHE_DIR"] = str(tmp_path_factory.mktemp("alloc-cache"))
    yield
    if previous is None:
        os.environ.pop("ALLOC_CACHE_DIR", None)
    else:
        os.environ["ALLOC_CACHE_DIR"] = previous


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


#: Bound on the platform dependence of a regenerated aerodynamic table, in units in the last place of each
#: column's largest magnitude: every entry is a sum over at most 7 components of products of a few libm
#: results (sin, cos, atan2: within 1 ulp each, but not the same bits on every libm) and q-normalised areas,
#: so its rounding stays within a few tens of ulp of the column's largest value.
TABLE_ULPS = 32


def assert_tables_close(new_csv, committed_csv, *, ulps: int = TABLE_ULPS, show: int = 5) -> None:
    """A regenerated coefficient table is the committed one: same header and grid exactly, values to ``ulps``.

    Fails fast with a count and the first ``show`` differing rows, never a whole-file diff (pytest's
    difflib diff of two 10,000-line texts runs for tens of minutes).
    """
    new_lines = Path(new_csv).read_text().splitlines()
    old_lines = Path(committed_csv).read_text().splitlines()
    assert new_lines[:1] == old_lines[:1], f"header {new_lines[:1]} differs from the committed {old_lines[:1]}"
    assert len(new_lines) == len(old_lines), f"{len(new_lines)} lines against the committed {len(old_lines)}"
    new = np.array([[float(v) for v in ln.split(",")] for ln in new_lines[1:]])
    old = np.array([[float(v) for v in ln.split(",")] for ln in old_lines[1:]])
    grid_diff = np.flatnonzero(np.any(new[:, :2] != old[:, :2], axis=1))
    assert grid_diff.size == 0, f"{grid_diff.size} rows have other grid nodes; first: line {grid_diff[0] + 2}"
    tol = ulps * np.finfo(float).eps * np.max(np.abs(old[:, 2:]), axis=0)
    bad = np.flatnonzero(np.any(np.abs(new[:, 2:] - old[:, 2:]) > tol, axis=1))
    if bad.size:
        rows = "\n".join(f"  line {i + 2}: new {new_lines[i + 1]}\n  {'':{len(str(i + 2)) + 5}} was {old_lines[i + 1]}"
                         for i in bad[:show])
        raise AssertionError(f"{bad.size} of {old.shape[0]} rows differ by more than {ulps} ulp of their column's "
                             f"largest value (tolerances {tol}); the first {min(show, bad.size)}:\n{rows}")


def assert_table_metadata_matches(new_json, committed_json) -> None:
    """The regenerated table's JSON is the committed one but for the CSV's hash (its last bits are the platform's)."""
    import hashlib
    import json

    new, old = json.loads(Path(new_json).read_text()), json.loads(Path(committed_json).read_text())
    new_hash, old_hash = new.pop("csv_sha256"), old.pop("csv_sha256")
    assert new == old, [k for k in set(new) | set(old) if new.get(k) != old.get(k)]
    csv_text = (Path(new_json).parent / new["csv"]).read_bytes()
    assert new_hash == hashlib.sha256(csv_text).hexdigest(), "the new JSON's csv_sha256 is not its CSV's"
    assert len(old_hash) == 64
