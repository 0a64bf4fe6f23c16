"""Hostile configurations (:mod:`lmopt.config`, :mod:`lmopt.config.limits`) through the command
line: names that would leave the output folder or are no HDF5 names, hostile YAML, numbers
beyond the limits.

Every case runs ``lmopt check`` and ``lmopt optimise`` and asserts: exit status 2, one
paragraph on stderr naming the key, no traceback, and no file created or changed outside
the output folder (the input files included).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hostilecases import base_config, check_and_optimise, set_path, with_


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
