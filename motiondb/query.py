"""The boolean motion query language: tokenizer, parser with error positions, SQL compiler.

A query selects motions by the nodes of the motion description tree they are tagged with and by
facets of their subjects, objects, files and fit. This docstring is the language's reference;
the static site implements the same rules in JavaScript.

Grammar (EBNF; keywords are case-insensitive)::

    query   = or EOF
    or      = and { "OR" and }
    and     = not { "AND" not }
    not     = "NOT" not | primary
    primary = "(" or ")" | FACET | TAG

Precedence NOT > AND > OR, so ``run OR walk AND NOT slow`` is ``run OR (walk AND (NOT slow))``.
Two operands next to each other without an operator (``walk run``, ``walk (run)``) are an error.

Tokens (scanned left to right; whitespace separates tokens and is otherwise ignored):

- ``(`` and ``)`` are always tokens of their own, also next to a word: ``(walk)``.
- A quoted string ``"..."`` runs to the next ``"`` (no escapes, may not be empty) and is always a
  TAG, whatever it contains: ``"go downstairs"``, ``"and"``, ``"motion/sport/play tennis"``.
- A word is a maximal run of characters other than whitespace, ``(``, ``)`` and ``"``.
  ``AND``, ``OR``, ``NOT`` in any case are keywords. A word containing ``:``, ``<``, ``>`` or
  ``=`` is a FACET: the name is the part before the first of these characters, the operator is
  the longest of ``<=``, ``>=``, ``<``, ``>``, ``=``, ``:`` there, and the value the rest. A
  facet word ending in ``:`` and directly followed by a quoted string takes the string as its
  value: ``project:"Basic Walking"``. Any other word is a TAG.

Tags. The text of a TAG is resolved against the tree with ``Tree.resolve``
(:mod:`motiondb.taxonomy`): case-insensitive, whitespace collapsed; a full path
(``motion/locomotion/bipedal/walk``) always wins; otherwise a path suffix (``bipedal/walk``,
``speed/slow``) or a label (``walk``) must name exactly one node, nodes matched through labels
alone beating nodes matched through synonyms; a leading ``/`` anchors the term at a root. An
ambiguous term is an error listing the candidate paths, an unknown one an error with
suggestions. A tag matches a motion tagged with that node or any node below it, so
``locomotion/bipedal`` finds walks, runs and jumps.

Facets (names case-insensitive; text values compared case-insensitively; numbers are
``-?[0-9]+(.[0-9]+)?``):

========== ================ ===============================================================
facet      values           matches a motion ...
========== ================ ===============================================================
sex        female, male,    with a subject of that sex
           other, unknown
age        number, years    with a subject whose age compares true
height     number, m        with a subject whose body height compares true
mass       number, kg       with a subject whose body mass compares true
subjects   number           whose number of subjects compares true
object     id or label,     with that object (id or label), or with any object (``any``)
           or ``any``
has        video, force,    with a video / force data (plates or sensor) / IMU channels
           imu
institution id or name      recorded by that institution
project    id or name       of that project
duration   number, s        whose capture duration compares true
error      number, m        whose fit error compares true: the largest over its subjects of
                            the mean marker error (``fit_summary.mean_error_m``)
========== ================ ===============================================================

Number facets take an operator and a number (``height>=1.8``, ``mass<70``, ``age=25``), or
``:`` with a number (equality) or an inclusive range ``LO..HI`` with either end left out but
not both (``age:20..30``, ``duration:10..``). Text facets take only ``:`` (``sex:female``,
``object:cup``). Subject facets are tested subject by subject, each on its own:
``sex:female AND age>30`` matches a motion with a female subject and a subject over 30, who
may be two people. A motion whose value is missing (no fit, unknown age) never matches the
facet, and so matches its ``NOT``. Unknown facet names and values are errors with suggestions.

Errors (:class:`QueryError`) carry ``position``, the 0-based offset (in characters, i.e. code
points) of the offending token in the query, its ``length``, and for tags the ``candidates``
or ``suggestions`` of the tree; the message shows the query with the token underlined.

Compilation. :func:`compile_query` turns a query into one parameterised DuckDB statement over
the index's search tables (:mod:`motiondb.index`). Motions are numbered by ``motion_key`` (their
rank by id) and cut into pages of :data:`PAGE_BITS`: ``search_pages`` has a row per page, and a
set of motions is a bitmap per page, a DuckDB ``BIT`` string whose bit ``k % PAGE_BITS`` on page
``k // PAGE_BITS`` stands for motion ``k``. A tag is the page's column ``tag_<n>`` for the node
at position ``n`` of the tree (the motions tagged with the node or a node below it, computed
when the index is built), ``has:`` its column ``has_<value>``; any other facet is aggregated
with ``bitstring_agg`` from the rows of its search table that its predicate selects, and joined
by page. AND, OR and NOT are ``&``, ``|`` and ``~`` (masked with the page's ``all_bits``), so
``SELECT u.page, <bits> FROM search_pages u ... ORDER BY u.page`` is exactly the set algebra
above, a page at a time. :func:`motion_ids` and :func:`search` expand the bits into motion keys
and fetch only the matching rows. Every value from the query is a bound ``?`` parameter; only
the tree's own structure (which column a node's bitmap is in) and constants of the index layout
shape the SQL text.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa

from motiondb.errors import InputError
from motiondb.taxonomy import TaxonomyError, Tree

if TYPE_CHECKING:
    import duckdb
    import pandas as pd

__all__ = [
    "FACETS",
    "And",
    "CompiledQuery",
    "Facet",
    "FacetSpec",
    "Not",
    "Or",
    "QueryError",
    "Tag",
    "Token",
    "compile_query",
    "matching_keys",
    "motion_ids",
    "parse",
    "search",
    "tokenize",
]

PAGE_BITS = 16384
"""Motions per page of the search bitmaps (2 KiB ``BIT`` strings, stored inline by DuckDB)."""

KEYWORDS = ("AND", "OR", "NOT")
_OPERATORS = ("<=", ">=", "<", ">", "=", ":")
_FACET_CHARS = re.compile(r"[:<>=]")
_NUMBER = re.compile(r"-?[0-9]+(?:\.[0-9]+)?")
_SPECIAL = set('()"')


class QueryError(InputError):
    """A query cannot be parsed or compiled; ``position`` is the 0-based offset of the problem."""

    def __init__(
        self,
        query: str,
        position: int,
        problem: str,
        *,
        length: int = 1,
        candidates: Sequence[str] = (),
        suggestions: Sequence[str] = (),
    ) -> None:
        self.query = query
        self.position = position
        self.length = max(1, length)
        self.candidates = tuple(candidates)
        self.suggestions = tuple(suggestions)
        underline = " " * position + "^" * self.length
        super().__init__(
            "query", f"{problem}\n  {query}\n  {underline}", field=f"column {position + 1}"
        )
        self.short = problem


# --- tokens -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Token:
    """A token: kind (``(``, ``)``, ``AND``, ``OR``, ``NOT``, ``TAG``, ``FACET``), text, place."""

    kind: str
    text: str
    position: int
    length: int
    quoted: bool = False
    facet: tuple[str, str, str, int] | None = None  # name, operator, value, value position


def tokenize(query: str) -> list[Token]:
    """Split a query into tokens; QueryError on an unterminated or empty quoted string."""
    tokens: list[Token] = []
    i, n = 0, len(query)
    while i < n:
        char = query[i]
        if char.isspace():
            i += 1
        elif char in "()":
            tokens.append(Token(char, char, i, 1))
            i += 1
        elif char == '"':
            text, end = _quoted(query, i)
            tokens.append(Token("TAG", text, i, end - i, quoted=True))
            i = end
        else:
            start = i
            while i < n and not query[i].isspace() and query[i] not in _SPECIAL:
                i += 1
            tokens.append(_word(query, start, i))
            i = tokens[-1].position + tokens[-1].length
    return tokens


def _quoted(query: str, start: int) -> tuple[str, int]:
    """Text of the quoted string opening at ``start`` and the offset just after it."""
    close = query.find('"', start + 1)
    if close < 0:
        raise QueryError(query, start, 'unterminated quoted string: add the closing "')
    if not query[start + 1 : close].strip():
        raise QueryError(query, start, "empty quoted string", length=close - start + 1)
    return query[start + 1 : close], close + 1


def _word(query: str, start: int, end: int) -> Token:
    text = query[start:end]
    if text.upper() in KEYWORDS:
        return Token(text.upper(), text, start, end - start)
    found = _FACET_CHARS.search(text)
    if found is None:
        return Token("TAG", text, start, end - start)
    name = text[: found.start()]
    rest = text[found.start() :]
    operator = next(op for op in _OPERATORS if rest.startswith(op))
    value = rest[len(operator) :]
    value_at = start + found.start() + len(operator)
    if operator == ":" and not value and end < len(query) and query[end] == '"':
        value, end = _quoted(query, end)
        value_at += 1
    facet = (name.lower(), operator, value, value_at)
    return Token("FACET", query[start:end], start, end - start, facet=facet)


# --- syntax tree --------------------------------------------------------------------------------


@dataclass(frozen=True)
class Tag:
    """Motions tagged with ``node_id`` or a node below it; ``text`` as written."""

    node_id: str
    text: str
    position: int


@dataclass(frozen=True)
class Facet:
    """A facet test: ``operator`` is one of ``= < <= > >= between any``; values as parsed."""

    name: str
    operator: str
    values: tuple[Any, ...]
    position: int


@dataclass(frozen=True)
class Not:
    operand: Expr


@dataclass(frozen=True)
class And:
    operands: tuple[Expr, ...]


@dataclass(frozen=True)
class Or:
    operands: tuple[Expr, ...]


Expr = Tag | Facet | Not | And | Or


@dataclass(frozen=True)
class FacetSpec:
    """A facet: value kind (number, text, choice), SQL column(s) and the table they are in."""

    name: str
    kind: str
    scope: str  # motion: search_motions m; subject: search_subjects s; object: search_objects o
    columns: tuple[str, ...]
    unit: str = ""
    choices: tuple[str, ...] = ()


FACETS: dict[str, FacetSpec] = {
    f.name: f
    for f in (
        FacetSpec(
            "sex", "choice", "subject", ("sex",), choices=("female", "male", "other", "unknown")
        ),
        FacetSpec("age", "number", "subject", ("age_years",), "years"),
        FacetSpec("height", "number", "subject", ("height_m",), "m"),
        FacetSpec("mass", "number", "subject", ("mass_kg",), "kg"),
        FacetSpec("subjects", "number", "motion", ("n_subjects",)),
        FacetSpec("object", "text", "object", ("object_id", "label")),
        FacetSpec("has", "choice", "motion", (), choices=("force", "imu", "video")),
        FacetSpec("institution", "text", "motion", ("institution_id", "institution_name")),
        FacetSpec("project", "text", "motion", ("project_id", "project_name")),
        FacetSpec("duration", "number", "motion", ("duration_s",), "s"),
        FacetSpec("error", "number", "motion", ("fit_error_m",), "m"),
    )
}
"""The facets of the language, by name (see the module docstring)."""


# --- parser -------------------------------------------------------------------------------------


def parse(query: str, tree: Tree, *, facets: bool = True) -> Expr:
    """Parse a query and resolve its tags against ``tree``; QueryError with a position on error.

    ``facets=False`` rejects facets (for tag-only data such as an annotation table).
    """
    if not isinstance(query, str):
        raise QueryError(str(query), 0, f"a query must be a string, got {type(query).__name__}")
    parser = _Parser(query, tokenize(query), tree, facets)
    if not parser.tokens:
        raise QueryError(query, 0, "empty query: write a tag, a facet or an expression")
    expr = parser.or_expr()
    if parser.at < len(parser.tokens):
        parser.unexpected(parser.tokens[parser.at])
    return expr


class _Parser:
    """Recursive descent over the token list, one method per grammar rule."""

    def __init__(self, query: str, tokens: list[Token], tree: Tree, facets: bool) -> None:
        self.query, self.tokens, self.tree, self.facets = query, tokens, tree, facets
        self.at = 0

    def peek(self) -> Token | None:
        return self.tokens[self.at] if self.at < len(self.tokens) else None

    def fail(self, token: Token, problem: str, **extra: Any) -> QueryError:
        return QueryError(self.query, token.position, problem, length=token.length, **extra)

    def unexpected(self, token: Token) -> None:
        if token.kind == ")":
            raise self.fail(token, "unmatched ')'")
        raise self.fail(
            token,
            f"expected AND or OR before {token.text!r}: two terms need an operator between them",
        )

    def or_expr(self) -> Expr:
        operands = [self.and_expr()]
        while (token := self.peek()) is not None and token.kind == "OR":
            self.at += 1
            operands.append(self.and_expr())
        return operands[0] if len(operands) == 1 else Or(tuple(operands))

    def and_expr(self) -> Expr:
        operands = [self.not_expr()]
        while (token := self.peek()) is not None and token.kind == "AND":
            self.at += 1
            operands.append(self.not_expr())
        return operands[0] if len(operands) == 1 else And(tuple(operands))

    def not_expr(self) -> Expr:
        token = self.peek()
        if token is not None and token.kind == "NOT":
            self.at += 1
            return Not(self.not_expr())
        return self.primary()

    def primary(self) -> Expr:
        token = self.peek()
        if token is None:
            last = self.tokens[-1]
            raise QueryError(
                self.query,
                last.position,
                f"the query ends after {last.text!r}: expected a tag, a facet or '('",
                length=last.length,
            )
        if token.kind in ("AND", "OR", ")"):
            raise self.fail(token, f"expected a tag, a facet or '(' but found {token.text!r}")
        self.at += 1
        if token.kind == "(":
            inner = self.or_expr()
            close = self.peek()
            if close is None:
                raise self.fail(token, "'(' is never closed: add ')'")
            if close.kind != ")":
                self.unexpected(close)
            self.at += 1
            return inner
        if token.kind == "FACET":
            return self.facet(token)
        return self.tag(token)

    def tag(self, token: Token) -> Tag:
        try:
            node_id = self.tree.resolve(token.text)
        except TaxonomyError as exc:
            if exc.candidates:
                problem = (
                    f"tag {token.text!r} is ambiguous: it matches {', '.join(exc.candidates)}; "
                    "write more of the path"
                )
            else:
                hint = f"; did you mean: {', '.join(exc.suggestions)}?" if exc.suggestions else ""
                problem = f"unknown tag {token.text!r}{hint}"
            raise self.fail(
                token, problem, candidates=exc.candidates, suggestions=exc.suggestions
            ) from None
        return Tag(node_id, token.text, token.position)

    def facet(self, token: Token) -> Facet:
        assert token.facet is not None
        name, operator, value, value_at = token.facet
        spec = FACETS.get(name)
        if spec is None:
            close = difflib.get_close_matches(name, list(FACETS), n=3, cutoff=0.5)
            hint = f"did you mean: {', '.join(close)}? " if close else ""
            raise self.fail(
                token,
                f"unknown facet {name!r}: {hint}facets are {', '.join(FACETS)}; "
                'quote a tag that contains ":<>=", e.g. "a:b"',
                suggestions=close,
            )
        if not self.facets:
            raise self.fail(token, f"facet {name!r} needs the database; only tags can be used here")
        value_token = Token("VALUE", value, value_at, max(1, len(value)))
        if spec.kind == "number":
            op, values = self.number_value(spec, operator, value, value_token)
            return Facet(name, op, values, token.position)
        if operator != ":":
            raise self.fail(
                token, f"facet {name!r} takes ':' (e.g. {name}:value), not {operator!r}"
            )
        if not value.strip():
            raise self.fail(value_token, f"facet {name!r} needs a value after ':'")
        if spec.kind == "choice":
            chosen = value.strip().lower()
            if chosen not in spec.choices:
                close = difflib.get_close_matches(chosen, spec.choices, n=1, cutoff=0.5)
                hint = f"did you mean {close[0]}? " if close else ""
                raise self.fail(
                    value_token,
                    f"{name}:{value} is not a value of {name!r}: {hint}"
                    f"use one of {', '.join(spec.choices)}",
                )
            return Facet(name, "=", (chosen,), token.position)
        if name == "object" and value.strip().lower() == "any":
            return Facet(name, "any", (), token.position)
        return Facet(name, "=", (value.strip(),), token.position)

    def number_value(
        self, spec: FacetSpec, operator: str, value: str, value_token: Token
    ) -> tuple[str, tuple[float, ...]]:
        unit = f" (in {spec.unit})" if spec.unit else ""
        example = f"{spec.name}>=1.8" if spec.name == "height" else f"{spec.name}:20..30"

        def number(text: str, offset: int = 0) -> float:
            if not _NUMBER.fullmatch(text):
                shown = Token("VALUE", text, value_token.position + offset, max(1, len(text)))
                raise self.fail(
                    shown,
                    f"facet {spec.name!r} needs a number{unit}, got {text!r} (e.g. {example})",
                )
            return float(text)

        if operator != ":":
            return operator, (number(value),)
        if ".." not in value:
            return "=", (number(value),)
        low, high = value.split("..", 1)
        if not low and not high:
            raise self.fail(value_token, f"a range needs at least one end, e.g. {example}")
        if not low:
            return "<=", (number(high, 2),)
        if not high:
            return ">=", (number(low),)
        lo, hi = number(low), number(high, len(low) + 2)
        if lo > hi:
            raise self.fail(value_token, f"empty range: {low} is greater than {high}")
        return "between", (lo, hi)


# --- compiler -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class CompiledQuery:
    """Parameterised SQL of a query's matches as bitmap pages, its parameters and parse tree.

    The statement yields ``(page, bits)`` for every page of ``search_pages`` in order: bit ``i``
    of ``bits`` (a ``BIT`` string of :data:`PAGE_BITS`) is set when the motion with
    ``motion_key = page * PAGE_BITS + i`` matches.
    """

    sql: str
    params: tuple[Any, ...]
    expr: Expr


def compile_query(query: str, tree: Tree, *, facets: bool = True) -> CompiledQuery:
    """Parse ``query`` and compile it to one DuckDB statement over the search tables.

    A tag's column is numbered by the node's position in ``tree.nodes``: compile with the tree
    the index was built from (:func:`motiondb.index.index_tree`).
    """
    expr = parse(query, tree, facets=facets)
    terms = _Terms({node.id: k for k, node in enumerate(tree.nodes)})
    bits = terms.bits(expr)
    joins = "".join(
        f"\nLEFT JOIN ({sql}) AS {alias} ON {alias}.page = u.page" for alias, sql in terms.joins
    )
    sql = f"SELECT u.page, {bits} AS bits\nFROM search_pages AS u{joins}\nORDER BY u.page"
    return CompiledQuery(sql, tuple(terms.params), expr)


@dataclass
class _Terms:
    """Bitmap SQL of a query's leaves: tags as columns of ``search_pages u``, facets as joined
    subqueries ``f0``, ``f1``, ... (one per distinct facet) with their parameters in order."""

    keys: dict[str, int]
    joins: list[tuple[str, str]] = field(default_factory=list)
    params: list[Any] = field(default_factory=list)
    aliases: dict[Facet, str] = field(default_factory=dict)

    def bits(self, expr: Expr) -> str:
        if isinstance(expr, Tag):
            return f"u.tag_{self.keys[expr.node_id]}"
        if isinstance(expr, Facet) and expr.name == "has":
            return f"u.has_{expr.values[0]}"  # a choice of FACETS, not the query's text
        if isinstance(expr, Facet):
            return f"coalesce({self.alias(expr)}.bits, u.no_bits)"
        if isinstance(expr, Not):
            return f"(u.all_bits & ~{self.bits(expr.operand)})"
        joiner = " & " if isinstance(expr, And) else " | "
        return "(" + joiner.join(self.bits(e) for e in expr.operands) + ")"

    def alias(self, facet: Facet) -> str:
        key = replace(facet, position=0)
        if key not in self.aliases:
            sql, params = _facet_sql(facet)
            self.aliases[key] = f"f{len(self.joins)}"
            self.joins.append((self.aliases[key], sql))
            self.params.extend(params)
        return self.aliases[key]


def _facet_sql(facet: Facet) -> tuple[str, list[Any]]:
    """The bitmap pages of the motions a facet selects, and the statement's parameters."""
    spec = FACETS[facet.name]
    alias = {"motion": "m", "subject": "s", "object": "o"}[spec.scope]
    table = {"motion": "search_motions", "subject": "search_subjects", "object": "search_objects"}
    params: list[Any] = []
    if facet.operator == "any":
        predicate = "true"
    elif spec.kind == "number":
        column = f"{alias}.{spec.columns[0]}"
        between = facet.operator == "between"
        predicate = f"{column} BETWEEN ? AND ?" if between else f"{column} {facet.operator} ?"
        params.extend(facet.values)
    else:
        predicate = " OR ".join(f"lower({alias}.{c}) = lower(?)" for c in spec.columns)
        params.extend(facet.values * len(spec.columns))
    key = f"{alias}.motion_key"
    sql = (
        f"SELECT {key} // {PAGE_BITS} AS page, "
        f"bitstring_agg(({key} % {PAGE_BITS})::INTEGER, 0, {PAGE_BITS - 1}) AS bits "
        f"FROM {table[spec.scope]} AS {alias} WHERE {predicate} GROUP BY page"
    )
    return sql, params


# --- running ------------------------------------------------------------------------------------


_HITS = "_motiondb_hits"
"""Name under which the matching motion keys are registered on the connection."""


def matching_keys(con: duckdb.DuckDBPyConnection, compiled: CompiledQuery) -> np.ndarray:
    """The ``motion_key`` values (ascending, int32) of the motions a compiled query matches."""
    rows = con.execute(compiled.sql, compiled.params).fetchall()
    if not rows:
        return np.zeros(0, np.int32)
    flags = np.frombuffer("".join(bits for _, bits in rows).encode("ascii"), np.uint8)
    row, bit = np.divmod(np.flatnonzero(flags == ord("1")), PAGE_BITS)
    pages = np.array([page for page, _ in rows], np.int64)
    return (pages[row] * PAGE_BITS + bit).astype(np.int32)


@contextmanager
def _registered(con: duckdb.DuckDBPyConnection, keys: np.ndarray) -> Iterator[None]:
    """The keys as the table ``_motiondb_hits(motion_key)`` on ``con`` while in the block."""
    con.register(_HITS, pa.table({"motion_key": pa.array(keys, pa.int32())}))
    try:
        yield
    finally:
        con.unregister(_HITS)


def motion_ids(
    con: duckdb.DuckDBPyConnection, query: str, tree: Tree, *, facets: bool = True
) -> list[str]:
    """Ids of the motions matching ``query`` (sorted), on an open index connection."""
    keys = matching_keys(con, compile_query(query, tree, facets=facets))
    with _registered(con, keys):
        hits = con.sql(
            f"SELECT m.motion_key, m.motion_id FROM search_motions AS m SEMI JOIN {_HITS} AS h "
            "ON h.motion_key = m.motion_key"
        ).to_arrow_table()
    found, ids = hits.column("motion_key").to_numpy(), hits.column("motion_id")
    if np.any(found[1:] < found[:-1]):  # a join keeps no order; sorting here beats ORDER BY
        ids = ids.take(np.argsort(found, kind="stable"))
    return ids.to_pylist()


def search(
    db: str | Path | duckdb.DuckDBPyConnection, query: str, *, tree: Tree | None = None
) -> pd.DataFrame:
    """Rows of the ``motions`` table matching ``query``, sorted by id, with a ``tags`` column.

    ``db`` is an index file (opened read-only) or an open connection to one (or to the
    in-memory database of :func:`motiondb.index.annotations_database`). ``tags`` lists the full
    paths of each motion's own tags. The tree defaults to the one stored in the index.
    """
    from motiondb import index

    if isinstance(db, str | Path):
        with index.connect(db) as con:
            return search(con, query, tree=tree)
    tree = tree if tree is not None else index.index_tree(db)
    keys = matching_keys(db, compile_query(query, tree, facets=index.has_facets(db)))
    with _registered(db, keys):
        return db.sql(
            f"SELECT r.* EXCLUDE (motion_key) FROM search_rows AS r SEMI JOIN {_HITS} AS h "
            "ON h.motion_key = r.motion_key ORDER BY r.motion_key"
        ).df()
