"""The public Python API: the README example, evaluate() against a hand-built model, logging."""

from __future__ import annotations

import logging
import re
import shutil

import numpy as np
import pytest
import scipy.linalg
import twomass
from support import ROOT, invoke

import lmopt
from lmopt.optimisation.progress import ProgressEvent


def _readme_example() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_readme_python_example_runs(tmp_path, monkeypatch, capsys):
    shutil.copytree(ROOT / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    exec(compile(_readme_example(), "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[0] in {f"L{i}" for i in range(1, 7)}
    assert (tmp_path / "results" / "two_mass.h5").is_file()
    # the printed Y(s) is the hand-derived k/s + c b s / (c + b s) with k, c, b = 2e5, 3e4, 500:
    # (c s^2 + k s + k c / b) / (s^2 + (c / b) s)
    assert out[-1] == "(3e+04 s^2 + 2e+05 s + 1.2e+07) / (s^2 + 60 s)"
    # and a second time in the same folder: the results file is up to date, the same answer
    stored = (tmp_path / "results" / "two_mass.h5").read_bytes()
    exec(compile(_readme_example(), "README.md", "exec"), {})
    assert capsys.readouterr().out.splitlines() == out
    assert (tmp_path / "results" / "two_mass.h5").read_bytes() == stored


def _two_mass_l1_h2(cs: float) -> float:
    """RMS displacement of mass 1 under unit white-noise forces, L1 = k_y || c_s, by hand."""
    M, C, K, V = twomass.M0, twomass.C0, twomass.K0, twomass.V1
    Lm = V @ V.T
    C1, K1 = C + cs * Lm, K + twomass.ky * Lm
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K1, -Mi @ C1]])
    Bq = np.vstack([np.zeros((2, 2)), Mi])
    Cq = np.array([[1.0, 0.0, 0.0, 0.0]])
    P = scipy.linalg.solve_continuous_lyapunov(A, -Bq @ Bq.T)
    return float(np.sqrt((Cq @ P @ Cq.T)[0, 0])), np.linalg.eigvals(A)


def test_evaluate_equals_a_hand_built_lyapunov_solve():
    cfg = lmopt.load_config(ROOT / "configs" / "two_mass.yaml")
    d = lmopt.evaluate(cfg, "L1", {"c_s": 3.0e4})
    ref, poles = _two_mass_l1_h2(3.0e4)
    assert d.feasible and d.cost_unit == "m"
    assert d.cost == pytest.approx(ref, rel=1e-10)
    assert d.values == {"k_y": twomass.ky, "c_s": 3.0e4}  # k_y fixed by the config
    assert list(d.terms.values()) == [pytest.approx(ref, rel=1e-10)]
    lead = poles[np.argmax(poles.real)]
    assert d.least_damped_pole.real == pytest.approx(lead.real, rel=1e-9)
    assert abs(d.least_damped_pole.imag) == pytest.approx(abs(lead.imag), rel=1e-9)
    assert d.stability_margin == pytest.approx(-lead.real, rel=1e-9)


def test_evaluate_rejects_unknown_elements_and_networks():
    cfg = lmopt.load_config(ROOT / "configs" / "two_mass.yaml")
    with pytest.raises(lmopt.InputError, match=r"no element 'c_x'.*nearest: c_s"):
        lmopt.evaluate(cfg, "L1", {"c_x": 1.0})
    with pytest.raises(lmopt.InputError, match="no network 'L9'"):
        lmopt.evaluate(cfg, "L9")
    with pytest.raises(lmopt.InputError, match="finite and positive"):
        lmopt.evaluate(cfg, "L1", [2.55e5, -1.0])


def test_evaluate_of_an_infeasible_design_reports_the_true_cost_and_what_it_breaks():
    import yaml

    path = ROOT / "configs" / "two_mass.yaml"
    data = yaml.safe_load(path.read_text())
    # a limit on the RMS of x1 that c_s = 3e4 Ns/m breaks
    ref, _ = _two_mass_l1_h2(3.0e4)
    data["optimisation"]["constraints"] = [
        {"type": "h2", "outputs": ["x1"], "inputs": {"Fs1": 1.0, "Fs2": 1.0}, "max": 0.9 * ref}
    ]
    cfg = lmopt.Config.from_dict(data, base_dir=path.parent, name="two_mass")
    d = lmopt.evaluate(cfg, "L1", {"c_s": 3.0e4})
    assert not d.feasible
    assert d.cost == pytest.approx(ref, rel=1e-10)  # the true cost, not the penalty
    assert list(d.terms.values()) == [pytest.approx(ref, rel=1e-10)]
    (broken,) = d.violated
    assert broken.startswith("two_mass: h2(x1) = ") or "h2(x1) = " in broken
    assert f"above its limit {0.9 * ref:.4g}" in broken
    # a feasible design breaks nothing
    assert lmopt.evaluate(lmopt.load_config(path), "L1", {"c_s": 3.0e4}).violated == []


def test_config_from_dict_behaves_as_the_file(tmp_path):
    import yaml

    path = ROOT / "configs" / "two_mass.yaml"
    data = yaml.safe_load(path.read_text())
    cfg = lmopt.Config.from_dict(data, base_dir=path.parent, name="two_mass")
    a = lmopt.evaluate(cfg, "L4")
    b = lmopt.evaluate(lmopt.load_config(path), "L4")
    assert a.cost == b.cost and a.values == b.values
    with pytest.raises(lmopt.InputError, match=r"unknown key 'netwroks'.*did you mean 'networks'"):
        lmopt.Config.from_dict({**data, "netwroks": data["networks"]}, base_dir=path.parent)


def test_network_from_expression_matches_the_hand_formula():
    net = lmopt.Network.from_expression("k || (c -- b)")
    assert [e.kind for e in net.elements] == ["spring", "damper", "inerter"]
    s = 1j * np.logspace(-1, 3, 9)
    k, c, b = 2.0e5, 3.0e4, 500.0
    hand = k / s + c * b * s / (c + b * s)
    got = net.rational({"k": k, "c": c, "b": b})(s)
    np.testing.assert_allclose(got, hand, rtol=1e-12)
    with pytest.raises(lmopt.InputError, match="give its type"):
        lmopt.Network.from_expression("x || k")
    with pytest.raises(lmopt.InputError, match="not in the expression"):
        lmopt.Network.from_expression("k || c", {"b": "inerter"})


@pytest.mark.slow
def test_optimise_logs_progress_and_never_prints(tmp_path, capsys, caplog):
    cfg = lmopt.load_config(ROOT / "configs" / "two_mass.yaml")
    with caplog.at_level(logging.INFO, logger="lmopt"):
        res = lmopt.optimise(cfg, tmp_path, quick=True)
    assert capsys.readouterr() == ("", "")
    assert res.ok and res.results_file == tmp_path / "two_mass.h5"
    assert [r["network"] for r in res.ranking()] != []
    assert res.ranking() == lmopt.rank_records([lmopt.read_results(res.results_file)])
    events = [r.progress for r in caplog.records if hasattr(r, "progress")]
    assert {e.network for e in events} == {f"L{i}" for i in range(1, 7)}
    # each stage's final record counts what the results file stores for that stage, and
    # its best is the stage's or, when lower, the incumbent: the best feasible point the
    # history held before the stage (a warm start, the global stage's best)
    stored = res.read().networks
    for e in (e for e in events if e.final):
        assert isinstance(e, ProgressEvent) and 0 < e.n_evaluations <= e.budget
        kind = e.stage.split()[0]
        net = stored[e.network]
        (st,) = [s for s in net.stages if s.name == kind]
        assert st.n_evaluations == e.n_evaluations
        before = sum(s.n_evaluations for s in net.stages[: net.stages.index(st)])
        prior = net.history_cost[:before][net.history_feasible[:before]]
        incumbent = float(prior.min()) if prior.size else np.inf
        assert e.best_cost == pytest.approx(min(st.best_cost, incumbent))
    # no stage of a warm-started network logs "none feasible" once a feasible point exists
    for e in events:
        if e.network != "L1":
            assert e.best_cost < 1e11, e.text()


@pytest.mark.slow
def test_cli_prints_plain_progress_lines_and_quiet_silences_them(tmp_path):
    cfg = ROOT / "configs" / "two_mass.yaml"
    r = invoke("optimise", cfg, "-o", tmp_path / "a", "--quick", "-j", "1")
    assert r.exit_code == 0, r.stderr
    lines = r.stderr.splitlines()
    assert any(
        re.match(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d lmopt: two_mass L1: global", x) for x in lines
    )
    assert any("evaluations, best" in x for x in lines)
    r = invoke("-q", "optimise", cfg, "-o", tmp_path / "b", "--quick", "-j", "1")
    # -q leaves only warnings: the flags at the optimum (issue 11), at the end of the run
    assert r.exit_code == 0
    assert all(" lmopt: warning: two_mass L" in x for x in r.stderr.splitlines())


def _one_network_config(name: str, network: str) -> lmopt.Config:
    import yaml

    path = ROOT / "configs" / "two_mass.yaml"
    data = yaml.safe_load(path.read_text())
    data.update(name=name, networks=[network])
    return lmopt.Config.from_dict(data, base_dir=path.parent, name=name)


def test_optimise_takes_a_list_of_configs_as_the_command_does(tmp_path):
    a, b = _one_network_config("first", "L1"), _one_network_config("second", "L2")
    out = lmopt.optimise([a, b], tmp_path, quick=True)
    assert [r.config_name for r in out] == ["first", "second"]
    assert [r.results_file for r in out] == [tmp_path / "first.h5", tmp_path / "second.h5"]
    # each file holds what a run of that configuration alone writes
    alone = lmopt.optimise(b, tmp_path / "alone", quick=True)
    got, ref = out[1].read().networks["L2"], alone.read().networks["L2"]
    assert got.best_cost == ref.best_cost and np.array_equal(got.best_values, ref.best_values)
    assert [n["network"] for n in out[0].networks] == ["L1"]


def test_optimise_refuses_jobs_with_an_executor_or_dask(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    cfg = _one_network_config("two_mass", "L1")
    with ThreadPoolExecutor(1) as pool, pytest.raises(lmopt.InputError, match="own workers"):
        lmopt.optimise(cfg, tmp_path, jobs=2, executor=pool)
    for kw in ({"dask_local": 2}, {"scheduler": "tcp://127.0.0.1:1"}):
        with pytest.raises(lmopt.InputError, match="--jobs sets local worker processes"):
            lmopt.optimise(cfg, tmp_path, jobs=2, **kw)
    with pytest.raises(lmopt.InputError, match="exclude each other"):
        lmopt.optimise(cfg, tmp_path, dask_local=2, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(lmopt.InputError, match="1 to 1024 worker processes, got 0"):
        lmopt.optimise(cfg, tmp_path, jobs=0)
    assert not any(tmp_path.iterdir())  # nothing written


def test_check_returns_what_the_command_prints():
    import json

    from lmopt.formatting import json_safe

    path = ROOT / "configs" / "two_mass.yaml"
    r = invoke("check", path, "--json")
    assert r.exit_code == 0, r.stderr
    summary = lmopt.check(path)
    assert json.loads(r.stdout) == json.loads(json.dumps(json_safe(summary)))
    assert summary["n_dofs"] == 2 and summary["r_devices"] == 1
