"""The query language: parsing, errors with positions, parameterised SQL, and real KIT-ML tags
checked against an independent brute-force evaluation."""

from __future__ import annotations

import csv
import json
import random
from pathlib import Path

import numpy as np
import pytest

from motiondb.cli import main
from motiondb.db import index, pages
from motiondb.db.pages import PAGE_BITS
from motiondb.db.query import (
    And,
    Facet,
    Not,
    Or,
    QueryError,
    Tag,
    compile_query,
    fold,
    parse,
    tokenize,
)
from motiondb.db.search import matching_ids, matching_keys, motion_ids
from motiondb.taxonomy import load_tree

KIT_CSV = "taxonomy/kitml_motion_tags.csv"
KIT_TREE = "taxonomy/kit_motion_description_tree.json"
TRIP = "9999"  # the seed paper's example, added to the KIT-ML motions: tripping while going down
TRIP_TAGS = (
    "motion/locomotion/bipedal/walk",
    "motion/locomotion/go downstairs",
    "modalities/perturbation/result/failing",
)


@pytest.fixture(scope="module")
def tree():
    return load_tree()


# --- parsing ------------------------------------------------------------------------------------


def test_precedence_not_and_or(tree) -> None:
    expr = parse("run OR walk and not slow", tree)
    assert expr == Or(
        (Tag("run", "run", 0), And((Tag("walk", "walk", 7), Not(Tag("slow", "slow", 20)))))
    )
    grouped = parse("(run OR walk) AND NOT NOT slow", tree)
    assert isinstance(grouped, And) and isinstance(grouped.operands[0], Or)
    assert grouped.operands[1] == Not(Not(Tag("slow", "slow", 26)))


def test_terms_paths_quotes_and_facets(tree) -> None:
    expr = parse(
        'bipedal/walk OR speed/slow OR "go downstairs" OR "motion/sport/play tennis"', tree
    )
    assert [t.node_id for t in expr.operands] == ["walk", "slow", "go-downstairs", "play-tennis"]
    text = (
        'age:20..30 AND height>=1.8 AND mass<70 AND project:"Basic Walking" '
        "AND object:any AND has:IMU AND duration:10.. AND error:..0.03"
    )
    at = text.index
    assert parse(text, tree).operands == (
        Facet("age", "between", (20.0, 30.0), 0),
        Facet("height", ">=", (1.8,), at("height")),
        Facet("mass", "<", (70.0,), at("mass")),
        Facet("project", "=", ("Basic Walking",), at("project")),
        Facet("object", "any", (), at("object")),
        Facet("has", "=", ("imu",), at("has")),
        Facet("duration", ">=", (10.0,), at("duration")),
        Facet("error", "<=", (0.03,), at("error")),
    )
    assert [t.kind for t in tokenize('(walk)AND"run"')] == ["(", "TAG", ")", "AND", "TAG"]


@pytest.mark.parametrize(
    ("text", "position", "fragment"),
    [
        ("walk run", 5, "two terms need an operator"),
        ("walk (run)", 5, "two terms need an operator"),
        ("walk AND", 5, "ends after 'AND'"),
        ("OR walk", 0, "found 'OR'"),
        ("(walk OR run", 0, "never closed"),
        ("walk)", 4, "unmatched ')'"),
        ('walk AND "go downstairs', 9, "unterminated"),
        ("walk AND wlak", 9, "did you mean: motion/locomotion/bipedal/walk"),
        ("walk AND hieght>1.8", 9, "did you mean: height"),
        ("age:30..20", 4, "empty range"),
        ("height>tall", 7, "needs a number (in m)"),
        ("sex>female", 0, "takes ':'"),
        ("has:vidoe", 4, "did you mean video"),
        ("", 0, "empty query"),
    ],
)
def test_errors_point_at_the_problem(tree, text: str, position: int, fragment: str) -> None:
    with pytest.raises(QueryError) as caught:
        parse(text, tree)
    assert caught.value.position == position
    assert fragment in str(caught.value)
    assert str(caught.value).endswith("\n  " + " " * position + "^" * caught.value.length)


def test_ambiguous_label_lists_candidates(tree) -> None:
    with pytest.raises(QueryError) as caught:
        parse("walk AND medium", tree)
    assert caught.value.position == 9
    assert caught.value.candidates == (
        "modalities/perturbation/strength/medium",
        "modalities/speed/medium",
    )
    assert parse("walk AND speed/medium", tree).operands[1].node_id == "speed-medium"


def test_facets_can_be_switched_off(tree) -> None:
    with pytest.raises(QueryError, match="needs the database"):
        parse("walk AND sex:female", tree, facets=False)


def test_user_text_only_in_parameters(tree) -> None:
    hostile = "x'); DROP TABLE motions; --"
    compiled = compile_query(f'walk AND project:"{hostile}" AND object:{hostile[:2]}', tree)
    assert hostile not in compiled.sql and "x'" not in compiled.sql
    assert fold(hostile) in compiled.params  # text values are bound folded, as the index holds them
    assert compiled.sql.count("?") == len(compiled.params)


def test_queries_across_pages_equal_brute_force(tree) -> None:
    """Three bitmap pages, the last one partial: every page and NOT's mask against Python sets."""
    rng = random.Random(5)
    nodes = [node.id for node in tree.nodes]
    motions = [f"m{i:05d}" for i in range(2 * PAGE_BITS + 123)]
    pairs = [(m, n) for m in motions for n in rng.sample(nodes, rng.randint(0, 3))]
    con = index.annotations_database(tree, pairs + [(m, "") for m in motions])
    tagged = {m: set() for m in motions}
    for motion, node in pairs:
        tagged[motion].add(node)

    def under(term: str) -> set[str]:
        subtree = set(tree.descendants(tree.resolve(term)))
        return {m for m, own in tagged.items() if own & subtree}

    everything, key = set(motions), {m: k for k, m in enumerate(motions)}
    cases = {
        "bipedal AND NOT (walk OR slow)": under("bipedal") - under("walk") - under("slow"),
        "NOT modalities OR sport/kick": (everything - under("modalities")) | under("kick"),
        "NOT NOT motion": under("motion"),
    }
    for text, want in cases.items():
        assert motion_ids(con, text, tree, facets=False) == sorted(want), text
        assert matching_ids(con, text, tree, facets=False).to_pylist() == sorted(want), text
        keys = matching_keys(con, compile_query(text, tree, facets=False))
        assert keys.tolist() == sorted(key[m] for m in want), text
    assert len(motion_ids(con, "NOT (motion OR modalities OR voice)", tree)) == sum(
        not own for own in tagged.values()
    )
    con.close()


def test_pages_in_any_order_and_with_gaps_give_their_keys() -> None:
    """A statement's pages may come in any order (it has no ORDER BY) or not at all (empty)."""
    rng = np.random.default_rng(3)
    motions = 5 * PAGE_BITS + 9
    keys = np.flatnonzero(rng.random(motions) < 0.1)
    bits = pages.bitmap(keys, 6)
    order = rng.permutation(6)
    assert pages.keys(order, bits[order]).tolist() == keys.tolist()
    flags = pages.flags(order, bits[order], motions)
    assert np.flatnonzero(flags.to_numpy(zero_copy_only=False)).tolist() == keys.tolist()
    kept = keys[np.isin(keys // PAGE_BITS, [1, 3])]
    assert pages.keys(np.array([3, 1]), bits[[3, 1]]).tolist() == kept.tolist()


def test_a_writable_connection_reads_the_ids_each_time(tree) -> None:
    """Only a read-only connection keeps the ids between queries: other tables may change."""
    con = index.annotations_database(tree, [("b", "walk"), ("a", "run")])
    assert motion_ids(con, "walk OR run", tree, facets=False) == ["a", "b"]
    con.execute("UPDATE search_motions SET motion_id = 'c' WHERE motion_id = 'b'")
    assert motion_ids(con, "walk OR run", tree, facets=False) == ["a", "c"]
    con.close()


# --- real KIT-ML annotations against brute force ------------------------------------------------


def _kit_paths(shared_data: Path) -> dict[str, set[str]]:
    """Motion id -> full paths of its tags, straight from the CSV, plus the tripping example."""
    with (shared_data / KIT_CSV).open(newline="", encoding="utf-8") as handle:
        rows = {
            r["kitml_id"]: set(r["motion_description_paths"].split(";"))
            for r in csv.DictReader(handle)
        }
    rows[TRIP] = set(TRIP_TAGS)
    return rows


def _tree_parents(shared_data: Path) -> dict[str, str | None]:
    """Full path -> parent's full path of every node of the KIT JSON tree (walked here)."""
    parents: dict[str, str | None] = {}
    stack = [(node, None) for node in json.loads((shared_data / KIT_TREE).read_text())]
    while stack:
        node, parent = stack.pop()
        path = node["label"] if parent is None else f"{parent}/{node['label']}"
        parents[path] = parent
        stack.extend((child, path) for child in node["children"])
    return parents


@pytest.fixture(scope="module")
def kit(shared_data: Path, tmp_path_factory: pytest.TempPathFactory):
    """The KIT-ML annotations (and the tripping walk) as a CSV, its database and brute force."""
    paths = _kit_paths(shared_data)
    parents = _tree_parents(shared_data)
    closure: dict[str, set[str]] = {}
    for motion, tags in paths.items():
        seen: set[str] = set()
        for tag in tags:
            node: str | None = tag
            while node is not None:
                seen.add(node)
                node = parents[node]
        closure[motion] = seen
    csv_path = tmp_path_factory.mktemp("kit") / "annotations.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(["motion_id", "tags"])
        writer.writerows([m, ";".join(sorted(t))] for m, t in sorted(paths.items()))
    tree = load_tree(shared_data / KIT_TREE)
    con = index.annotations_database(tree, index.load_annotations(csv_path, tree))
    yield {"closure": closure, "csv": csv_path, "con": con, "tree": tree}
    con.close()


def _under(closure: dict[str, set[str]], path: str) -> set[str]:
    return {m for m, nodes in closure.items() if path in nodes}


WALK, RUN = "motion/locomotion/bipedal/walk", "motion/locomotion/bipedal/run"
SLOW, SPEED_MEDIUM = "modalities/speed/slow", "modalities/speed/medium"
QUERIES = [
    ("locomotion/bipedal", lambda u, a: u("motion/locomotion/bipedal")),
    ("run OR (walk AND NOT slow)", lambda u, a: u(RUN) | (u(WALK) - u(SLOW))),
    ("run OR walk AND NOT slow", lambda u, a: u(RUN) | (u(WALK) - u(SLOW))),
    ("(run OR walk) AND NOT slow", lambda u, a: (u(RUN) | u(WALK)) - u(SLOW)),
    (
        "turn AND (direction/left OR direction/right) AND NOT speed/medium",
        lambda u, a: (
            (
                u("modalities/direction/turn")
                & (u("modalities/direction/left") | u("modalities/direction/right"))
            )
            - u(SPEED_MEDIUM)
        ),
    ),
    (
        '"play an instrument" OR sport/kick OR "jumping jack"',
        lambda u, a: (
            u("motion/manipulation/play an instrument")
            | u("motion/sport/kick")
            | u("motion/sport/jumping jack")
        ),
    ),
    (
        "motion/locomotion AND NOT locomotion/bipedal",
        lambda u, a: u("motion/locomotion") - u("motion/locomotion/bipedal"),
    ),
    ("NOT modalities", lambda u, a: a - u("modalities")),
    (
        "perturbation AND NOT (recovery OR origin/front) OR manipulation AND handedness",
        lambda u, a: (
            (
                u("modalities/perturbation")
                - (
                    u("modalities/perturbation/result/recovery")
                    | u("modalities/perturbation/origin/front")
                )
            )
            | (u("motion/manipulation") & u("modalities/handedness"))
        ),
    ),
    ("sport AND NOT sport", lambda u, a: set()),
]


@pytest.mark.parametrize(("text", "expected"), QUERIES, ids=[q for q, _ in QUERIES])
def test_kitml_queries_equal_brute_force(kit, text: str, expected) -> None:
    closure = kit["closure"]
    want = expected(lambda p: _under(closure, p), set(closure))
    got = motion_ids(kit["con"], text, kit["tree"], facets=False)
    assert got == sorted(want)
    assert len(closure) == 281


def test_paper_example_tripping_downstairs_walk(kit) -> None:
    """locomotion/bipedal finds the walk down the stairs on which the subject tripped."""
    found = motion_ids(kit["con"], "locomotion/bipedal", kit["tree"], facets=False)
    assert TRIP in found and found == sorted(_under(kit["closure"], "motion/locomotion/bipedal"))
    assert motion_ids(kit["con"], '"go downstairs" AND failing', kit["tree"]) == [TRIP]


def test_cli_on_annotations_without_a_database(kit, shared_data: Path, capsys) -> None:
    """The command on the KIT CSV as it is (id and tag columns named) and the KIT JSON tree."""
    options = [
        "--annotations",
        str(shared_data / KIT_CSV),
        "--tree",
        str(shared_data / KIT_TREE),
        "--id-column",
        "kitml_id",
        "--tags-column",
        "motion_description_paths",
    ]
    closure = kit["closure"]
    want = (_under(closure, RUN) | (_under(closure, WALK) - _under(closure, SLOW))) - {TRIP}
    assert main(["query", "run OR (walk AND NOT slow)", *options, "--json"]) == 0
    records = json.loads(capsys.readouterr().out)
    assert [r["motion_id"] for r in records] == sorted(want)
    assert all(WALK in r["tags"] or RUN in r["tags"] for r in records)
    assert main(["query", "run OR (walk AND NOT slow)", *options, "--csv"]) == 0
    rows = list(csv.DictReader(capsys.readouterr().out.splitlines()))
    assert [r["motion_id"] for r in rows] == sorted(want)
    assert main(["query", "walk AND sex:female", *options]) == 2
    assert "column 10: facet 'sex' needs the database" in capsys.readouterr().err
