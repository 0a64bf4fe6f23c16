"""Re-running is safe (issue 23.5): an unchanged run is up to date, a changed one is refused;
and ``compare`` leads with the recommendation (issue 23.1)."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from support import invoke

from lmopt.io.results import read_results

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow  # whole (quick) optimisations


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("rerun")
    shutil.copytree(ROOT / "configs" / "two_mass", folder / "two_mass")
    text = (ROOT / "configs" / "two_mass.yaml").read_text()
    text = text.replace("networks: [L1, L2, L3, L4, L5, L6]", "networks: [L1, L2, L3]")
    config = folder / "two_mass.yaml"
    config.write_text(text)
    out = folder / "results"
    r = invoke("optimise", config, "-o", out, "-j", "1", "--quick")
    assert r.exit_code == 0, r.stderr
    return config, out / "two_mass.h5"


def test_an_unchanged_run_is_up_to_date_and_touches_nothing(run):
    config, path = run
    before = (path.read_bytes(), os.stat(path).st_mtime_ns)
    r = invoke("optimise", config, "-o", path.parent, "-j", "1", "--quick", "--json")
    assert r.exit_code == 0, r.stderr
    (payload,) = json.loads(r.stdout)["runs"]
    assert payload["up_to_date"] is True
    assert list(payload)[:3] == ["config", "results_file", "recommendation"]
    assert payload["recommendation"]["text"].startswith("recommended: ")
    assert sorted(payload["skipped"]) == ["L1", "L2", "L3"]
    stored = read_results(path)
    assert [n["cost"] for n in payload["networks"]] == [
        stored.networks[n].best_cost for n in ("L1", "L2", "L3")
    ]
    assert (path.read_bytes(), os.stat(path).st_mtime_ns) == before
    r = invoke("optimise", config, "-o", path.parent, "-j", "1", "--quick")
    assert r.exit_code == 0 and "up to date" in r.stdout
    assert r.stdout.splitlines()[1] == invoke("compare", path).stdout.splitlines()[0]


@pytest.mark.parametrize("change", ["text", "model", "options"])
def test_a_changed_run_still_needs_overwrite(run, tmp_path, change):
    config, path = run
    folder = tmp_path / "copy"
    shutil.copytree(config.parent, folder)
    cfg, out = folder / config.name, folder / "results"
    args = ["optimise", cfg, "-o", out, "-j", "1", "--quick"]
    if change == "text":
        cfg.write_text(cfg.read_text() + "\n# a comment changes the text\n")
    elif change == "model":
        model = folder / "two_mass" / "model.npz"
        model.write_bytes(model.read_bytes() + b"\0")  # same arrays, another file
    else:
        args.remove("--quick")
    before = (out / path.name).read_bytes()
    r = invoke(*args)
    assert r.exit_code == 2
    assert "not up to date" in r.stderr and "--overwrite" in r.stderr
    assert (out / path.name).read_bytes() == before


def test_compare_leads_with_the_recommendation(run):
    _, path = run
    r = invoke("compare", path)
    assert r.exit_code == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("recommended: ")
    records = json.loads(invoke("compare", path, "--format", "json").stdout)
    assert list(records) == ["recommendations", "networks"]
    (rec,) = records["recommendations"]
    best = min(
        [n["cost"] for n in records["networks"] if n["rank"] is not None]
        + [n["reduced"]["cost"] for n in records["networks"] if "reduced" in n]
    )
    # the recommended design is within the tie tolerance of the best candidate
    assert rec["cost"] <= best * (1 + 1e-3)
    assert lines[0] == rec["text"].splitlines()[0]
    base = records["networks"][0]["baseline_cost"]
    assert rec["improvement_pct"] == pytest.approx(100 * (base - rec["cost"]) / base, rel=1e-12)
    md = invoke("compare", path, "--format", "markdown").stdout
    assert md.startswith("**recommended: ")
    csv = invoke("compare", path, "--format", "csv")
    assert csv.stdout.startswith("file,") and "recommended: " in csv.stderr
