"""Which ray kernel a call runs: ``ALLOC_RAY_KERNEL`` and the ``auto`` rule (numpy until enough work was asked)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from alloc.errors import InputError
from alloc.geometry import kernels

needs_numba = pytest.mark.skipif(not kernels.numba_available(), reason="numba is not installed")


def test_auto_runs_numpy_until_enough_work_was_asked(monkeypatch):
    monkeypatch.delenv("ALLOC_RAY_KERNEL", raising=False)
    monkeypatch.setattr(kernels, "_NUMBA_MODULE", "alloc.geometry.a_module_never_imported")
    monkeypatch.setattr(kernels, "_auto_scores", 0)
    assert kernels.call_backend(kernels.FIRST_LOAD_SCORES // 2) == "numpy"
    assert kernels.call_backend(kernels.FIRST_LOAD_SCORES // 2 - 1) == "numpy"
    assert kernels._auto_scores == kernels.FIRST_LOAD_SCORES - 1
    assert kernels.call_backend(kernels.SMALL_CALL_SCORES) == kernels.kernel_backend()  # the work adds up: compiled now
    assert kernels.call_backend(kernels.SMALL_CALL_SCORES - 1) == "numpy"  # a small call: always numpy
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "numpy")
    assert kernels.call_backend(1) == "numpy"
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "bogus")
    with pytest.raises(InputError, match="environment variable ALLOC_RAY_KERNEL must be one of auto, numba, numpy; got 'bogus'"):
        kernels.call_backend(1)


@needs_numba
def test_auto_uses_the_loaded_compiled_module_for_any_call_but_small_ones(monkeypatch):
    """Once loaded, auto compiles every call of SMALL_CALL_SCORES or more; a smaller one runs numpy, so that one
    direction's λ (numpy's matrix-vector product) has the same bits whatever ran before in the process."""
    monkeypatch.delenv("ALLOC_RAY_KERNEL", raising=False)
    kernels._numba_module()  # loaded
    assert kernels.call_backend(kernels.SMALL_CALL_SCORES) == "numba"
    assert kernels.call_backend(1) == "numpy"
    monkeypatch.setenv("ALLOC_RAY_KERNEL", "numba")
    assert kernels.call_backend(1) == "numba"


def test_a_one_shot_rms_analysis_does_not_import_numba():
    code = (
        "import sys; from alloc.aircraft import load_plant; from alloc.controllability.rms import analyse; "
        "r = analyse(load_plant('evtol8')); print('numba' in sys.modules, r.n_directions)"
    )
    env = {k: v for k, v in os.environ.items() if k != "ALLOC_RAY_KERNEL"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.split() == ["False", "3456"]


@needs_numba
def test_a_report_does_not_depend_on_whether_the_compiled_kernel_was_loaded_before():
    """Before: the searched worst direction's a_AMS differed in its last bit after 5e7 scores had loaded numba."""
    code = (
        "import json, sys; from alloc.geometry import kernels; from alloc.aircraft import load_plant; "
        "from alloc.controllability.rms import analyse; preload = sys.argv[1] == '1'; "
        "preload and kernels.load_compiled(); r = analyse(load_plant('evtol8')); w = r.worst_direction; "
        "print(json.dumps([w.margin, w.a_attainable, list(map(float, w.direction))]))"
    )
    env = {k: v for k, v in os.environ.items() if k != "ALLOC_RAY_KERNEL"}
    out = [subprocess.run([sys.executable, "-c", code, flag], capture_output=True, text=True, check=True, env=env).stdout
           for flag in ("0", "1")]
    assert out[0] == out[1] and out[0].startswith("[")


def test_an_empty_environment_variable_means_auto(monkeypatch):
    monkeypatch.setenv(kernels.ENV_VAR, "")
    assert kernels.kernel_backend() == ("numba" if kernels.numba_available() else "numpy")
    monkeypatch.setenv(kernels.ENV_VAR, "  NumPy ")
    assert kernels.kernel_backend() == "numpy"
