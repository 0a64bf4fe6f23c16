"""The commands share their common options, and take their choices from the library."""

from __future__ import annotations

import ast

import click
from support import ROOT

from lmopt.cli.main import main
from lmopt.dynamics.location import DECOMPOSITIONS
from lmopt.examples.writers import EXAMPLES
from lmopt.io.export import FORMATS as EXPORT_FORMATS
from lmopt.model.locate import LOCATE_MATRIX
from lmopt.optimisation.ranking_format import FORMATS as RANKING_FORMATS

SHARED = ("--json", "--quick", "--overwrite", "--output", "--output-dir")


def _option_names_declared(path) -> set[str]:
    """The option names passed to ``click.option(...)`` in one module."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "option"
        ):
            names |= {a.value for a in node.args if isinstance(a, ast.Constant)}
    return names


def test_shared_options_are_declared_only_in_options_py():
    where = {
        p.name: _option_names_declared(p) & set(SHARED)
        for p in sorted((ROOT / "lmopt" / "cli").glob("*.py"))
    }
    assert where.pop("options.py") == set(SHARED)
    assert not any(where.values()), where


def test_each_shared_option_has_one_help_text_across_the_commands():
    helps: dict[str, set[str]] = {}
    users: dict[str, list[str]] = {}
    for name, cmd in main.commands.items():
        for p in cmd.params:
            if isinstance(p, click.Option) and set(p.opts) & set(SHARED):
                key = max(p.opts, key=len)
                helps.setdefault(key, set()).add(p.help or "")
                users.setdefault(key, []).append(name)
    assert set(helps) == set(SHARED)
    assert all(len(h) == 1 for h in helps.values()), helps
    assert len(users["--json"]) >= 3 and len(users["--output"]) >= 3


def _choices(command: str, param: str) -> list[str]:
    (p,) = [p for p in main.commands[command].params if p.name == param]
    return list(p.type.choices)


def test_choice_lists_are_the_library_constants():
    assert _choices("export", "fmt") == list(EXPORT_FORMATS)
    assert _choices("example", "name") == list(EXAMPLES) == ["vehicle", "two_mass"]
    assert _choices("compare", "fmt") == list(RANKING_FORMATS)
    assert _choices("locate", "element") == list(LOCATE_MATRIX)
    assert _choices("locate", "decomposition") == list(DECOMPOSITIONS)


def test_one_function_is_named_check_output_folder():
    found = [
        str(p.relative_to(ROOT))
        for p in sorted((ROOT / "lmopt").rglob("*.py"))
        for node in ast.walk(ast.parse(p.read_text()))
        if isinstance(node, ast.FunctionDef) and node.name == "check_output_folder"
    ]
    assert found == ["lmopt/io/output_folder.py"]


def test_output_dir_that_is_a_file_is_refused_by_optimise_and_ceiling(tmp_path):
    from support import invoke

    cfg = ROOT / "configs" / "two_mass.yaml"
    target = tmp_path / "results"
    target.write_text("precious")
    for command, holds in (("optimise", "results files"), ("ceiling", "results file")):
        r = invoke(command, cfg, "-o", target, "--quick")
        assert r.exit_code == 2, r.output
        assert f"is not a folder; expected the folder for the {holds}" in r.stderr
        assert "--output-dir" in r.stderr and "Traceback" not in r.output
    assert target.read_text() == "precious"


def test_track_choices_are_the_library_constants():
    from lmopt.io.tables import SPECTRA
    from lmopt.railway.track import ERRI_A

    assert _choices("track", "spectrum") == list(SPECTRA)
    assert _choices("track", "level") == list(ERRI_A) == ["low", "high"]
    (cls,) = [p for p in main.commands["track"].params if p.name == "track_class"]
    assert (cls.type.min, cls.type.max) == (1, 6)
