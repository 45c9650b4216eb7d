"""The command line's front door: help without heavy imports, quiet end in a closed pipe, and
argument definitions that agree with the modules they stand in for."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from motiondb.cli import build_parser
from motiondb.commands import COMMANDS
from motiondb.resources import PROJECT_ROOT

HEAVY = ("numpy", "pandas", "pyarrow", "duckdb", "pinocchio")

# Runs the command line in-process, then prints which of HEAVY were imported.
_IMPORTED = """
import json, sys
from motiondb.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(m for m in {heavy!r} if m in sys.modules)), file=sys.stderr)
"""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}


@pytest.mark.parametrize("argv", [["--help"], ["query", "--help"], ["fit", "--help"]])
def test_help_imports_no_heavy_module(argv: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-c", _IMPORTED.format(heavy=HEAVY), *argv],
        capture_output=True, text=True, env=_env(), check=True,
    )
    assert "usage: motiondb" in result.stdout
    assert json.loads(result.stderr.splitlines()[-1]) == []


def test_every_subcommand_is_listed_and_has_its_arguments(capsys) -> None:
    listed = build_parser().format_help()
    for name in COMMANDS:
        assert f"    {name} " in listed
        with pytest.raises(SystemExit) as exit:
            build_parser(name).parse_args([name, "--help"])
        assert exit.value.code == 0
        assert f"usage: motiondb {name}" in capsys.readouterr().out


def test_light_defaults_agree_with_their_modules() -> None:
    from motiondb.commands import fit, query, release
    from motiondb.db.index import DEFAULT_INDEX
    from motiondb.recon.ik import SOLVERS
    from motiondb.release.archive import DEFAULT_PART_MAX_MB

    assert fit.SOLVERS == SOLVERS
    assert query.DEFAULT_INDEX == DEFAULT_INDEX
    assert release.DEFAULT_PART_MAX_MB == DEFAULT_PART_MAX_MB


def _closed_after(argv: list[str], lines: int, cwd: Path) -> tuple[int, str]:
    """Run the command line with stdout a pipe that the reader closes after ``lines`` lines;
    the exit status and standard error."""
    process = subprocess.Popen(
        [sys.executable, "-m", "motiondb", *argv], cwd=cwd, env=_env(),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )
    assert process.stdout is not None and process.stderr is not None
    for _ in range(lines):
        assert process.stdout.readline()
    process.stdout.close()
    error = process.stderr.read().decode()
    return process.wait(timeout=120), error


def test_output_into_a_closed_pipe_ends_quietly(tmp_path: Path) -> None:
    annotations = tmp_path / "tags.csv"
    annotations.write_text("motion_id,tags\n"
                           + "".join(f"m{i:06d},walk\n" for i in range(20_000)))
    # 20,000 rows (~600 kB) fill the pipe long before the reader stops after the header
    status, error = _closed_after(["query", "walk", "--annotations", str(annotations)], 1,
                                  tmp_path)
    assert (status, error) == (1, "")
    status, error = _closed_after(["model", "info"], 0, tmp_path)  # closed before any output
    assert (status, error) == (1, "")
