"""Run the default ``alloc`` commands into a folder, or compare two such folders.

Used to prove that a refactor leaves every output unchanged::

    python tools/compare_outputs.py run OUT_DIR [NAME ...]  # with the alloc under test on sys.path
    python tools/compare_outputs.py compare BASE NEW   # exit 1 on any difference

Numbers are compared bit for bit, except measured wall times (keys naming
seconds, times, speed-ups), which differ between any two runs; PNG figures
are compared by their pixels (except ``verify_time.png``, a histogram of
wall times).  Wall-clock fields are listed by name below.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from pathlib import Path

import numpy as np

#: Keys whose values are wall-clock measurements (compared by presence and type only).
TIMING_KEYS = {"seconds", "batch_per_direction_s", "single_call_speedup_vs_scipy", "total_s", "per_call_s", "per_direction_s",
               "speedup_vs_scipy", "speedup_vs_fastest_lp",
               "batch_s", "single_call_s", "one_cost_evaluation", "elapsed_s", "solve_s", "build_s",
               "provenance",  # run context: versions, commit, time, command line
               "timings"}  # every result's wall times, beside its science (alloc._result.Result)

COMMANDS = {
    "verify": ["verify", "--directions", "2000", "--single-calls", "50", "--out", "{out}/verify"],
    "rms": ["rms", "--out", "{out}/rms"],
    "rms_study_directions": ["rms", "--study", "directions", "--executor", "serial", "--out", "{out}/rms_sd"],
    "rms_study_attitude": ["rms", "--study", "attitude", "--executor", "serial", "--out", "{out}/rms_sa"],
    "optimize": ["optimize", "--mode", "both", "--out", "{out}/optimize"],
    "failures": ["failures", "--executor", "serial", "--out", "{out}/failures"],
    "uncertainty": ["uncertainty", "--samples", "40", "--executor", "serial", "--out", "{out}/uncertainty"],
    "ams": ["ams", "--out", "{out}/ams/ams.json"],
    "trim": ["trim", "--out", "{out}/trim/trim.csv"],
    "scale": ["scale", "--set", "{data}/sets/rotor8.json", "--directions", "{out}/dirs.json", "--out", "{out}/scale/scale.csv"],
    "allocate": ["allocate", "--set", "{data}/sets/rotor8.json", "--demands", "{out}/demands.json", "--out", "{out}/allocate/allocate.json"],
    "sets": ["sets"],
    "aero": ["aero", "build", "--plant", "quad4", "--out", "{out}/aero"],
}


def run(out: Path, only: tuple[str, ...] = ()) -> None:
    import alloc
    from alloc.cli import main

    data = Path(alloc.__file__).resolve().parents[1] / "data"
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    rows = (rng.normal(size=(50, 3)) * 0.2).tolist()
    (out / "dirs.json").write_text(json.dumps({"directions": rows}))
    (out / "demands.json").write_text(json.dumps({"demands": rows}))
    for name, argv in COMMANDS.items():
        if only and name not in only:
            continue
        argv = [a.format(out=out, data=data) for a in argv]
        for sub in ("scale", "allocate", "trim", "ams"):
            (out / sub).mkdir(exist_ok=True)
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            status = main(argv)
        (out / f"{name}.stdout").write_text(buf.getvalue())
        (out / f"{name}.status").write_text(str(status))
        print(f"{name}: exit {status}", file=sys.stderr)


def _same(a: object, b: object, path: str, diffs: list[str]) -> None:
    key = path.rsplit(".", 1)[-1]
    if key in TIMING_KEYS:
        if type(a) is not type(b):
            diffs.append(f"{path}: type {type(a).__name__} vs {type(b).__name__}")
        return
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if (k not in a or k not in b) and k in TIMING_KEYS:
                continue  # a wall time moved under "timings" is not a difference of the science
            if k not in a or k not in b:
                diffs.append(f"{path}.{k}: only in {'new' if k not in a else 'base'}")
            else:
                _same(a[k], b[k], f"{path}.{k}", diffs)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            diffs.append(f"{path}: length {len(a)} vs {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]", diffs)
    elif a != b:
        diffs.append(f"{path}: {a!r} vs {b!r}")


def compare(base: Path, new: Path) -> int:
    diffs: list[str] = []
    files = sorted(p.relative_to(base) for p in base.rglob("*") if p.is_file())
    new_files = sorted(p.relative_to(new) for p in new.rglob("*") if p.is_file())
    for missing in sorted(set(files) ^ set(new_files)):
        diffs.append(f"{missing}: only in {'base' if missing in files else 'new'}")
    for rel in files:
        a, b = base / rel, new / rel
        if not b.exists():
            continue
        if rel.suffix == ".json":
            _same(json.loads(a.read_text()), json.loads(b.read_text()), str(rel), diffs)
        elif rel.suffix == ".npz":
            za, zb = np.load(a), np.load(b)
            if sorted(za.files) != sorted(zb.files):
                diffs.append(f"{rel}: arrays {sorted(za.files)} vs {sorted(zb.files)}")
            for k in set(za.files) & set(zb.files):
                if "per_call_s" in k:
                    continue
                if not np.array_equal(za[k], zb[k], equal_nan=za[k].dtype.kind == "f"):
                    diffs.append(f"{rel}:{k} differs")
        elif rel.suffix == ".png":
            import matplotlib.image as mpimg

            if rel.name != "verify_time.png" and not np.array_equal(mpimg.imread(a), mpimg.imread(b)):
                diffs.append(f"{rel}: pixels differ")
        elif rel.suffix == ".stdout":
            la = [ln.replace(str(base), "OUT") for ln in a.read_text().splitlines() if not _timing_line(ln)]
            lb = [ln.replace(str(new), "OUT") for ln in b.read_text().splitlines() if not _timing_line(ln)]
            if la != lb:
                diffs.append(f"{rel}: text differs")
        elif rel.suffix in (".csv", ".md") and rel.name.startswith("rms_study"):
            ra = [r.rsplit(",", 1)[0] if rel.suffix == ".csv" else r for r in a.read_text().splitlines()]
            rb = [r.rsplit(",", 1)[0] if rel.suffix == ".csv" else r for r in b.read_text().splitlines()]
            if ra != rb:
                diffs.append(f"{rel}: differs")
        elif a.read_bytes() != b.read_bytes():
            diffs.append(f"{rel}: bytes differ")
    for d in diffs:
        print(d)
    print(f"{len(files)} files compared, {len(diffs)} differences")
    return 1 if diffs else 0


def _timing_line(line: str) -> bool:
    return any(w in line for w in (" µs", " ms", " s;", " s (", "seconds:", "×", " s\n")) or line.rstrip().endswith(" s")


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "run":
        run(Path(sys.argv[2]), tuple(sys.argv[3:]))
    elif len(sys.argv) == 4 and sys.argv[1] == "compare":
        sys.exit(compare(Path(sys.argv[2]), Path(sys.argv[3])))
    else:
        sys.exit(__doc__)
