"""Packaging: the runtime dependencies are exactly what the package imports, and a built wheel
works outside the checkout (model, marker sets, taxonomy, schemas, site templates, config
defaults and the command line from the package's own data)."""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from importlib.metadata import version
from pathlib import Path

import pytest

from motiondb.resources import PROJECT_ROOT

PACKAGE = PROJECT_ROOT / "motiondb"
# Import names whose distribution is called otherwise (the rest: the same name).
DISTRIBUTIONS = {"PIL": "pillow", "cv2": "opencv-python-headless", "pinocchio": "pin",
                 "yaml": "pyyaml"}
# The folders that ship in the wheel, below motiondb/data/ (links in the checkout).
DATA_FOLDERS = ("config", "taxonomy", "site/templates", "site/static")


def _normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def third_party_imports(root: Path = PACKAGE) -> dict[str, set[str]]:
    """Distributions imported anywhere below ``root`` (function-level imports too), each with
    the files importing it."""
    found: dict[str, set[str]] = {}
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.partition(".")[0]
                if top not in sys.stdlib_module_names and top != "motiondb":
                    distribution = _normalise(DISTRIBUTIONS.get(top, top))
                    found.setdefault(distribution, set()).add(str(path.relative_to(root)))
    return found


def runtime_dependencies() -> set[str]:
    project = tomllib.loads((PROJECT_ROOT / "pyproject.toml").read_text())["project"]
    return {_normalise(re.match(r"[\w.-]+", d)[0]) for d in project["dependencies"]}


def test_runtime_dependencies_are_what_the_package_imports() -> None:
    imported = third_party_imports()
    declared = runtime_dependencies()
    missing = {d: sorted(files) for d, files in imported.items() if d not in declared}
    assert not missing, f"imported but not in pyproject.toml's dependencies: {missing}"
    assert not declared - set(imported), f"never imported by motiondb/: {declared - set(imported)}"


def test_the_dependency_check_sees_function_level_imports(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text("def f():\n    import cv2\n    from yaml import safe_load\n")
    assert set(third_party_imports(tmp_path)) == {"opencv-python-headless", "pyyaml"}


def _data_files() -> set[str]:
    """The files of the checkout that the wheel must carry, as paths below motiondb/data/."""
    return {
        path.relative_to(PROJECT_ROOT).as_posix()
        for folder in DATA_FOLDERS
        for path in (PROJECT_ROOT / folder).rglob("*")
        if path.is_file() and "__pycache__" not in path.parts
    }


_OUTSIDE = """
import json, sys
from pathlib import Path
import jsonschema, yaml
import motiondb
from motiondb import resources
from motiondb.body.model import load_marker_sets, load_model
from motiondb.release.docs import TEMPLATE_DIR
from motiondb.taxonomy import load_tree
from motiondb.web.site import environment

model = load_model()
sets = load_marker_sets()
tree = load_tree()
defaults = yaml.safe_load(resources.CONFIG_FILE.read_text())
schema = yaml.safe_load((resources.SCHEMA_DIR / "config.yaml").read_text())
jsonschema.validate(defaults, schema)
environment().get_template("motion.html")
paths = [motiondb.__file__, resources.CONFIG_FILE, resources.MODEL_DIR, resources.MARKERSET_DIR,
         resources.SCHEMA_DIR, resources.TAXONOMY_DIR, resources.SITE_DIR, TEMPLATE_DIR]
print(json.dumps({"paths": [str(p) for p in paths], "dof": model.dof, "sets": sorted(sets),
                  "tree": len(tree.nodes), "static": (resources.SITE_DIR / "static").is_dir()}))
"""


@pytest.fixture(scope="module")
def unpacked_wheel(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, set[str]]:
    """A wheel built from a copy of the checkout's package files, unpacked; and its files."""
    if int(version("setuptools").split(".")[0]) < 77:
        pytest.fail("the venv's setuptools is older than 77: `make setup` installs the locked one")
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    ignore = shutil.ignore_patterns("__pycache__", "node_modules")
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(PROJECT_ROOT / name, source / name)
    for folder in ("motiondb", "config", "taxonomy", "site"):
        shutil.copytree(PROJECT_ROOT / folder, source / folder, symlinks=True, ignore=ignore)
    result = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index",
         "--quiet", ".", "-w", str(base / "dist")],
        cwd=source, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    (wheel,) = (base / "dist").glob("motiondb-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(base / "site-packages")
        return base / "site-packages", set(archive.namelist())


def test_wheel_carries_the_data_files(unpacked_wheel: tuple[Path, set[str]]) -> None:
    _, names = unpacked_wheel
    shipped = {n.removeprefix("motiondb/data/") for n in names if n.startswith("motiondb/data/")}
    assert shipped == _data_files()


def test_installed_wheel_works_outside_the_checkout(
    unpacked_wheel: tuple[Path, set[str]], tmp_path: Path
) -> None:
    site_packages, _ = unpacked_wheel
    env = {**os.environ, "PYTHONPATH": str(site_packages)}
    result = subprocess.run([sys.executable, "-c", _OUTSIDE], cwd=tmp_path, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert all(Path(p).is_relative_to(site_packages / "motiondb") for p in report["paths"])
    assert report["dof"] == 104 and {"kit", "cmu", "plugin_gait"} <= set(report["sets"])
    assert report["tree"] > 0 and report["static"]
    command = [sys.executable, "-m", "motiondb", "--help"]
    result = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True)
    assert result.returncode == 0 and "query" in result.stdout, result.stderr
