"""Hostile queries: each one gives the motions of an independent evaluation (Python sets over
the tables) or a clean QueryError marking a place in it, in Python and in the site's query.js
alike, within the limits of motiondb.db.query; none changes the index."""

from __future__ import annotations

import copy
import hashlib
import json
import math
import shutil
import subprocess
import time
import unicodedata
from dataclasses import dataclass
from pathlib import Path

import pytest
from test_index import DATA, write_tables

from motiondb.cli import main
from motiondb.db import index
from motiondb.db.query import MAX_DEPTH, MAX_FACETS, MAX_QUERY_LENGTH, QueryError
from motiondb.db.search import search
from motiondb.resources import PROJECT_ROOT
from motiondb.taxonomy import load_tree

TREE = load_tree()
QUERY_JS = PROJECT_ROOT / "site" / "static" / "query.js"


def _hostile_data() -> dict[str, list[dict]]:
    """The index test data with names that only Unicode case folding matches."""
    data = copy.deepcopy(DATA)
    data["institutions"].append({"institution_id": "lab-b", "name": "Straße Lab", "country": "DE"})
    data["projects"].append({"project_id": "p2", "name": "ΟΔΟΣ Study", "institution_id": "lab-b"})
    data["objects"].append({"object_id": "fish", "label": "\ufb01sh", "kind": "manipulated"})
    data["motion_objects"].append({"motion_id": "m_run", "object_id": "fish"})
    pair = next(m for m in data["motions"] if m["motion_id"] == "m_pair")
    pair.update(institution_id="lab-b", project_id="p2")
    return data


HOSTILE_DATA = _hostile_data()
ALL = {m["motion_id"] for m in HOSTILE_DATA["motions"]}
AGE_KNOWN = {"m_walk", "m_run", "m_pair"}  # f1 (24) and m1 (40); u1's age is NaN
TIMED = {"m_walk", "m_run", "m_pour", "m_pair"}  # a duration of 3 s or more


def under(term: str) -> set[str]:
    """Motions tagged with the node a term names or a node below it, from motion_tags."""
    subtree = set(TREE.descendants(TREE.resolve(term)))
    return {t["motion_id"] for t in HOSTILE_DATA["motion_tags"] if t["node_id"] in subtree}


@dataclass(frozen=True)
class Err:
    """An expected QueryError: at an offset, or at the first occurrence of a text."""

    at: int | str
    fragment: str

    def position(self, query: str) -> int:
        return self.at if isinstance(self.at, int) else query.index(self.at)


def _alternating(levels: int) -> tuple[str, set[str]]:
    """``NOT (... OR run)`` nested ``levels`` times around walk, and its motions."""
    text, want = "walk", under("walk")
    for _ in range(levels):
        text, want = f"NOT ({text} OR run)", ALL - (want | under("run"))
    return text, want


NESTED, NESTED_WANT = _alternating(MAX_DEPTH // 2)
OR_12000 = " OR ".join(["walk", "run", "pour", "slow"] * 3000)
EVERY_NODE = " OR ".join(f'"{TREE.path(node.id)}"' for node in TREE.nodes)
INJECTION = "'; DROP TABLE motions; --"
CASES: dict[str, tuple[str, set[str] | Err]] = {
    # long flat chains within the length limit are evaluated (balanced SQL, repeats once)
    "or-12000-tags": (OR_12000, under("walk") | under("run") | under("pour") | under("slow")),
    "and-10000-tags": (" AND ".join(["walk"] * 10_000), under("walk")),
    "and-8000-tags-and-facets": (" AND ".join(["walk", "sex:male"] * 4000), {"m_pair"}),
    "or-7000-repeated-facets": (
        " OR ".join(["sex:FEMALE", "has:imu"] * 3500),
        {"m_walk", "m_pair", "m_pour"},
    ),
    "or-every-node": (EVERY_NODE, ALL - {"m_failed"}),
    "not-every-node": (f"NOT ({EVERY_NODE})", {"m_failed"}),
    "or-100-distinct-facets": (" OR ".join(f"age={i}" for i in range(MAX_FACETS)), AGE_KNOWN),
    # nesting up to the limit works; beyond it, a clean error at the first level too many
    "parens-32": ("(" * MAX_DEPTH + "walk" + ")" * MAX_DEPTH, under("walk")),
    "not-32": ("NOT " * MAX_DEPTH + "walk", under("walk")),
    "not-31": ("NOT " * (MAX_DEPTH - 1) + "walk", ALL - under("walk")),
    "not-or-nested-32": (NESTED, NESTED_WANT),
    "parens-300": ("(" * 300 + "walk " + ")" * 300, Err(MAX_DEPTH, "nests more than 32")),
    "not-10000": ("NOT " * 10_000 + "walk", Err(4 * MAX_DEPTH, "nests more than 32")),
    "parens-100000": ("(" * MAX_QUERY_LENGTH, Err(MAX_DEPTH, "nests more than")),
    "parens-100001": ("(" * (MAX_QUERY_LENGTH + 1), Err(MAX_QUERY_LENGTH, "limit is 100,000")),
    "or-15000-too-long": ("walk OR " * 15_000 + "walk", Err(MAX_QUERY_LENGTH, "characters long")),
    "facets-101": (
        " OR ".join(f"age={i}" for i in range(MAX_FACETS + 1)),
        Err(f"age={MAX_FACETS}", "more than 100 different facets"),
    ),
    # unbalanced parentheses and quotes
    "unclosed-paren": ("((walk)", Err(0, "never closed")),
    "extra-paren": ("walk))", Err(4, "unmatched ')'")),
    "reversed-parens": (")(", Err(0, "found ')'")),
    "trailing-paren": ("walk (", Err(5, "need an operator")),
    "lone-quote": ('"', Err(0, "unterminated")),
    "empty-quotes": ('""', Err(0, "empty quoted string")),
    "unterminated-tag": ('walk AND "run', Err(9, "unterminated")),
    "unterminated-facet": ('project:"', Err(8, "unterminated")),
    "single-quotes": ("'walk'", Err(0, "unknown tag")),
    # control, format and surrogate characters
    "nul-in-tag": ("walk\x00", Err(4, "control character, U+0000")),
    "nul-in-facet": ('project:"a\x00b"', Err(10, "U+0000")),
    "ansi-escape": ("\x1b[31mwalk", Err(0, "U+001B")),
    "delete-char": ("walk\x7f", Err(4, "U+007F")),
    "rtl-override": ("walk \u202eOR run", Err(5, "RIGHT-TO-LEFT OVERRIDE")),
    "rtl-mark": ("\u200fwalk", Err(0, "RIGHT-TO-LEFT MARK")),
    "isolate-in-facet": ('institution:"lab\u2066-a"', Err(16, "U+2066")),
    "byte-order-mark": ("\ufeffwalk", Err(0, "U+FEFF")),
    "zero-width-space": ("wa\u200blk", Err(2, "ZERO WIDTH SPACE")),
    "lone-surrogate": ("walk OR \ud800", Err(8, "lone surrogate")),
    # SQL in tags and facet values: bound as values, never SQL
    "injection-project": (f'project:"{INJECTION}"', set()),
    "injection-institution": ("institution:\"'||(SELECT name FROM institutions)||'\"", set()),
    "injection-object": ("object:x';DELETE FROM motions;--", Err("FROM", "need an operator")),
    "injection-tag": (f'"{INJECTION}"', Err(0, "unknown tag")),
    "injection-sex": ("sex:female'--", Err(4, "is not a value of 'sex'")),
    "like-wildcards": ("institution:% OR project:_ OR object:%%", set()),
    "backslash": ('project:"\\" OR walk', under("walk")),
    # numbers: outside the grammar an error, huge ones compare as infinity
    "exponent": ("age:1e400", Err(4, "needs a number")),
    "nan": ("height>=nan", Err(8, "needs a number")),
    "infinity": ("mass<inf", Err(5, "needs a number")),
    "huge-upper-bound": ("age<" + "9" * 400, AGE_KNOWN),
    "huge-negative": ("age>-" + "9" * 400, AGE_KNOWN),
    "huge-integer-facet": ("subjects>=" + "9" * 30, set()),
    "huge-range": ("duration:1.." + "9" * 400, TIMED),
    "huge-lower-range": ("age:" + "1" * 30 + "..", set()),
    "negative-zero": ("mass=-0", set()),
    "tiny": ("error<0." + "0" * 300 + "1", set()),
    # Unicode case folding, as the tree's labels (str.casefold), also for facet text
    "keywords-any-case": (
        "WALK oR Run aNd NoT sLoW",
        under("walk") | (under("run") - under("slow")),
    ),
    "facet-name-case": ("SEX:FEMALE", {"m_walk", "m_pair"}),
    "sharp-s": ('institution:"STRASSE LAB"', {"m_pair"}),
    "final-sigma": ('project:"οδος   study"', {"m_pair"}),
    "ligature": ("object:FISH", {"m_run"}),
    "fullwidth": ("\uff57\uff41\uff4c\uff4b", Err(0, "unknown tag")),
    "combining-mark": ("wa\u0308lk", Err(0, "unknown tag")),
    "emoji": ("walk AND \U0001f3c3", Err(9, "unknown tag")),
    # whitespace, empty queries, keywords alone
    "unicode-whitespace": (
        "walk\tOR\nrun\r\nOR\u3000pour\u00a0OR\u2003slow",
        under("walk") | under("run") | under("pour") | under("slow"),
    ),
    "empty": ("", Err(0, "empty query")),
    "whitespace-only": (" \t\n\u3000 ", Err(0, "empty query")),
    "and-alone": ("AND", Err(0, "found 'AND'")),
    "not-alone": ("NOT", Err(0, "ends after 'NOT'")),
    "double-or": ("walk OR OR run", Err(8, "found 'OR'")),
    # very long terms and odd paths
    "long-label": ("x" * 99_000, Err(0, "unknown tag")),
    "long-quoted-label": ('"' + "go downstairs " * 6000 + '"', Err(0, "unknown tag")),
    "long-facet-value": ('project:"' + "p" * 90_000 + '"', set()),
    "path-traversal": ("../../etc/passwd", Err(0, "unknown tag")),
    "anchored-root": ("/motion", ALL - {"m_failed"}),
}


@pytest.fixture(scope="module")
def hostile_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("hostile")
    out = root / "index" / "motiondb.duckdb"
    index.build_index(write_tables(root / "tables", HOSTILE_DATA), TREE, out)
    return out


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _check_error(exc: QueryError, query: str, expected: Err) -> None:
    """The error is where expected, says what, and its message is short and inert."""
    assert exc.position == expected.position(query), exc.short
    assert expected.fragment in exc.short, exc.short
    text = str(exc)
    assert len(text) < 1200  # a window of a long query, not all of it
    assert not [c for c in text if c != "\n" and unicodedata.category(c) in ("Cc", "Cf", "Cs")]
    shown, marks = text.splitlines()[-2:]
    assert marks.strip() and set(marks.strip()) == {"^"}
    assert len(marks) <= len(shown) + 1


@pytest.mark.parametrize("name", list(CASES))
def test_hostile_query(hostile_db: Path, name: str) -> None:
    query, expected = CASES[name]
    before = _sha256(hostile_db)
    started = time.perf_counter()
    with index.connect(hostile_db) as con:
        try:
            found = set(search(con, query)["motion_id"])
        except QueryError as exc:
            assert isinstance(expected, Err), f"unexpected error: {exc.short}"
            _check_error(exc, query, expected)
        else:
            assert not isinstance(expected, Err), f"no error, found {sorted(found)}"
            assert found == expected
    assert time.perf_counter() - started < 20
    assert _sha256(hostile_db) == before


def test_the_index_is_unchanged_by_hostile_queries(hostile_db: Path) -> None:
    before = index.contents(hostile_db)
    with index.connect(hostile_db) as con:
        for name in ("injection-project", "injection-institution", "like-wildcards"):
            search(con, CASES[name][0])
    assert index.contents(hostile_db) == before
    assert {k for k in before if k.startswith("table ")} >= {"table motions", "table subjects"}


def test_evaluation_errors_are_query_errors(hostile_db: Path, tmp_path: Path) -> None:
    """A failure inside DuckDB (here: the search tables gone) is a QueryError, no traceback."""
    broken = tmp_path / "broken.duckdb"
    shutil.copy(hostile_db, broken)
    with index.connect(broken, read_only=False) as con:
        con.execute("DROP TABLE search_pages")
    with index.connect(broken) as con, pytest.raises(QueryError) as caught:
        search(con, "walk OR run")
    assert caught.value.position == 0 and caught.value.length == len("walk OR run")
    assert "the index could not evaluate the query" in caught.value.short


def test_command_line_reports_hostile_queries(hostile_db: Path, capsys) -> None:
    for query, column in (("(" * 300 + "walk", 33), ("walk\x00", 5), ("walk \u202eOR run", 6)):
        assert main(["query", query, "--db", str(hostile_db)]) == 2
        err = capsys.readouterr().err
        assert f"column {column}:" in err and "Traceback" not in err
    assert main(["query", OR_12000, "--db", str(hostile_db), "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert {r["motion_id"] for r in records} == CASES["or-12000-tags"][1]
    assert main(["query", OR_12000, "--db", str(hostile_db), "--sql"]) == 0
    sql = capsys.readouterr().out
    assert len(sql) < 2000  # the four distinct tags once each, not 12,000 terms


# --- the site's evaluator -----------------------------------------------------------------------


def _none_if_nan(value: float | None) -> float | None:
    return None if value is None or math.isnan(value) else value


def _site_index() -> dict:
    """The hostile data in the shape of motiondb.web.records.search_index."""
    position = {node.id: n for n, node in enumerate(TREE.nodes)}
    data = HOSTILE_DATA

    def of(table: str, motion: str, column: str) -> list:
        return [r[column] for r in data[table] if r["motion_id"] == motion]

    motions = []
    for m in data["motions"]:
        errors = [_none_if_nan(e) for e in of("fit_summary", m["motion_id"], "mean_error_m")]
        motions.append(
            {
                "id": m["motion_id"],
                "d": m.get("duration_s"),
                "s": of("motion_subjects", m["motion_id"], "subject_id"),
                "o": of("motion_objects", m["motion_id"], "object_id"),
                "t": [position[n] for n in of("motion_tags", m["motion_id"], "node_id")],
                "v": int(bool(m.get("has_video"))),
                "f": int(bool(m.get("has_force"))),
                "m": int(bool(m.get("has_imu"))),
                "n": m.get("n_subjects"),
                "i": m.get("institution_id"),
                "p": m.get("project_id"),
                "e": max(errors) if errors and None not in errors else None,
                "st": m["status"],
            }
        )
    return {
        "nodes": [
            [n.id, n.label, -1 if n.parent is None else position[n.parent], list(n.synonyms)]
            for n in TREE.nodes
        ],
        "motions": motions,
        "subjects": {
            s["subject_id"]: [s["sex"], _none_if_nan(s["age_years"]), s["height_m"], s["mass_kg"]]
            for s in data["subjects"]
        },
        "objects": {o["object_id"]: o["label"] for o in data["objects"]},
        "institutions": {i["institution_id"]: i["name"] for i in data["institutions"]},
        "projects": {p["project_id"]: p["name"] for p in data["projects"]},
    }


def test_site_evaluator_agrees_and_never_crashes(tmp_path: Path) -> None:
    """query.js gives the same motions for every valid case and a QueryError (never a
    RangeError from a blown stack) for every invalid one."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: cannot run the site's query.js outside a browser")
    (tmp_path / "index.js").write_text("window.MOTIONDB_INDEX = " + json.dumps(_site_index()))
    queries = tmp_path / "queries.json"
    queries.write_text(json.dumps([q for q, _ in CASES.values()]))
    script = (
        "global.window = {};"
        f"require({json.dumps(str(tmp_path / 'index.js'))});"
        f"require({json.dumps(str(QUERY_JS))});"
        f"const queries = JSON.parse(require('fs').readFileSync({json.dumps(str(queries))}));"
        "const out = queries.map(q => {"
        " try { return window.MotionQuery.run(q, window.MOTIONDB_INDEX); }"
        " catch (e) { return (e instanceof window.MotionQuery.QueryError ? 'error: ' : 'crash: ')"
        " + e.name + ': ' + e.message; } });"
        "console.log(JSON.stringify(out));"
    )
    run = subprocess.run([node, "-e", script], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    results = dict(zip(CASES, json.loads(run.stdout), strict=True))
    for name, (_, expected) in CASES.items():
        got = results[name]
        if isinstance(expected, Err):
            assert isinstance(got, str) and got.startswith("error: "), (name, got)
        else:
            assert got == sorted(expected), name
