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

Facets (names case-insensitive; text values compared as tags are, by :func:`fold`: Unicode
case folding, whitespace collapsed; numbers are ``-?[0-9]+(.[0-9]+)?``):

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

Limits. A query is at most :data:`MAX_QUERY_LENGTH` (100,000) characters, nests at most
:data:`MAX_DEPTH` (32) levels, where each ``(`` and each ``NOT`` opens a level (``NOT (walk)``
is 2 levels, ``walk OR run OR ...`` 0, however long), and tests at most :data:`MAX_FACETS`
(100) different facets (``has:`` is not counted; a facet repeated with the same value, up to
case, counts once; each costs the database a pass over its table). It may not contain
control characters (Unicode category Cc, except tab, line feed, vertical tab, form feed and
carriage return, which are whitespace), invisible format characters (Cf: bidirectional marks
and overrides such as U+200F and U+202E, zero-width spaces, U+FEFF) or lone surrogates (Cs).
Within these limits any query is evaluated (a flat chain of 12,000 terms as well); beyond them
it is an error.

Errors (:class:`QueryError`) carry ``position``, the 0-based offset (in characters, i.e. code
points) of the offending token in the query, its ``length``, and for tags the ``candidates``
or ``suggestions`` of the tree; the message shows the query with the token underlined (a
window of the query around it when the query is long; whitespace shown as spaces and
forbidden characters as U+FFFD). Every failure of a query, whether in parsing, resolving or
evaluating it against the index, is a QueryError.

Compilation. :func:`compile_query` turns a query into one parameterised DuckDB statement over
the index's search tables (built by :mod:`motiondb.db.index`; :mod:`motiondb.db.search` runs
the statement). Sets of motions are bitmap pages (:mod:`motiondb.db.pages`): ``search_pages``
has a row per page of 64 motion keys, each set a ``UBIGINT`` with a bit per motion. A tag is
the page's column ``tag_<n>`` for the node
at position ``n`` of the tree (the motions tagged with the node or a node below it, computed
when the index is built), ``has:`` its column ``has_<value>``; the other facets are aggregated
from their search table, one joined subquery per table with a column
``bit_or(1::UBIGINT << ...) FILTER (WHERE <predicate>)`` per distinct facet. AND, OR and NOT
are ``&``, ``|`` and ``~`` (masked with the page's ``all_bits``), so ``SELECT u.page, <bits>
FROM search_pages u ...`` is exactly the set algebra above, a page at a time. Chains
of AND and OR are flattened, their repeated operands dropped and the rest combined as a
balanced tree, and ``NOT NOT x`` is ``x``, so the SQL expression nests about
``MAX_DEPTH * (2 + log2(terms))`` levels at most, well within DuckDB's limit of 1000.
Every value from the query is a bound ``?`` parameter; only the tree's own structure (which
column a node's bitmap is in) and constants of the index layout shape the SQL text.
"""

from __future__ import annotations

import difflib
import re
import unicodedata
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

from motiondb.db.pages import bits_sql, page_sql
from motiondb.errors import InputError
from motiondb.taxonomy import TaxonomyError, Tree

__all__ = [
    "FACETS",
    "MAX_DEPTH",
    "MAX_FACETS",
    "MAX_QUERY_LENGTH",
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
    "fold",
    "parse",
    "tokenize",
]

MAX_QUERY_LENGTH = 100_000
"""Longest query, in characters."""
MAX_DEPTH = 32
"""Deepest nesting of a query: each ``(`` and each ``NOT`` opens a level."""
MAX_FACETS = 100
"""Most distinct facet tests in a query (``has:`` not counted; repeats count once)."""

KEYWORDS = ("AND", "OR", "NOT")
_OPERATORS = ("<=", ">=", "<", ">", "=", ":")
_FACET_CHARS = re.compile(r"[:<>=]")
_NUMBER = re.compile(r"-?[0-9]+(?:\.[0-9]+)?")
_TOKEN = re.compile(r'\s+|[()"]|[^\s()"]+')
"""Whitespace, a parenthesis or quote, or a word (the text up to the next of these)."""
_UNUSUAL = re.compile(r"[^\t-\r -~]")
"""Characters that need a look at their Unicode category (all but printable ASCII and \\t-\\r)."""
_FORBIDDEN = {
    "Cc": "a control character",
    "Cf": "an invisible format character",
    "Cs": "a lone surrogate",
}
_CONTEXT = 60
"""Characters of the query shown on each side of the marked term in an error message."""
_CUT = 40
"""Longest text of the query quoted in an error message's problem."""


def fold(text: str) -> str:
    """The form text is compared in: whitespace runs collapsed, Unicode case-folded (as tags)."""
    return " ".join(text.split()).casefold()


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
        shown, underline = _marked(query, position, self.length)
        super().__init__(
            "query", f"{problem}\n  {shown}\n  {underline}", field=f"column {position + 1}"
        )
        self.short = problem


def _cut(text: str) -> str:
    """``text`` for a message: at most :data:`_CUT` characters, ``…`` marking a cut."""
    return text if len(text) <= _CUT else text[: _CUT - 1] + "\u2026"


def _shown(text: str) -> str:
    """``text`` quoted for a message (cut as :func:`_cut`)."""
    return repr(_cut(text))


def _marked(query: str, position: int, length: int) -> tuple[str, str]:
    """The query (a window of it around the term, when long) and a line of ``^`` under the term.

    One character of display per character of the query: whitespace as a space, forbidden
    characters as U+FFFD, so that the marks line up and nothing reorders or hides the text.
    """
    start = max(0, position - _CONTEXT)
    end = min(len(query), position + min(length, _CONTEXT) + _CONTEXT)
    text = "".join(
        " " if c.isspace() else "\ufffd" if unicodedata.category(c) in _FORBIDDEN else c
        for c in query[start:end]
    )
    before = "\u2026" if start > 0 else ""
    after = "\u2026" if end < len(query) else ""
    marks = max(1, min(length, end - position))
    return before + text + after, " " * (len(before) + position - start) + "^" * marks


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
    """Split a query into tokens.

    QueryError on a query longer than :data:`MAX_QUERY_LENGTH`, a forbidden character (see the
    module docstring) and an unterminated or empty quoted string.
    """
    if len(query) > MAX_QUERY_LENGTH:
        raise QueryError(
            query,
            MAX_QUERY_LENGTH,
            f"the query is {len(query):,} characters long; the limit is {MAX_QUERY_LENGTH:,}",
            length=len(query) - MAX_QUERY_LENGTH,
        )
    for unusual in _UNUSUAL.finditer(query):
        char = unusual.group()
        kind = _FORBIDDEN.get(unicodedata.category(char))
        if kind is not None:
            name = unicodedata.name(char, "")
            raise QueryError(
                query,
                unusual.start(),
                f"the query contains {kind}, U+{ord(char):04X}{f' ({name})' if name else ''}: "
                "delete it",
            )
    tokens: list[Token] = []
    i = 0
    while (found := _TOKEN.match(query, i)) is not None:
        text, start, i = found.group(), found.start(), found.end()
        if text[0].isspace():
            continue
        if text in ("(", ")"):
            token = Token(text, text, start, 1)
        elif text == '"':
            quoted, end = _quoted(query, start)
            token = Token("TAG", quoted, start, end - start, quoted=True)
        else:
            token = _word(query, start, i)
        tokens.append(token)
        i = token.position + token.length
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
    """Recursive descent over the token list, one method per grammar rule; ``depth`` counts the
    open levels (``(`` and ``NOT``), bounded by :data:`MAX_DEPTH` (and so is the recursion)."""

    def __init__(self, query: str, tokens: list[Token], tree: Tree, facets: bool) -> None:
        self.query, self.tokens, self.tree, self.facets = query, tokens, tree, facets
        self.at = 0
        self.depth = 0
        self.facet_keys: set[tuple[str, str, tuple[Any, ...]]] = set()
        self.resolved: dict[str, str] = {}  # tag text -> node id, for terms written again

    def open_level(self, token: Token) -> None:
        """Enter the level that ``token`` opens; QueryError beyond :data:`MAX_DEPTH`."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.fail(
                token,
                f"the query nests more than {MAX_DEPTH} levels deep (each '(' and each NOT "
                "opens one): simplify it",
            )

    def peek(self) -> Token | None:
        return self.tokens[self.at] if self.at < len(self.tokens) else None

    def fail(self, token: Token, problem: str, **extra: Any) -> QueryError:
        return QueryError(self.query, token.position, problem, length=token.length, **extra)

    def unexpected(self, token: Token) -> None:
        if token.kind == ")":
            raise self.fail(token, "unmatched ')'")
        raise self.fail(
            token,
            f"expected AND or OR before {_shown(token.text)}: "
            "two terms need an operator between them",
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
            self.open_level(token)
            self.at += 1
            operand = self.not_expr()
            self.depth -= 1
            return Not(operand)
        return self.primary()

    def primary(self) -> Expr:
        token = self.peek()
        if token is None:
            last = self.tokens[-1]
            raise QueryError(
                self.query,
                last.position,
                f"the query ends after {_shown(last.text)}: expected a tag, a facet or '('",
                length=last.length,
            )
        if token.kind in ("AND", "OR", ")"):
            raise self.fail(token, f"expected a tag, a facet or '(' but found {_shown(token.text)}")
        self.at += 1
        if token.kind == "(":
            self.open_level(token)
            inner = self.or_expr()
            close = self.peek()
            if close is None:
                raise self.fail(token, "'(' is never closed: add ')'")
            if close.kind != ")":
                self.unexpected(close)
            self.at += 1
            self.depth -= 1
            return inner
        if token.kind == "FACET":
            return self.counted(token, self.facet(token))
        return self.tag(token)

    def tag(self, token: Token) -> Tag:
        node_id = self.resolved.get(token.text)
        if node_id is not None:
            return Tag(node_id, token.text, token.position)
        try:
            node_id = self.resolved[token.text] = self.tree.resolve(token.text)
        except TaxonomyError as exc:
            if exc.candidates:
                problem = (
                    f"tag {_shown(token.text)} is ambiguous: it matches "
                    f"{', '.join(exc.candidates)}; write more of the path"
                )
            else:
                hint = f"; did you mean: {', '.join(exc.suggestions)}?" if exc.suggestions else ""
                problem = f"unknown tag {_shown(token.text)}{hint}"
            raise self.fail(
                token, problem, candidates=exc.candidates, suggestions=exc.suggestions
            ) from None
        return Tag(node_id, token.text, token.position)

    def counted(self, token: Token, facet: Facet) -> Facet:
        """``facet``, counted against :data:`MAX_FACETS`."""
        if facet.name != "has":
            self.facet_keys.add(_facet_key(facet))
            if len(self.facet_keys) > MAX_FACETS:
                raise self.fail(
                    token,
                    f"the query tests more than {MAX_FACETS} different facets (a facet repeated "
                    "with the same value counts once): split it",
                )
        return facet

    def facet(self, token: Token) -> Facet:
        assert token.facet is not None
        name, operator, value, value_at = token.facet
        spec = FACETS.get(name)
        if spec is None:
            close = difflib.get_close_matches(name, list(FACETS), n=3, cutoff=0.5)
            hint = f"did you mean: {', '.join(close)}? " if close else ""
            raise self.fail(
                token,
                f"unknown facet {_shown(name)}: {hint}facets are {', '.join(FACETS)}; "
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
            chosen = fold(value)
            if chosen not in spec.choices:
                close = difflib.get_close_matches(chosen, spec.choices, n=1, cutoff=0.5)
                hint = f"did you mean {close[0]}? " if close else ""
                raise self.fail(
                    value_token,
                    f"{_shown(f'{name}:{value}')} is not a value of {name!r}: {hint}"
                    f"use one of {', '.join(spec.choices)}",
                )
            return Facet(name, "=", (chosen,), token.position)
        if name == "object" and fold(value) == "any":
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
                    f"facet {spec.name!r} needs a number{unit}, got {_shown(text)} "
                    f"(e.g. {example})",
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
            raise self.fail(value_token, f"empty range: {_cut(low)} is greater than {_cut(high)}")
        return "between", (lo, hi)


# --- compiler -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class CompiledQuery:
    """Parameterised SQL of a query's matches as bitmap pages, its parameters and parse tree.

    The statement yields ``(page, bits)`` for every page of ``search_pages``, in no particular
    order: bit ``i`` of ``bits`` (a ``UBIGINT``, value ``1 << i``, ``i`` below
    :data:`~motiondb.db.pages.PAGE_BITS`) is set when the motion with
    ``motion_key = page * PAGE_BITS + i`` matches. ``query`` is the text it was compiled from.
    """

    sql: str
    params: tuple[Any, ...]
    expr: Expr
    query: str = ""


def compile_query(query: str, tree: Tree, *, facets: bool = True) -> CompiledQuery:
    """Parse ``query`` and compile it to one DuckDB statement over the search tables.

    A tag's column is numbered by the node's position in ``tree.nodes``: compile with the tree
    the index was built from (:func:`motiondb.db.index.index_tree`).
    """
    expr = parse(query, tree, facets=facets)
    terms = _Terms({node.id: k for k, node in enumerate(tree.nodes)})
    bits = terms.bits(expr)
    joins, params = terms.joins()
    sql = f"SELECT u.page, {bits} AS bits\nFROM search_pages AS u{joins}"
    return CompiledQuery(sql, params, expr, query)


_SCOPES = {
    "motion": ("search_motions", "m"),
    "subject": ("search_subjects", "s"),
    "object": ("search_objects", "o"),
}
"""Search table and its alias, by facet scope."""


@dataclass
class _Terms:
    """Bitmap SQL of a query's leaves: tags and ``has:`` as columns of ``search_pages u``, the
    other facets as columns ``f_<scope>.b<n>`` of one joined subquery per search table."""

    keys: dict[str, int]
    columns: dict[tuple[str, str, tuple[Any, ...]], str] = field(default_factory=dict)
    predicates: dict[str, list[tuple[str, list[Any]]]] = field(default_factory=dict)

    def bits(self, expr: Expr) -> str:
        if isinstance(expr, Tag):
            return f"u.tag_{self.keys[expr.node_id]}"
        if isinstance(expr, Facet) and expr.name == "has":
            return f"u.has_{expr.values[0]}"  # a choice of FACETS, not the query's text
        if isinstance(expr, Facet):
            return f"coalesce({self.column(expr)}, u.no_bits)"
        if isinstance(expr, Not):
            if isinstance(expr.operand, Not):  # every set is within all_bits: ~~x is x
                return self.bits(expr.operand.operand)
            return f"(u.all_bits & ~{self.bits(expr.operand)})"
        parts = list(dict.fromkeys(self.bits(e) for e in _flat(expr)))
        return _balanced(parts, " & " if isinstance(expr, And) else " | ")

    def column(self, facet: Facet) -> str:
        """The column of a facet's bitmap; a facet repeated (up to case) shares one."""
        spec = FACETS[facet.name]
        key = _facet_key(facet)
        if key not in self.columns:
            predicates = self.predicates.setdefault(spec.scope, [])
            self.columns[key] = f"f_{spec.scope}.b{len(predicates)}"
            predicates.append(_predicate(spec, facet.operator, key[2]))
        return self.columns[key]

    def joins(self) -> tuple[str, tuple[Any, ...]]:
        """The joined subqueries of the facets and their parameters, in order."""
        sql: list[str] = []
        params: list[Any] = []
        for scope, predicates in self.predicates.items():
            table, alias = _SCOPES[scope]
            key = f"{alias}.motion_key"
            columns = ", ".join(
                f"{bits_sql(key)} FILTER (WHERE {where}) AS b{n}"
                for n, (where, _) in enumerate(predicates)
            )
            sql.append(
                f"\nLEFT JOIN (SELECT {page_sql(key)} AS page, {columns} "
                f"FROM {table} AS {alias} GROUP BY page) AS f_{scope} ON f_{scope}.page = u.page"
            )
            params.extend(value for _, values in predicates for value in values)
        return "".join(sql), tuple(params)


def _facet_key(facet: Facet) -> tuple[str, str, tuple[Any, ...]]:
    """What makes two facets the same test: name, operator and values (text folded)."""
    values = tuple(fold(v) if isinstance(v, str) else v for v in facet.values)
    return facet.name, facet.operator, values


def _flat(expr: And | Or) -> Iterator[Expr]:
    """The operands of an AND (OR), with those of AND (OR) operands taken in their place."""
    for operand in expr.operands:
        if type(operand) is type(expr):
            yield from _flat(operand)
        else:
            yield operand


def _balanced(parts: list[str], joiner: str) -> str:
    """``parts`` joined by an associative operator as a balanced tree (depth log2 of n)."""
    if len(parts) == 1:
        return parts[0]
    middle = len(parts) // 2
    return f"({_balanced(parts[:middle], joiner)}{joiner}{_balanced(parts[middle:], joiner)})"


def _predicate(spec: FacetSpec, operator: str, values: tuple[Any, ...]) -> tuple[str, list[Any]]:
    """The condition on a search table's row for a facet (text values folded) and its values."""
    alias = _SCOPES[spec.scope][1]
    if operator == "any":
        return "true", []
    if spec.kind == "number":
        column = f"{alias}.{spec.columns[0]}"
        if operator == "between":
            return f"{column} BETWEEN ?::DOUBLE AND ?::DOUBLE", list(values)
        return f"{column} {operator} ?::DOUBLE", list(values)
    return " OR ".join(f"{alias}.{c} = ?" for c in spec.columns), list(values) * len(spec.columns)
