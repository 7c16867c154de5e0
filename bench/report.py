"""Markdown table of a pytest-benchmark run of ``bench/``.

Usage::

    pytest bench --benchmark-json=FILE
    python bench/report.py --json FILE

Without ``--json`` the newest file under ``.benchmarks/`` (pytest-benchmark's
``--benchmark-autosave`` directory) is read.  ``--record FILE`` also writes the
run's record: what the table is made of (each benchmark's group, name, extra
info and median, quartiles, minimum and rounds; the machine and commit lines),
a few dozen kB where pytest-benchmark's JSON holds every round.  The README's
table comes from the record committed as ``bench/readme-run.json``, and
``tests/test_readme_claims.py`` renders it again and compares.  One row per benchmark: group,
method, median time per call, median time per direction and the speed-up
over ``scipy`` per direction, ``scipy``'s median time per direction divided
by the method's.  Groups without ``scipy`` (the large geometric batches) are
compared with ``scipy`` in the n = 1,000 ray group of the same (k, m),
marked with a dagger.  Only the standard library is used.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

BASELINE = "scipy"
#: n of the LP ray group whose scipy time is the baseline of groups without scipy.
FALLBACK_N = 1_000
KIND_ORDER = ("rays", "rays-setup", "alloc", "construct")
METHOD_ORDER = (
    "hrep",
    "triangles",
    "qhull",
    "geometric",
    "lp:highs",
    "lp:clarabel",
    "cvxpy:HIGHS",
    "cvxpy:CLARABEL",
    "scipy",
    "construct",
)
_GROUP = re.compile(r"^(?:(?P<kind>[a-z]+)-)?k(?P<k>\d+)-m(?P<m>\d+)(?:-n(?P<n>\d+))?$")


@dataclass(frozen=True)
class Row:
    """One benchmark of the run.

    Attributes
    ----------
    group : str
    kind : str
        ``"rays"``, ``"alloc"`` or ``"construct"``.
    k, m, n : int
        Set shape and directions per call (0 for construction).
    method : str
    median : float
        Median seconds per call.
    rounds : int
    """

    group: str
    kind: str
    k: int
    m: int
    n: int
    method: str
    median: float
    rounds: int

    @property
    def per_direction(self) -> float | None:
        """Median seconds per direction, or None when the call has no directions."""
        return self.median / self.n if self.n > 0 else None


def parse_row(bench: dict[str, object]) -> Row | None:
    """A :class:`Row` from one entry of the JSON's ``benchmarks`` list (None if it has no stats)."""
    stats = bench.get("stats")
    if not isinstance(stats, dict) or "median" not in stats:
        return None
    group = str(bench.get("group") or "")
    info = bench.get("extra_info") or {}
    match = _GROUP.match(group)
    parsed = match.groupdict() if match else {}
    kind = str(info.get("kind") or parsed.get("kind") or "rays")
    name = str(bench.get("name", ""))
    method = info.get("method")
    if method is None:  # ids end in "-<method>]"
        tail = re.search(r"\[(?:.*-)?([^-\]]+)\]$", name)
        method = tail.group(1) if tail else name
    return Row(
        group=group,
        kind=kind,
        k=int(info.get("k", parsed.get("k") or 0)),
        m=int(info.get("m", parsed.get("m") or 0)),
        n=int(info.get("n", parsed.get("n") or 0)),
        method=str(method),
        median=float(stats["median"]),
        rounds=int(stats.get("rounds", 0)),
    )


def format_seconds(seconds: float | None) -> str:
    """``seconds`` with a unit from ns to s, three significant digits; an em dash for None."""
    if seconds is None:
        return "—"
    for unit, factor in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if seconds >= factor:
            return f"{seconds / factor:.3g} {unit}"
    return f"{seconds / 1e-9:.3g} ns"


def format_ratio(ratio: float | None, fallback: bool) -> str:
    """Speed-up as ``12.3×`` (``1,234×`` from 1,000 on), dagger when against the fallback baseline."""
    if ratio is None:
        return "—"
    text = f"{ratio:,.0f}×" if ratio >= 1000 else f"{ratio:.3g}×"
    return text + (" †" if fallback else "")


def _sort_key(row: Row) -> tuple[int, int, int, int, int, str]:
    kind = KIND_ORDER.index(row.kind) if row.kind in KIND_ORDER else len(KIND_ORDER)
    method = METHOD_ORDER.index(row.method) if row.method in METHOD_ORDER else len(METHOD_ORDER)
    return (kind, row.k, row.m, row.n, method, row.method)


def baseline(row: Row, rows: list[Row]) -> tuple[float | None, bool]:
    """scipy's median seconds per direction to compare ``row`` with, and whether it is the fallback.

    scipy in the same group if it is there, else scipy in the n = 1,000 ray
    group of the same (k, m); (None, False) when neither exists or the row
    has no directions.
    """
    if row.per_direction is None:
        return None, False
    for other in rows:
        if other.group == row.group and other.method == BASELINE:
            return other.per_direction, False
    for other in rows:
        if (other.kind, other.k, other.m, other.n, other.method) == ("rays", row.k, row.m, FALLBACK_N, BASELINE):
            return other.per_direction, True
    return None, False


def machine_line(data: dict[str, object]) -> str:
    """One line on where and when the run was made, from the JSON's machine and commit info."""
    machine = data.get("machine_info") or {}
    cpu = machine.get("cpu") or {}
    brand = cpu.get("brand_raw") or machine.get("processor") or machine.get("machine") or "unknown CPU"
    cores = cpu.get("count")
    parts = [str(brand) + (f", {cores} logical cores" if cores else "")]
    if machine.get("python_version"):
        parts.append(f"Python {machine['python_version']}")
    if data.get("datetime"):
        parts.append(str(data["datetime"])[:19].replace("T", " "))
    commit = (data.get("commit_info") or {}).get("id")
    if commit:
        parts.append(f"commit {str(commit)[:10]}" + (" (dirty)" if data["commit_info"].get("dirty") else ""))
    return "; ".join(parts)


def render(data: dict[str, object]) -> str:
    """The Markdown report of one pytest-benchmark JSON document."""
    rows = sorted(
        (row for row in (parse_row(b) for b in data.get("benchmarks", [])) if row is not None), key=_sort_key
    )
    lines = [
        "All times are medians on this machine: " + machine_line(data) + ".",
        "",
        "| group | method | median / call (this machine) | median / direction (this machine) "
        "| speed-up vs scipy (per direction) | rounds |",
        "| --- | --- | ---: | ---: | ---: | ---: |",
    ]
    fallback_used = False
    for row in rows:
        base, fallback = baseline(row, rows)
        ratio = base / row.per_direction if base is not None and row.per_direction else None
        fallback_used |= fallback and ratio is not None
        lines.append(
            f"| {row.group} | {row.method} | {format_seconds(row.median)} | {format_seconds(row.per_direction)} "
            f"| {format_ratio(ratio, fallback)} | {row.rounds} |"
        )
    if fallback_used:
        lines += ["", f"† against scipy's time per direction in the n = {FALLBACK_N:,} ray group of the same (k, m)."]
    lines += [
        "",
        "Speed-up = scipy's median time per direction / the method's.  LP methods build their model in every "
        "call, so at n = 1 their time is mostly set-up; construction rows have no directions.",
    ]
    return "\n".join(lines)


#: The statistics of each benchmark a record keeps.
RECORD_STATS = ("median", "q1", "q3", "min", "rounds")


def record(data: dict[str, object]) -> dict[str, object]:
    """The part of a pytest-benchmark JSON document that :func:`render` reads, with each benchmark's quartiles.

    Parameters
    ----------
    data : dict
        pytest-benchmark's ``--benchmark-json`` document.

    Returns
    -------
    dict
        ``machine_info`` (CPU brand and count, Python version), ``datetime``,
        ``commit_info`` (id, dirty) and ``benchmarks`` (group, name, extra_info
        and the :data:`RECORD_STATS`); ``render(record(data)) == render(data)``.
    """
    machine = data.get("machine_info") or {}
    cpu = machine.get("cpu") or {}
    commit = data.get("commit_info") or {}
    benchmarks = []
    for bench in data.get("benchmarks", []):
        stats = bench.get("stats")
        if not isinstance(stats, dict) or "median" not in stats:
            continue
        benchmarks.append({"group": bench.get("group"), "name": bench.get("name"), "extra_info": bench.get("extra_info") or {},
                           "stats": {key: stats[key] for key in RECORD_STATS if key in stats}})
    return {
        "machine_info": {"cpu": {key: cpu[key] for key in ("brand_raw", "count") if key in cpu},
                         **({"python_version": machine["python_version"]} if "python_version" in machine else {})},
        "datetime": data.get("datetime"),
        "commit_info": {key: commit[key] for key in ("id", "dirty") if key in commit},
        "benchmarks": benchmarks,
    }


def newest_autosave(root: Path) -> Path | None:
    """The most recently modified JSON under ``root/.benchmarks``, if any."""
    files = sorted((root / ".benchmarks").glob("**/*.json"), key=lambda p: p.stat().st_mtime)
    return files[-1] if files else None


def main(argv: list[str] | None = None) -> int:
    """Command line: print the Markdown table of ``--json FILE`` (default: newest autosaved run)."""
    parser = argparse.ArgumentParser(description="Markdown table of a pytest-benchmark JSON of bench/.")
    parser.add_argument("--json", type=Path, default=None, help="pytest --benchmark-json output")
    parser.add_argument("--record", type=Path, default=None, help="also write the run's record (what the table is made of) to this file")
    args = parser.parse_args(argv)
    path = args.json or newest_autosave(Path(__file__).resolve().parent.parent)
    if path is None:
        parser.error("no --json FILE given and no run under .benchmarks/; run pytest bench --benchmark-json=FILE")
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        parser.error(f"cannot read {path}: {exc}")
    if not data.get("benchmarks"):
        parser.error(f"{path} has no benchmarks (was the run made with --benchmark-disable?)")
    if args.record is not None:
        try:
            args.record.write_text(json.dumps(record(data), indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
        except OSError as exc:
            parser.error(f"cannot write {args.record}: {exc}")
    print(render(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
