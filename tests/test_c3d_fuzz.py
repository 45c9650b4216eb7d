"""The C3D reader under fuzzing (``fuzzing.py``): short deterministic runs on mutants of a file
the project's writer makes and of the reference files, the regression recipes of
``tests/data/fuzz/`` (one per crash site found), the fuzzing harness itself, and
``inspect --json`` on such files."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from fuzzing import (
    FAILURES,
    Case,
    Result,
    Source,
    apply_ops,
    campaign,
    failure_sites,
    run_cases,
    shared_sources,
    tally,
    writer_source,
)

from motiondb.cli import main
from motiondb.formats.c3d import parse_c3d

SEED = 14
FINDINGS = sorted((Path(__file__).parent / "data" / "fuzz").glob("*.json"))


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A C3D file of the project's writer, to mutate without the reference data."""
    path = tmp_path_factory.mktemp("fuzz") / "writer.c3d"
    path.write_bytes(writer_source())
    return path


def _report(results: list[Result]) -> str:
    return "\n".join(
        f"{len(found)} × {outcome} at {site}: {found[0].message[:300]} "
        f"(source {found[0].case.source}, ops {json.dumps(found[0].case.ops)[:400]})"
        for (outcome, site), found in failure_sites(results).items()
    )


def _run_clean(sources: dict[str, Path], count: int) -> dict[str, int]:
    """Fuzz ``count`` mutants of the sources; assert no failure, return the outcome counts."""
    loaded = [Source.of(name, path.read_bytes()) for name, path in sources.items()]
    results = run_cases(campaign(loaded, count, SEED), sources)
    assert len(results) == count
    assert not failure_sites(results), _report(results)
    return tally(results)


def test_short_fuzz_run_on_the_writers_file(written: Path) -> None:
    counts = _run_clean({"writer": written}, 300)
    assert counts["ok"] > 50 and counts["rejected"] > 50  # both paths were exercised


def test_short_fuzz_run_on_the_reference_files(shared_data: Path) -> None:
    counts = _run_clean(shared_sources(shared_data / "c3d"), 400)
    assert counts["ok"] > 50 and counts["rejected"] > 50


def test_campaign_is_deterministic(written: Path) -> None:
    source = Source.of("writer", written.read_bytes())
    first, again = campaign([source], 50, SEED), campaign([source], 50, SEED)
    assert first == again and first != campaign([source], 50, SEED + 1)
    assert all(case.ops for case in first)
    assert len({json.dumps(case.ops) for case in first}) == 50


# --------------------------------------------------------------------------- findings


def _recipes(shared: Path | None) -> list[tuple[str, dict]]:
    """(finding, recipe) of every recipe that can run here; reference files must be unchanged."""
    found = []
    for path in FINDINGS:
        for recipe in json.loads(path.read_text(encoding="utf-8"))["recipes"]:
            if recipe["source"] != "writer":
                if shared is None:
                    continue
                content = (shared / "c3d" / recipe["source"]).read_bytes()
                assert hashlib.sha256(content).hexdigest() == recipe["sha256"], recipe["source"]
            found.append((path.stem, recipe))
    return found


@pytest.fixture(scope="module")
def finding_results(written: Path) -> dict[str, list[tuple[dict, Result]]]:
    """Every runnable recipe read by the fuzzing workers, by finding."""
    from motiondb.resources import SHARED_DATA

    shared = SHARED_DATA if SHARED_DATA.is_dir() else None
    recipes = _recipes(shared)
    sources = {"writer": written}
    if shared is not None:
        sources |= shared_sources(shared / "c3d")
    cases = [Case(i, recipe["source"], tuple(recipe["ops"])) for i, (_, recipe) in
             enumerate(recipes)]
    results = run_cases(cases, sources)
    by_finding: dict[str, list[tuple[dict, Result]]] = {}
    for (finding, recipe), result in zip(recipes, results, strict=True):
        by_finding.setdefault(finding, []).append((recipe, result))
    return by_finding


@pytest.mark.parametrize("finding", FINDINGS, ids=lambda path: path.stem)
def test_finding_is_fixed(finding: Path, finding_results: dict) -> None:
    """Each recipe now loads or is rejected as its finding says, naming the file."""
    doc = json.loads(finding.read_text(encoding="utf-8"))
    assert doc["finding"] and doc["sites"]
    assert any(r["source"] == "writer" for r in doc["recipes"])  # runs without shared data
    for recipe, result in finding_results[finding.stem]:
        assert result.outcome == recipe["outcome"], (recipe, result)
        assert recipe["text"] in result.message, (recipe, result)


# --------------------------------------------------------------------------- the harness


def hostile_reader(data: bytes, path: str) -> object:
    """A reader for the harness test: hangs, allocates without bound, exits or raises on the
    mutants named so, else :func:`parse_c3d`."""
    if data == b"hang":
        time.sleep(3600)
    if data == b"memory":
        return bytearray(4 * 2**30)  # above the workers' 3 GB limit
    if data == b"exit":
        os._exit(3)
    if data == b"crash":
        return {}["no such key"]
    return parse_c3d(data, path)


def test_a_hang_or_blow_up_costs_only_its_worker(tmp_path: Path, written: Path) -> None:
    sources = {"writer": written}
    for name in ("hang", "memory", "exit", "crash"):
        (tmp_path / name).write_bytes(name.encode())
        sources[name] = tmp_path / name
    names = ["writer", "hang", "writer", "memory", "exit", "crash", "writer"]
    cases = [Case(i, name, ()) for i, name in enumerate(names)]
    results = run_cases(cases, sources, timeout_s=3.0, reader="test_c3d_fuzz:hostile_reader")
    assert [r.outcome for r in results] == ["ok", "hang", "ok", "memory", "died", "crash", "ok"]
    assert results[5].site == "test_c3d_fuzz.py hostile_reader: KeyError"
    assert set(FAILURES) >= {r.outcome for r in results if r.outcome != "ok"}


def test_operations_are_clamped_to_the_file() -> None:
    data = bytes(range(16))
    assert apply_ops(data, [{"op": "write", "at": 14, "hex": "ffffffff"}])[-2:] == b"\xff\xff"
    assert apply_ops(data, [{"op": "truncate", "size": -4, "base": "end"}]) == data[:12]
    assert apply_ops(data, [{"op": "copy", "from": 0, "to": 8, "size": 4}])[8:12] == data[:4]
    assert apply_ops(data, [{"op": "delete", "at": 0, "size": 99}]) == b""
    assert apply_ops(data, [{"op": "record", "record": "POINT:USED", "field": "data",
                             "value": 1}]) == data  # no parameter section: nothing happens


# --------------------------------------------------------------------------- found by review


def test_many_repeated_labels_are_suffixed_in_linear_time() -> None:
    """unique_labels tried every suffix from _2 for each repeat: 30,000 identical labels took
    minutes (a crafted file with LABELS2, LABELS3, … would hang ingestion)."""
    code = (
        "from motiondb.formats.c3d import unique_labels\n"
        "labels, repeated = unique_labels(['X'] * 30000 + ['X_2'])\n"
        "assert labels[:3] == ('X', 'X_2', 'X_3') and labels[-1] == 'X_2_2', labels[-1]\n"
        "assert len(set(labels)) == 30001 and repeated == ('X', 'X_2')\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=20)


# --------------------------------------------------------------------------- inspect


def _mutant(tmp_path: Path, written: Path, ops: list[dict]) -> Path:
    path = tmp_path / "mutant.c3d"
    path.write_bytes(apply_ops(written.read_bytes(), ops))
    return path


def test_inspect_json_is_strict(tmp_path: Path, written: Path, capsys) -> None:
    """An infinite ANALOG:SCALE makes the plate's forces NaN: null in the JSON, not NaN."""
    ops = [{"op": "record", "record": "ANALOG:SCALE", "field": "data", "index": 2,
            "value": "inf"}]
    assert main(["inspect", str(_mutant(tmp_path, written, ops)), "--json"]) == 0

    def refuse(constant: str) -> None:
        raise AssertionError(f"not JSON: {constant}")

    summary = json.loads(capsys.readouterr().out, parse_constant=refuse)
    assert summary["force_plates"][0]["max_normal_force_n"] is None
    assert any("not finite for channels Fz1" in w for w in summary["warnings"])


def test_inspect_of_a_corrupt_file_is_one_line_and_status_2(
    tmp_path: Path, written: Path, capsys
) -> None:
    ops = [{"op": "record", "record": "POINT:LABELS", "field": "n_dims", "value": 10},
           *({"op": "record", "record": "POINT:LABELS", "field": "dim", "index": i,
              "value": 0 if i == 0 else 255} for i in range(10))]
    path = _mutant(tmp_path, written, ops)
    assert main(["inspect", str(path), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert captured.err.startswith(f"motiondb: error: {path}: corrupt parameter section: ")
    assert "POINT:LABELS: its dimensions [0, 255," in captured.err
