"""The optional solver packages (``alloc.rays.lp._packages``): whether one is importable, the message naming what
to install when it is not, and HiGHS made quiet without losing the process's stdout and stderr."""

from __future__ import annotations

import os

import pytest
from conftest import assert_message

from alloc.errors import SolverUnavailableError
from alloc.rays.lp._packages import importable, quiet_highs, require_package


def test_importable_says_yes_for_an_installed_module():
    assert importable("numpy") is True
    assert importable("no_such_module_here") is False


def test_missing_package_messages_name_what_to_install():
    with pytest.raises(SolverUnavailableError) as info:
        require_package("no_such_module_xyz", "lp:x")
    assert_message(info, "'lp:x'", "no_such_module_xyz", "pip install no_such_module_xyz", "pip install 'alloc[solvers]'")
    with pytest.raises(SolverUnavailableError) as info:
        require_package("no_such_module_xyz", "lp:highs", "highspy")
    assert_message(info, "'lp:highs'", "pip install highspy")
    assert "alloc[solvers]" not in str(info.value) and "no_such_module_xyz" not in str(info.value)


def test_quiet_highs_turns_output_off_and_restores_stdout_and_stderr(capfd):
    highspy = pytest.importorskip("highspy")
    h = quiet_highs(highspy)
    flag = h.getOptionValue("output_flag")
    assert (flag[1] if isinstance(flag, tuple) else flag) is False  # highspy returns (status, value) or the value
    os.write(1, b"stdout after\n")
    os.write(2, b"stderr after\n")
    out, err = capfd.readouterr()
    assert "stdout after" in out and "stderr after" in err
