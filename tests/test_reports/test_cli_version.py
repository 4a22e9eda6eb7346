"""`denoc-bench --version`: the version of the installed package, as pyproject.toml states it."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from cli_helpers import installed_cli

from reports.cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def _declared() -> str:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]


@pytest.mark.slow  # the installed CLI in a subprocess
def test_version_of_the_installed_command():
    res = installed_cli("--version", timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout == f"denoc-bench {_declared()}\n" and res.stderr == ""


def test_version_in_process(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"denoc-bench {_declared()}"


ENGINES = ("DeNOC", "Pinocchio", "MuJoCo", "PyBullet", "Drake")


def test_help_and_package_description_name_all_five_engines(capsys):
    from cli_helpers import ROOT

    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps the description
    desc = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["description"]
    for engine in ENGINES:
        assert engine in text, engine
        assert engine in desc, engine
