"""A short run of the raw-metadata fuzzer (tests/metadata_fuzzing.py) on the sample dataset's
metadata: no crash, hang, memory blow-up, escape or unclear rejection; the long run is
``python -m bench fuzz_metadata``. Its findings are regression tests in
test_dataset_hostile.py."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
from metadata_fuzzing import (
    FAILURES,
    MUTATORS,
    Case,
    by_mutator,
    campaign,
    make_base,
    mutate,
    run_cases,
    tally,
)

SEED = 14
CASES = 200


@pytest.fixture(scope="module")
def base(sample_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_base(sample_dataset, tmp_path_factory.mktemp("fuzz") / "base")


def test_a_short_fuzz_run_finds_no_failure(base: Path, tmp_path: Path) -> None:
    results = run_cases(campaign(CASES, SEED), base, tmp_path)

    counts = tally(results)
    failed = [r for r in results if r.outcome in FAILURES]
    assert not failed, [(r.outcome, r.detail, r.site, r.mutations) for r in failed[:5]]
    assert sum(counts.values()) == CASES
    assert counts["accepted"] > 0 and counts["rejected"] > CASES / 2
    assert set(by_mutator(results)) == set(MUTATORS)  # every kind of mutation was tried


def test_mutations_are_deterministic(base: Path, tmp_path: Path) -> None:
    def tree(root: Path) -> dict[str, str]:
        """Contents of regular files, targets of links (the case's folder left out)."""
        return {
            str(p.relative_to(root)): str(p.readlink()).replace(str(root.parent), "")
            if p.is_symlink() else hashlib.sha256(p.read_bytes()).hexdigest()
            if p.is_file() else ""
            for p in sorted(root.rglob("*"))
        }

    cases = campaign(40, SEED)
    assert cases == campaign(40, SEED) and cases != campaign(40, SEED + 1)
    for case in cases:
        first, second = tmp_path / f"{case.id}a" / "raw", tmp_path / f"{case.id}b" / "raw"
        assert mutate(case, base, first) == mutate(case, base, second)
        assert tree(first) == tree(second)


def test_a_worker_that_hangs_is_replaced(base: Path, tmp_path: Path) -> None:
    cases = [Case(i, i) for i in range(3)]

    hung = run_cases(cases, base, tmp_path, workers=1, timeout_s=0.001)

    assert [r.outcome for r in hung] == ["hang"] * 3
    assert all(r.mutations for r in hung) and list(tmp_path.iterdir()) == []
