"""Project hygiene: pinned dependencies agree, lint is clean, the CLI lists its subcommands."""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import yaml

from motiondb.cli import build_parser
from motiondb.resources import PROJECT_ROOT

CONDA_NAMES = {"pin": "pinocchio", "duckdb": "python-duckdb", "opencv-python-headless": "opencv"}


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _locked() -> dict[str, str]:
    pins = {}
    for line in (PROJECT_ROOT / "requirements.lock").read_text().splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            pins[_normalise(name)] = version.strip()
    return pins


def test_environment_yml_matches_lock_file() -> None:
    project = tomllib.loads((PROJECT_ROOT / "pyproject.toml").read_text())["project"]
    extras = [d for group in project["optional-dependencies"].values() for d in group]
    direct = {_normalise(re.match(r"[\w.-]+", d)[0]) for d in [*project["dependencies"], *extras]}
    direct.discard(project["name"])  # an extra naming another extra
    locked = _locked()
    assert direct <= set(locked), f"not in the lock file: {direct - set(locked)}"
    env = yaml.safe_load((PROJECT_ROOT / "environment.yml").read_text())
    conda = {}
    for dep in env["dependencies"]:
        if isinstance(dep, str) and "=" in dep:
            name, version = dep.split("=", 1)
            conda[_normalise(name)] = version
        elif isinstance(dep, dict):  # the pip section: name==version
            for line in dep["pip"]:
                if "==" in line:
                    name, version = line.split("==")
                    conda[_normalise(name)] = version
    expected = {_normalise(CONDA_NAMES.get(n, n)): locked[n] for n in direct}
    conda.pop("python")
    assert conda == expected


def test_ruff_is_clean() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "motiondb", "tests", "scripts"],
        cwd=PROJECT_ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_snakemake_lint_is_clean() -> None:
    result = subprocess.run(
        [str(Path(sys.executable).parent / "snakemake"), "--lint"],
        cwd=PROJECT_ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "good condition" in result.stdout + result.stderr


def test_cli_lists_subcommands() -> None:
    help_text = build_parser().format_help()
    assert "model" in help_text
    result = subprocess.run([str(Path(sys.executable).parent / "motiondb"), "--help"],
                            capture_output=True, text=True)
    assert result.returncode == 0 and "model" in result.stdout
