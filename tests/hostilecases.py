"""The shared cases of the hostile-input tests: a valid two-mass configuration with small
budgets to break, and the checks that ``check`` and ``optimise`` refuse it in one paragraph
with nothing written."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import yaml
from configcases import MODEL, two_mass_config
from support import invoke

QUICK = {
    "seed": 1,
    "cost": {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}},
    "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 20, "max_time_s": 5},
    "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 20, "max_time_s": 5},
}


def base_config() -> dict:
    """A valid two-mass configuration (model.npz next to it), small budgets."""
    return {**two_mass_config(["L1", "L2"]), "optimisation": copy.deepcopy(QUICK)}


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
