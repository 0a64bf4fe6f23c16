"""The shared cases of the configuration's error paths: a valid two-mass configuration to
break, and the check that ``lmopt check`` refuses it in one paragraph naming file and key."""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml
from support import ROOT, cli_runner

from lmopt.cli.main import main

CONFIG = ROOT / "configs" / "two_mass.yaml"
MODEL = ROOT / "configs" / "two_mass" / "model.npz"

# network elements for network files written by the cases
K = {"type": "spring", "value": 1.0e5}
C = {"type": "damper", "value": 1.0e4}
B = {"type": "inerter", "value": 1.0e2}


def run(*args: str):
    return cli_runner().invoke(main, [str(a) for a in args])


def base_config(tmp_path: Path) -> dict:
    """A valid two-mass configuration in ``tmp_path`` (model copied next to it)."""
    shutil.copy(MODEL, tmp_path / "model.npz")
    return two_mass_config(["L1", "L3"])


def two_mass_config(networks: list[str]) -> dict:
    """A valid two-mass configuration of ``networks`` reading ``model.npz`` beside it."""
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
        "networks": list(networks),
        "outputs": [
            {"name": "x1", "kind": "displacement", "dofs": {"mass1": 1.0}},
            {"name": "force", "kind": "device_force", "device": 1},
        ],
        "baseline": {"network": "L1"},
    }


def write_config(tmp_path: Path, cfg: dict, name: str = "cfg.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    return path


def write_csv(path: Path, rows) -> Path:
    path.write_text("\n".join(",".join(str(v) for v in row) for row in rows) + "\n")
    return path


def write_network(tmp_path: Path, name: str, body: dict) -> Path:
    folder = tmp_path / "networks"
    folder.mkdir(exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, **body}, sort_keys=False), encoding="utf-8")
    return path


def check(tmp_path: Path, cfg: dict):
    return run("check", write_config(tmp_path, cfg))


def assert_input_error(result, file: str | Path, key: str | None, *phrases: str) -> str:
    """Exit 2 with one paragraph on stderr naming ``file``, ``key`` and each phrase."""
    stderr = result.stderr
    everything = result.output + stderr
    assert "Traceback" not in everything
    assert result.exit_code == 2, (result.exit_code, everything, result.exception)
    assert result.stdout == ""
    assert stderr.startswith("lmopt: error: "), stderr
    assert stderr.endswith("\n") and "\n" not in stderr[:-1], repr(stderr)
    assert "\r" not in stderr
    assert Path(file).name in stderr, (file, stderr)
    if key is not None:
        assert key in stderr, (key, stderr)
    for phrase in phrases:
        assert phrase.lower() in stderr.lower(), (phrase, stderr)
    return stderr
