"""`motiondb query "…"`: search motions by tags and facets (see motiondb.db.query for the
language, motiondb.db.search for running it)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from motiondb.errors import InputError

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_INDEX = Path("results") / "index" / "motiondb.duckdb"  # motiondb.db.index.DEFAULT_INDEX


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `query`."""
    parser.description = (
        'Search motions, e.g. "run OR (walk AND NOT slow)", "locomotion/bipedal '
        'AND sex:female AND height>=1.7", "object:cup OR has:imu". Tags match their whole '
        "subtree; facets: sex, age, height (m), mass (kg), subjects, object, has "
        "(video|force|imu), institution, project, duration (s), error (m). Bad queries exit "
        "with status 2 and point at the problem."
    )
    parser.add_argument("query", help="the query (quote it for the shell)")
    parser.add_argument(
        "--db",
        type=Path,
        default=DEFAULT_INDEX,
        help=f"index file (default {DEFAULT_INDEX})",
    )
    parser.add_argument(
        "--annotations",
        type=Path,
        metavar="FILE.csv",
        help="query this annotation table instead of an index (tags only)",
    )
    parser.add_argument(
        "--tree",
        type=Path,
        metavar="FILE",
        help="tree for --annotations: project YAML or KIT JSON (default: the project's tree)",
    )
    parser.add_argument(
        "--id-column",
        default="motion_id",
        help="--annotations column of motion ids (default motion_id)",
    )
    parser.add_argument(
        "--tags-column",
        default="tags",
        help="--annotations column of tags, ';'-separated (default tags)",
    )
    output = parser.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print the motions as JSON")
    output.add_argument("--csv", action="store_true", help="print the motions as CSV")
    output.add_argument(
        "--sql",
        action="store_true",
        help="print the generated SQL and its parameters instead of running it",
    )
    parser.set_defaults(run=_run)


def _run(args: argparse.Namespace) -> int:
    from motiondb.db import index
    from motiondb.db.query import compile_query
    from motiondb.db.search import search
    from motiondb.taxonomy import load_tree

    if args.annotations is None:
        if args.tree is not None:
            raise InputError(args.tree, "--tree goes with --annotations (an index has its tree)")
        con = index.connect(args.db)
    else:
        tree = load_tree(args.tree)
        pairs = index.load_annotations(
            args.annotations, tree, id_column=args.id_column, tags_column=args.tags_column
        )
        con = index.annotations_database(tree, pairs)
    with con:
        tree = index.index_tree(con)
        if args.sql:
            compiled = compile_query(args.query, tree, facets=index.has_facets(con))
            print(compiled.sql)
            print("-- parameters: " + json.dumps(list(compiled.params)))
            return 0
        frame = search(con, args.query, tree=tree)
    print(render(frame, "json" if args.json else "csv" if args.csv else "table"))
    return 0


def render(frame: pd.DataFrame, form: str) -> str:
    """The matching motions as JSON records, CSV (tags joined by ';') or a plain-text table."""
    frame = frame.assign(tags=[list(tags) for tags in frame["tags"]])
    if form == "json":
        return json.dumps(json.loads(frame.to_json(orient="records")), indent=1)
    if form == "csv":
        flat = frame.assign(tags=[";".join(tags) for tags in frame["tags"]])
        return flat.to_csv(index=False, lineterminator="\n").rstrip("\n")
    width = max([len("motion_id"), *map(len, frame["motion_id"])])
    timed = "duration_s" in frame and frame["duration_s"].notna().any()
    header = f"{'motion_id':<{width}}  " + ("duration_s  " if timed else "") + "tags"
    lines = [header]
    for row in frame.itertuples(index=False):
        duration = f"{row.duration_s:>10.2f}  " if timed else ""
        lines.append(f"{row.motion_id:<{width}}  {duration}{', '.join(row.tags)}")
    lines.append(f"{len(frame)} motion{'s' if len(frame) != 1 else ''}")
    return "\n".join(lines)
