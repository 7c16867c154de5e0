"""Each method's options where users set them: ``alloc compare --option/--spec`` and ``alloc allocate --method/--option``.

Every number is checked against the library called directly with the same options (the command only parses and
writes), and the moment errors against ``||B u - demand||`` recomputed here from the written commands.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from alloc.allocation import DaisyOptions, WlsOptions, allocate
from alloc.cli import main
from alloc.runtime.files import load_set

GROUPS = [[0, 1, 2, 3], [4, 5, 6, 7]]


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code)


@pytest.fixture(scope="module")
def rotor8():
    return load_set("rotor8")


@pytest.fixture(scope="module")
def compared(tmp_path_factory):
    """One ``alloc compare`` run: pinv-clip from --methods, daisy and a γ = 1e3 wls from --spec, γ set by --option."""
    tmp = tmp_path_factory.mktemp("cmp")
    spec = tmp / "spec.toml"
    spec.write_text('[daisy]\ngroups = [[0, 1, 2, 3], [4, 5, 6, 7]]\n\n[wls-soft]\nmethod = "wls"\n')
    out = tmp / "o"
    argv = ["compare", "--set", "rotor8", "--methods", "pinv-clip", "--spec", str(spec), "--option", "wls-soft.gamma=1e3",
            "--demands", "300", "--directions", "40", "--out", str(out), "--no-figures", "--quiet"]
    assert main(argv) == 0
    data = json.loads((out / "compare.json").read_text())
    with np.load(out / "compare.npz") as z:
        arrays = {key: z[key] for key in z.files}
    return data, arrays, spec


def test_compare_spec_and_option_reach_the_allocators(compared, rotor8):
    """The errors written for daisy (groups from --spec) and wls (γ from --option) are those of the library's
    allocators with those options on the same demands, to 1e-12 of the set's size."""
    data, arrays, spec = compared
    assert [row["label"] for row in data["allocators"]] == ["pinv-clip", "daisy", "wls-soft"]
    settings = data["settings"]
    assert settings["allocators"]["daisy"] == {"method": "daisy", "options": {"groups": GROUPS, "weights": None, "u_pref": None}}
    assert settings["allocators"]["wls-soft"]["options"]["gamma"] == 1e3
    assert settings["spec_file"]["file"] == str(spec) and len(settings["spec_file"]["sha256"]) == 64
    inside = arrays["inside"]
    for label, method, options in (("daisy", "daisy", DaisyOptions(groups=GROUPS)), ("wls-soft", "wls", WlsOptions(gamma=1e3)),
                                   ("pinv-clip", "pinv", {"saturation": "clip"})):
        res = allocate(rotor8, inside, method=method, options=options)
        err = np.linalg.norm(res.u @ rotor8.B.T - rotor8.origin - inside, axis=1)
        assert_allclose(arrays[f"error_inside/{label}"], err, rtol=0, atol=1e-12 * rotor8.size, err_msg=label)
    # γ = 1e3 leaves an O(1/γ) error on attainable demands 1e7 times the preset's (γ = 1e10): the option took effect
    preset = allocate(rotor8, inside, method="wls", options=WlsOptions(gamma=1e10))
    assert data["allocators"][2]["inside_error_max"] > 1e4 * np.max(preset.error)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--methods", "daisy"], r"allocator daisy: method 'daisy' needs options.groups"),
        (["--methods", "wls", "pinv-clip", "--option", "gamma=1"],
         r"--option gamma=\.\.\.: there are 2 allocators \(wls, pinv-clip\); name one as LABEL\.gamma=VALUE"),
        (["--methods", "wls", "--option", "nope.gamma=1"], r"no allocator labelled 'nope'; have: wls"),
        (["--methods", "wls", "--option", "gama=1"], r"allocator wls: unknown option\(s\) 'gama' for method 'wls'; allowed: Wu, Wv, ud, gamma"),
        (["--methods", "pinv-clip", "wls", "--option", "wls.gamma=-1"], r"allocator wls: gamma must be positive; got -1"),
        (["--methods", "daisy", "--option", "groups=[[0, 9]]"], r"allocator daisy: .*9"),
        (["--spec", "SPEC:[a]\nmethod = 3\n"], r"\[a\] method must be a string; got 3"),
        (["--spec", "SPEC:[a]\nmethod = \"nosuch\"\n"], r"allocator a: unknown allocator method 'nosuch'; expected one of: pinv"),
        (["--spec", "SPEC:x = 1\n"], r"'x' is a int; expected a table \[x\]"),
        (["--spec", "SPEC:[a\n"], r"is not valid TOML"),
        (["--methods", "wls", "--spec", "SPEC:[wls]\n"], r"label\(s\) wls appear twice"),
        (["--spec", "SPEC:[wls]\ngamma = 1e8\n", "--option", "gamma=1e3"], r"option 'gamma' of 'wls' is already set \(by --spec\)"),
    ],
)
def test_compare_refusals_name_the_allocator_and_the_option(extra, message, tmp_path, capsys):
    argv = ["compare", "--set", "rotor8", "--demands", "10", "--directions", "4", "--out", str(tmp_path / "o"), "--no-figures"]
    for item in extra:
        if item.startswith("SPEC:"):
            spec = tmp_path / "spec.toml"
            spec.write_text(item[5:])
            item = str(spec)
        argv.append(item)
    assert _run(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err
    assert not (tmp_path / "o" / "compare.json").exists()


@pytest.fixture()
def demands(tmp_path):
    path = tmp_path / "d.json"
    rows = [[0.1, 0.2, 0.3], [0.0, 0.0, 0.0], [0.4, -0.3, 0.05], [50.0, 0.0, 0.0]]
    path.write_text(json.dumps({"demands": rows}))
    return path, np.array(rows)


def test_allocate_default_is_direct_and_its_solvers_remain_names_of_it(demands, tmp_path):
    """No --method, --method direct, --method auto and --option solver=auto write the same numbers; a solver name
    and --option solver=NAME are the same run."""
    path, _ = demands
    outs = {}
    for name, argv in (("default", []), ("direct", ["--method", "direct"]), ("auto", ["--method", "auto"]),
                       ("opt", ["--method", "direct", "--option", "solver=auto"]), ("lp", ["--method", "lp:highs"]),
                       ("lp-opt", ["--option", "solver=lp:highs"])):
        out = tmp_path / f"{name}.json"
        assert main(["allocate", "--set", "rotor8", "--demands", str(path), "--out", str(out), *argv]) == 0
        outs[name] = {k: v for k, v in json.loads(out.read_text()).items() if k != "provenance"}
    assert outs["default"] == outs["direct"] == outs["auto"] == outs["opt"]
    assert outs["lp"] == outs["lp-opt"] and outs["lp"]["method"] == "lp:highs"
    assert "options" not in outs["default"]  # the default's output keeps its fields


@pytest.mark.parametrize(("method", "options"), [("wls", {"gamma": 1e8}), ("daisy", {"groups": GROUPS}),
                                                  ("pinv", {"saturation": "scale"}), ("cgi", {})])
def test_allocate_runs_any_allocator_with_its_options(method, options, demands, tmp_path, rotor8):
    """u is the library's with the same options; demand, achieved and error are recomputed here from u and B."""
    path, rows = demands
    out = tmp_path / "u.json"
    argv = ["allocate", "--set", "rotor8", "--demands", str(path), "--method", method, "--out", str(out)]
    argv += [f"--option={key}={json.dumps(value)}" for key, value in options.items()]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    ref = allocate(rotor8, rows, method=method, options=options)
    u = np.array(data["u"], dtype=float)
    assert_allclose(u, ref.u, rtol=0, atol=1e-12 * np.max(rotor8.u_max - rotor8.u_min))
    assert np.all(u >= rotor8.u_min) and np.all(u <= rotor8.u_max)
    produced = u @ rotor8.B.T
    assert_allclose(np.array(data["achieved"]), produced, rtol=0, atol=1e-12 * rotor8.size)
    assert_allclose(np.array(data["demand"]), rotor8.origin + rows, rtol=0, atol=0)
    assert_allclose(np.array(data["error"]), np.linalg.norm(produced - rotor8.origin - rows, axis=1), rtol=0,
                    atol=1e-12 * rotor8.size)
    assert data["status"] == ref.status.tolist() and data["status"][3] == "unmet"  # 50 g is far outside rotor8's AMS
    assert data["method"] == method and {k: data["options"][k] for k in options} == options
    assert data["tol"] == ref.tol


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--method", "daisy"], r"--method daisy: method 'daisy' needs options.groups"),
        (["--method", "wls", "--option", "gama=1"], r"--method wls: unknown option\(s\) 'gama' for method 'wls'"),
        (["--method", "wls", "--option", "gamma=0"], r"--method wls: gamma must be positive; got 0"),
        (["--method", "direct", "--option", "gamma=1"], r"method 'direct' has no option 'gamma'; allowed: solver"),
        (["--option", "solver=simplex"], r"--option solver=simplex: method 'direct' takes a solver from auto, hrep"),
        (["--method", "geometric", "--option", "solver=auto"], r"--method geometric is direct allocation by that solver"),
    ],
)
def test_allocate_refusals_name_the_method_and_the_option(extra, message, demands, tmp_path, capsys):
    path, _ = demands
    assert _run(["allocate", "--set", "rotor8", "--demands", str(path), "--out", str(tmp_path / "u.json"), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err


def test_simulate_runs_the_new_allocators_with_their_options(tmp_path, rotor8):
    """``alloc simulate --method dynamic --option W2=...`` is the library's simulate with those options, frame by frame."""
    from alloc.allocation import simulate

    out = tmp_path / "o"
    w2 = [10.0] * rotor8.m
    argv = ["simulate", "--set", "rotor8", "--method", "dynamic", "--option", f"W2={json.dumps(w2)}", "--sequence",
            "doublet", "--channel", "p_dot", "--amplitude", "20", "--duration", "0.6", "--range-per-s", "4",
            "--out", str(out), "--no-figures", "--quiet"]
    assert main(argv) == 0
    data = json.loads((out / "simulate.json").read_text())
    demands = np.array(data["demands"])
    ref = simulate(rotor8, demands, method="dynamic", options={"W2": w2}, rate_limits=4 * (rotor8.u_max - rotor8.u_min),
                   dt=0.01)
    assert_allclose(np.array(data["u"]), ref.u, rtol=0, atol=1e-12)
    assert data["settings"]["options"] == {"W2": w2} and data["status"] == ref.status.tolist()
