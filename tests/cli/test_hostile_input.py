"""Hostile and broken input through the command line (issue 10), one table per class.

Every case runs ``lmopt check`` and/or ``lmopt optimise`` and asserts: exit status 2 (or
the status stated), one paragraph on stderr naming the key (or file), no traceback, and no
file created or changed outside the output folder (the input files included).
"""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import ROOT, invoke

MODEL = ROOT / "configs" / "two_mass" / "model.npz"
QUICK = {
    "seed": 1,
    "cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
    "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 20, "max_time_s": 5},
    "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 20, "max_time_s": 5},
}


def base_config() -> dict:
    """A valid two-mass configuration (model.npz next to it), small budgets."""
    return {
        "name": "test",
        "model": {
            "file": "model.npz",
            "M": "M0",
            "C": "C0",
            "K": "K0",
            "B": "B",
            "dof_names": "dof_names",
            "input_names": "input_names",
        },
        "location": {"V": "V"},
        "networks": ["L1", "L2"],
        "outputs": [
            {"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}},
            {"name": "force", "kind": "device_force", "device": 1},
        ],
        "baseline": {"network": "L1"},
        "optimisation": copy.deepcopy(QUICK),
    }


def snapshot(folder: Path, skip: Path) -> dict[str, tuple[int, int]]:
    """Every file below ``folder`` (except below ``skip``): size and mtime."""
    out = {}
    for p in folder.rglob("*"):
        if p.is_file() and skip not in p.parents:
            st = p.stat()
            out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


def setup_case(tmp_path: Path, cfg: dict | str, name: str = "cfg.yaml") -> Path:
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    if not (work / "model.npz").exists():
        shutil.copy(MODEL, work / "model.npz")
    path = work / name
    path.write_text(cfg if isinstance(cfg, str) else yaml.safe_dump(cfg, sort_keys=False))
    return path


def assert_refused(result, *phrases: str, code: int = 2) -> None:
    everything = result.output + result.stderr
    assert "Traceback" not in everything, everything
    assert result.exception is None or isinstance(result.exception, SystemExit), repr(
        result.exception
    )
    assert result.exit_code == code, (result.exit_code, everything)
    err = result.stderr
    assert err.startswith("lmopt: error: "), err
    assert err.endswith("\n") and "\n" not in err[:-1], repr(err)
    assert len(err) < 2100
    for phrase in phrases:
        assert phrase in err, (phrase, err)


def check_and_optimise(tmp_path: Path, cfg: dict | str, *phrases: str) -> None:
    """Both ``check`` and ``optimise`` refuse, nothing written anywhere."""
    path = setup_case(tmp_path, cfg)
    out = tmp_path / "work" / "out"
    before = snapshot(tmp_path, out)
    assert_refused(invoke("check", path), *phrases)
    assert_refused(invoke("optimise", path, "-o", out, "-j", "1", "--quick"), *phrases)
    assert snapshot(tmp_path, out) == before
    assert not out.exists() or not any(out.iterdir())


def with_(change) -> dict:
    cfg = base_config()
    change(cfg)
    return cfg


def set_path(cfg: dict, keys: list, value) -> None:
    d = cfg
    for k in keys[:-1]:
        d = d[k]
    d[keys[-1]] = value


# ---------------------------------------------------------------------------- class 1a
@pytest.mark.parametrize(
    "name",
    [
        "../escaped",
        "/tmp/lmopt_escaped_abs",
        "sub/dir",
        "..",
        ".",
        ".hidden",
        "-x",
        "a\\b",
        " padded",
        "tab\there",
        "x" * 101,
        "",
    ],
)
def test_results_name_must_be_a_plain_file_name(tmp_path: Path, name: str) -> None:
    cfg = with_(lambda c: c.update(name=name))
    check_and_optimise(tmp_path, cfg, "name")
    assert not (tmp_path / "escaped.h5").exists()
    assert not Path("/tmp/lmopt_escaped_abs.h5").exists()


# ---------------------------------------------------------------------------- class 2
INLINE = {
    "expression": "k || c",
    "elements": {"k": {"type": "spring", "value": 1e5}, "c": {"type": "damper", "value": 1e4}},
}


@pytest.mark.parametrize(
    "change, key",
    [
        (lambda c: c.update(networks=["L1", {**INLINE, "name": "L1/evil"}]), "networks[1]"),
        (lambda c: c.update(networks=["L1", {**INLINE, "name": ".."}]), "networks[1]"),
        (lambda c: c.update(networks=["L1", {**INLINE, "name": "."}]), "networks[1]"),
        (lambda c: c.update(networks=["L1", {**INLINE, "name": "n\x07"}]), "networks[1]"),
        (lambda c: c.update(networks=["L1", {**INLINE, "name": "y" * 200}]), "networks[1]"),
        (lambda c: set_path(c, ["outputs", 0, "name"], "x1/evil"), "outputs[0].name"),
        (lambda c: set_path(c, ["outputs", 1, "name"], ".."), "outputs[1].name"),
        (
            lambda c: c.update(
                operating_points=[{"name": "a/b"}, {"name": "fine"}],
            ),
            "operating_points[0].name",
        ),
        (lambda c: set_path(c, ["location", "device_names"], ["dev/1"]), "device_names[0]"),
    ],
)
def test_names_must_be_hdf5_names(tmp_path: Path, change, key: str) -> None:
    check_and_optimise(tmp_path, with_(change), key, "name")


# ---------------------------------------------------------------------------- class 3
BOMB = "".join(
    f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9) if i else ', '.join(['x'] * 9)}]\n"
    for i in range(9)
)


def _yaml(cfg: dict) -> str:
    return yaml.safe_dump(cfg, sort_keys=False)


@pytest.mark.parametrize(
    "text, phrases",
    [
        (_yaml(base_config()) + BOMB.replace("l0:", "extra0:", 1), ("alias",)),
        (BOMB + _yaml(base_config()), ("alias",)),
        ("a: &a [1, *a]\n" + _yaml(base_config()), ("recursive alias",)),
        (
            _yaml(base_config()) + "optimisation:\n  cost: {type: h2}\n",
            ("'optimisation'", "given twice", "lines"),
        ),
        (
            _yaml(base_config()).replace("  M: M0\n", "  M: M0\n  M: K0\n"),
            ("model.M", "'M'", "given twice"),
        ),
        (
            _yaml(base_config()).replace("name: test\n", "name: test\nname: other\n"),
            ("'name'", "lines 1 and 2"),
        ),
    ],
)
def test_hostile_yaml_refused(tmp_path: Path, text: str, phrases) -> None:
    check_and_optimise(tmp_path, text, *phrases)


def test_duplicate_key_in_a_network_file(tmp_path: Path) -> None:
    work = tmp_path / "work"
    work.mkdir()
    (work / "net.yaml").write_text(
        "name: N\nexpression: 'k || c'\nelements:\n  k: {type: spring, value: 1e5}\n"
        "  k: {type: spring, value: 2e5}\n  c: {type: damper, value: 1e4}\n"
    )
    check_and_optimise(
        tmp_path, with_(lambda c: c.update(networks=["net.yaml"])), "net.yaml", "elements.k"
    )


def test_shown_is_bounded() -> None:
    from lmopt.errors import shown

    big: list = ["x"] * 10
    for _ in range(8):
        big = [big] * 10  # 10**9 leaves, shared: a full repr would exhaust memory
    assert len(shown(big)) <= 60
    assert shown("abc") == "'abc'"


# ---------------------------------------------------------------------------- class 4
def _psd_cost(n):
    return {
        "type": "psd_rms",
        "outputs": ["x1"],
        "inputs": {"Fs1": 1.0},
        "n_frequencies": n,
    }


def _time_cost(**kw):
    return {"type": "time", "outputs": ["x1"], "inputs": {"Fs1": 1.0}, **kw}


@pytest.mark.parametrize(
    "change, key",
    [
        (lambda c: set_path(c, ["optimisation", "cost"], _psd_cost(10**11)), "n_frequencies"),
        (lambda c: set_path(c, ["optimisation", "cost"], _psd_cost(200_001)), "n_frequencies"),
        (
            lambda c: set_path(c, ["optimisation", "cost"], _time_cost(duration_s=1e308)),
            "duration_s",
        ),
        (
            lambda c: set_path(c, ["optimisation", "cost"], _time_cost(duration_s=1e4, dt_s=1e-4)),
            "duration_s",
        ),
        (
            lambda c: set_path(c, ["optimisation", "global", "max_evaluations"], 10**30),
            "max_evaluations",
        ),
        (
            lambda c: set_path(c, ["optimisation", "local", "max_evaluations"], 2**31),
            "max_evaluations",
        ),
        (lambda c: set_path(c, ["optimisation", "global", "max_time_s"], 1e300), "max_time_s"),
        (lambda c: set_path(c, ["optimisation", "seed"], 2**64), "optimisation.seed"),
        (lambda c: set_path(c, ["optimisation", "bounds"], {"c_s": [1.0, 1e308]}), "bounds.c_s"),
        (lambda c: set_path(c, ["optimisation", "bounds"], {"c_s": [1.0, 1e15]}), "bounds.c_s"),
        (lambda c: set_path(c, ["optimisation", "fixed"], {"k_y": 1e300}), "fixed.k_y"),
        (
            lambda c: c.update(baseline={"network": "L1", "values": {"k_y": 1e308}}),
            "baseline.values.k_y",
        ),
        (lambda c: set_path(c, ["optimisation", "cost", "inputs"], {"Fs1": 1e308}), "inputs.Fs1"),
        (lambda c: c.update(networks=["L1"] * 1001), "networks"),
        (
            lambda c: c.update(
                networks=[
                    {
                        **INLINE,
                        "name": "big",
                        "elements": {
                            "k": {"type": "spring", "value": 1e5, "bounds": [1.0, 1e300]},
                            "c": {"type": "damper", "value": 1e4},
                        },
                    }
                ]
            ),
            "networks[0]",
        ),
    ],
)
def test_limits(tmp_path: Path, change, key: str) -> None:
    check_and_optimise(tmp_path, with_(change), key, "limit")


@pytest.mark.parametrize("entry", [1e308, -1e300, 1e16])
@pytest.mark.parametrize("role", ["M0", "K0", "C0"])
def test_model_entry_overflow_is_named_not_unstable(
    tmp_path: Path, role: str, entry: float
) -> None:
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    arr = data[role].copy()
    arr[0, 1] = arr[1, 0] = entry
    data[role] = arr
    np.savez(path.parent / "model.npz", **data)
    result = invoke("check", path)
    assert_refused(result, "model.npz", f"model.{role[0]}", "1e+15")
    assert "unstable" not in result.stderr and "margin" not in result.stderr


def test_pole_at_zero_is_not_stable_unless_declared() -> None:
    from lmopt.config import StabilityConfig
    from lmopt.optimisation.check import is_stable

    poles = np.array([0.0, -1.0 + 5j, -1.0 - 5j])
    assert not is_stable(poles, StabilityConfig())
    assert is_stable(poles, StabilityConfig(rigid_body_poles=1))
    # a declared rigid-body pole that a device moved away from 0 is still tested
    moved = np.array([0.3, -1.0 + 5j, -1.0 - 5j])
    assert not is_stable(moved, StabilityConfig(rigid_body_poles=1))
    # a double pole at 0 (free undamped body) needs 2
    double = np.array([0.0, 0.0, -2.0])
    assert not is_stable(double, StabilityConfig(rigid_body_poles=1))
    assert is_stable(double, StabilityConfig(rigid_body_poles=2))


def test_free_body_needs_rigid_body_poles(tmp_path: Path) -> None:
    """Mass 2 free (k3 removed, device alone on it): poles at 0 fail unless declared."""
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    M, K, C = data["M0"], data["K0"].copy(), data["C0"].copy()
    # one rigid body: both masses unrestrained (no spring to ground), device between them
    K[:] = 0.0
    C[:] = 0.0
    data["K0"], data["C0"] = K, C
    np.savez(path.parent / "model.npz", **data)
    # the whole system translates freely: a double pole at 0 (M q'' = 0 for the sum)
    w = np.linalg.eigvals(np.linalg.solve(M, K))
    assert np.allclose(w, 0.0)
    result = invoke("check", path)
    assert "stable: NO" in result.output
    out = tmp_path / "work" / "out"
    assert_refused(invoke("optimise", path, "-o", out, "-j", "1"), "baseline", "unstable")
    cfg["stability"] = {"rigid_body_poles": 2}
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    result = invoke("check", path)
    assert result.exit_code == 0, result.output + result.stderr
    assert "stable: yes" in result.output


# ---------------------------------------------------------------------------- class 5
@pytest.mark.parametrize(
    "matrix, phrases",
    [
        ([[1250.0, 10.0], [0.0, 3000.0]], ("model.M", "not symmetric", "M[1,2]")),
        ([[1250.0, 0.0], [0.0, -3000.0]], ("model.M", "not positive definite", "-3000")),
        ([[1.0, 2.0], [2.0, 1.0]], ("model.M", "not positive definite", "-1")),
        ([[1250.0, 0.0], [0.0, 0.0]], ("model.M", "singular")),
    ],
)
def test_mass_matrix_must_be_spd(tmp_path: Path, matrix, phrases) -> None:
    cfg = base_config()
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    data["M0"] = np.array(matrix)
    np.savez(path.parent / "model.npz", **data)
    check_and_optimise(tmp_path, cfg, *phrases)


def test_general_mass_matrix_is_an_option(tmp_path: Path) -> None:
    cfg = base_config()
    cfg["model"]["mass_matrix"] = "general"
    path = setup_case(tmp_path, cfg)
    data = dict(np.load(path.parent / "model.npz"))
    data["M0"] = np.array([[1250.0, 10.0], [0.0, 3000.0]])
    np.savez(path.parent / "model.npz", **data)
    result = invoke("check", path)
    assert result.exit_code == 0, result.output + result.stderr
    cfg["model"]["mass_matrix"] = "lumped"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    assert_refused(invoke("check", path), "model.mass_matrix", "general")
