"""The motion description tree: hierarchical tags with stable ids, loading, validation, resolution.

The tree lives in ``taxonomy/motion_description_tree.yaml`` (see ``taxonomy/README.md``); the KIT
database's JSON dump of its own tree can be read too. A node's *path* is the labels from its root
joined by ``/`` (``motion/locomotion/bipedal/walk``); annotations store node *ids*, which survive
renaming and moving nodes. :meth:`Tree.resolve` turns what a user writes (a path, a path suffix, a
label or a synonym) into an id.
"""

from __future__ import annotations

import difflib
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from motiondb.errors import InputError
from motiondb.resources import TAXONOMY_DIR

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "DEFAULT_TREE_PATH",
    "FORMAT",
    "FORMAT_VERSION",
    "Node",
    "TaxonomyError",
    "Tree",
    "load_tree",
    "parse_tree",
]

DEFAULT_TREE_PATH = TAXONOMY_DIR / "motion_description_tree.yaml"
FORMAT = "motiondb-motion-description-tree"
FORMAT_VERSION = 1

_ID_RE = re.compile(r"[a-z0-9]+(?:[-_][a-z0-9]+)*")
_ID_MAX_LEN = 64
_NODE_KEYS = {"id", "label", "parent", "description", "synonyms", "kit_id"}
_TOP_KEYS = {"format", "version", "retired_ids", "nodes"}
_MAX_SUGGESTIONS = 3


class TaxonomyError(InputError):
    """A tree file is invalid, or a term or id does not name exactly one node.

    ``node`` is the offending node id (when one is to blame), ``term`` the term being resolved,
    ``candidates`` the full paths an ambiguous term matches and ``suggestions`` the full paths of
    nodes close to an unknown term or id.
    """

    def __init__(
        self,
        path: str | Path | None,
        problem: str,
        *,
        node: str | None = None,
        term: str | None = None,
        field: str | None = None,
        candidates: Iterable[str] = (),
        suggestions: Iterable[str] = (),
    ) -> None:
        if field is None and node is not None:
            field = f"node {node!r}"
        elif field is None and term is not None:
            field = f"term {term!r}"
        super().__init__(path, problem, field=field)
        self.node = node
        self.term = term
        self.candidates: tuple[str, ...] = tuple(candidates)
        self.suggestions: tuple[str, ...] = tuple(suggestions)


@dataclass(frozen=True)
class Node:
    """One tag of the tree; ``parent`` is the parent's id (None for a root)."""

    id: str
    label: str
    parent: str | None = None
    description: str | None = None
    synonyms: tuple[str, ...] = ()
    kit_id: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.synonyms, str):
            object.__setattr__(self, "synonyms", (self.synonyms,))
        elif not isinstance(self.synonyms, tuple):
            object.__setattr__(self, "synonyms", tuple(self.synonyms))


@dataclass(frozen=True)
class _Index:
    """Lookup tables derived from a validated node set."""

    by_id: dict[str, Node]
    order: tuple[str, ...]
    children: dict[str | None, tuple[str, ...]]
    path: dict[str, str]
    depth: dict[str, int]
    by_path: dict[str, str]  # normalised full path -> id
    by_name: dict[str, tuple[tuple[str, bool], ...]]  # normalised label/synonym -> (id, is_label)


@dataclass(frozen=True)
class Tree:
    """A validated motion description tree.

    Constructing a Tree validates it (unique ids, existing parents, no cycles, unique paths) and
    puts ``nodes`` in a deterministic order: depth-first from the roots, siblings sorted by label
    (case-insensitive), then id. ``source`` names the file it came from, for error messages.
    """

    nodes: tuple[Node, ...]
    source: str | None = None
    retired_ids: tuple[str, ...] = ()
    _index: _Index = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.source is not None:
            object.__setattr__(self, "source", str(self.source))
        retired = tuple(sorted(set(self.retired_ids)))
        index = _build_index(tuple(self.nodes), self.source, retired)
        object.__setattr__(self, "retired_ids", retired)
        object.__setattr__(self, "nodes", tuple(index.by_id[i] for i in index.order))
        object.__setattr__(self, "_index", index)

    def __len__(self) -> int:
        return len(self.nodes)

    def __contains__(self, node_id: object) -> bool:
        return node_id in self._index.by_id

    @property
    def roots(self) -> tuple[str, ...]:
        """Ids of the root nodes, in node order."""
        return self._index.children[None]

    def node(self, node_id: str) -> Node:
        """The node with this id; TaxonomyError (with suggestions) when there is none."""
        try:
            return self._index.by_id[node_id]
        except (KeyError, TypeError):
            close = difflib.get_close_matches(str(node_id), list(self._index.order), n=3)
            hint = f"; did you mean: {', '.join(close)}?" if close else ""
            raise TaxonomyError(
                self.source,
                f"no node has id {node_id!r}{hint}",
                node=str(node_id),
                suggestions=[self._index.path[i] for i in close],
            ) from None

    def path(self, node_id: str) -> str:
        """Full path of a node: labels from its root joined by ``/``."""
        self.node(node_id)
        return self._index.path[node_id]

    def depth(self, node_id: str) -> int:
        """Number of edges between the node and its root (0 for a root)."""
        self.node(node_id)
        return self._index.depth[node_id]

    def children(self, node_id: str | None = None) -> tuple[str, ...]:
        """Ids of a node's direct children in node order; the roots when ``node_id`` is None."""
        if node_id is not None:
            self.node(node_id)
        return self._index.children.get(node_id, ())

    def ancestors(self, node_id: str) -> tuple[str, ...]:
        """Ids from the node's parent up to its root (empty for a root)."""
        chain: list[str] = []
        parent = self.node(node_id).parent
        while parent is not None:
            chain.append(parent)
            parent = self._index.by_id[parent].parent
        return tuple(chain)

    def descendants(self, node_id: str) -> tuple[str, ...]:
        """The node itself and everything below it, depth-first in node order."""
        self.node(node_id)
        out: list[str] = []
        stack = [node_id]
        while stack:
            current = stack.pop()
            out.append(current)
            stack.extend(reversed(self._index.children.get(current, ())))
        return tuple(out)

    def closure(self) -> list[tuple[str, str, int]]:
        """Transitive closure rows ``(ancestor_id, descendant_id, depth)``, depth 0 for self.

        Ordered by ancestor, then descendant, both in node order.
        """
        depth = self._index.depth
        return [
            (anc, desc, depth[desc] - depth[anc])
            for anc in self._index.order
            for desc in self.descendants(anc)
        ]

    def to_frame(self) -> pd.DataFrame:
        """One row per node in node order: node_id, label, parent_id, path, depth, description.

        Roots have a missing parent_id and nodes without a description a missing description.
        """
        import pandas as pd

        rows = [
            {
                "node_id": n.id,
                "label": n.label,
                "parent_id": n.parent,
                "path": self._index.path[n.id],
                "depth": self._index.depth[n.id],
                "description": n.description,
            }
            for n in self.nodes
        ]
        columns = ["node_id", "label", "parent_id", "path", "depth", "description"]
        frame = pd.DataFrame(rows, columns=columns)
        return frame.astype({"depth": "int64"})

    def resolve(self, term: str) -> str:
        """The id of the one node a term names.

        A term is a full path (``motion/locomotion/bipedal/walk``), a path suffix
        (``bipedal/walk``, ``speed/slow``) or a label; matching is case-insensitive and synonyms
        count as labels. A full path always wins; otherwise nodes matched through labels alone win
        over nodes matched through a synonym. A leading ``/`` anchors the term at a root.
        Raises TaxonomyError with ``candidates`` (ambiguous) or ``suggestions`` (unknown).
        """
        if not isinstance(term, str):
            raise TaxonomyError(
                self.source, f"a term must be a string, got {type(term).__name__}", term=repr(term)
            )
        anchored = term.strip().startswith("/")
        segments = [_norm(s) for s in term.split("/")]
        segments = [s for s in segments if s]
        if not segments:
            raise TaxonomyError(self.source, "empty term", term=term)

        exact = self._index.by_path.get("/".join(segments))
        if exact is not None:
            return exact

        matches = self._match_suffix(segments, anchored)
        by_label = [i for i, labels_only in matches if labels_only]
        chosen = by_label or [i for i, _ in matches]
        if len(chosen) == 1:
            return chosen[0]
        if chosen:
            paths = [self._index.path[i] for i in self._in_order(chosen)]
            raise TaxonomyError(
                self.source,
                f"ambiguous: matches {len(paths)} nodes: {', '.join(paths)}; "
                "write more of the path to pick one",
                term=term,
                candidates=paths,
            )
        suggestions = self._suggest(segments)
        hint = f"; did you mean: {', '.join(suggestions)}?" if suggestions else ""
        raise TaxonomyError(
            self.source,
            f"no node matches{hint}",
            term=term,
            suggestions=suggestions,
        )

    def _match_suffix(self, segments: list[str], anchored: bool) -> list[tuple[str, bool]]:
        """Nodes whose last len(segments) path steps match, with whether all matched by label."""
        index = self._index
        found: list[tuple[str, bool]] = []
        for node_id, is_label in index.by_name.get(segments[-1], ()):
            if anchored and index.depth[node_id] != len(segments) - 1:
                continue
            labels_only = is_label
            current = index.by_id[node_id].parent
            ok = True
            for segment in reversed(segments[:-1]):
                if current is None:
                    ok = False
                    break
                hit = _name_match(index.by_id[current], segment)
                if hit is None:
                    ok = False
                    break
                labels_only = labels_only and hit
                current = index.by_id[current].parent
            if ok:
                found.append((node_id, labels_only))
        return found

    def _suggest(self, segments: list[str]) -> list[str]:
        """Full paths of nodes close to an unknown term, best first.

        Nodes whose label or synonym is close to the term's last step come first (the user
        named the right tag at the wrong place, or misspelt it), ranked by how close their path
        is to the whole term; then nodes whose path or path suffix is close to the term.
        """
        index = self._index
        term = "/".join(segments)
        last = segments[-1]

        def close_path(node_id: str) -> float:
            steps = _norm(index.path[node_id]).split("/")
            tail = "/".join(steps[-len(segments) :])
            full = "/".join(steps)
            return max(_similarity(term, tail), _similarity(term, full))

        scored: dict[str, tuple[float, float]] = {}
        for name in difflib.get_close_matches(last, list(index.by_name), n=10, cutoff=0.6):
            for node_id, _ in index.by_name[name]:
                score = (_similarity(last, name), close_path(node_id))
                scored[node_id] = max(scored.get(node_id, score), score)
        ranked = sorted(scored, key=lambda i: (-scored[i][0], -scored[i][1], index.path[i]))

        if len(segments) > 1:
            vocabulary: dict[str, list[str]] = {}
            for node_id in index.order:
                steps = _norm(index.path[node_id]).split("/")
                vocabulary.setdefault("/".join(steps), []).append(node_id)
                if len(segments) < len(steps):
                    vocabulary.setdefault("/".join(steps[-len(segments) :]), []).append(node_id)
            for key in difflib.get_close_matches(term, list(vocabulary), n=10, cutoff=0.6):
                ranked.extend(i for i in vocabulary[key] if i not in ranked)
        return [index.path[i] for i in ranked[:_MAX_SUGGESTIONS]]

    def _in_order(self, ids: Iterable[str]) -> list[str]:
        wanted = set(ids)
        return [i for i in self._index.order if i in wanted]


def load_tree(path: str | Path | None = None) -> Tree:
    """Read and validate a tree: the project YAML (default ``taxonomy/...yaml``) or KIT JSON.

    The form is told by content: a mapping with ``nodes`` is the project format, a list of
    ``{id, label, children}`` roots is the KIT dump (its nodes get ids ``kit-<number>``).
    """
    source = Path(path) if path is not None else DEFAULT_TREE_PATH
    try:
        text = source.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TaxonomyError(source, "file not found") from None
    except OSError as exc:
        raise TaxonomyError(source, f"cannot read file: {exc.strerror or exc}") from None
    return parse_tree(_parse_text(text, source), source)


def parse_tree(document: Any, source: str | Path | None = None) -> Tree:
    """Build a validated Tree from an already parsed document (project mapping or KIT list)."""
    where = None if source is None else str(source)
    if isinstance(document, Mapping):
        return _parse_project(document, where)
    if isinstance(document, list):
        return _parse_kit(document, where)
    raise TaxonomyError(
        where,
        "expected a mapping with 'nodes' (MotionDB tree) or a list of root nodes (KIT tree), "
        f"got {type(document).__name__}",
    )


def _parse_text(text: str, source: Path) -> Any:
    """Parse JSON (``.json`` files) or YAML (anything else; YAML also reads JSON)."""
    if source.suffix.lower() == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise TaxonomyError(
                source, f"invalid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}"
            ) from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise TaxonomyError(source, f"invalid YAML{at}: {problem}") from None


def _parse_project(document: Mapping[str, Any], where: str | None) -> Tree:
    unknown = sorted(set(map(str, document)) - _TOP_KEYS)
    if unknown:
        raise TaxonomyError(
            where, f"unknown top-level key(s) {unknown}; allowed: {sorted(_TOP_KEYS)}"
        )
    fmt = document.get("format", FORMAT)
    if fmt != FORMAT:
        raise TaxonomyError(where, f"format must be {FORMAT!r}, got {fmt!r}", field="format")
    version = document.get("version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise TaxonomyError(
            where, f"unsupported version {version!r}; expected {FORMAT_VERSION}", field="version"
        )
    retired = document.get("retired_ids") or []
    if not isinstance(retired, list) or not all(isinstance(r, str) for r in retired):
        raise TaxonomyError(where, "must be a list of id strings", field="retired_ids")
    raw_nodes = document.get("nodes")
    if not isinstance(raw_nodes, list) or not raw_nodes:
        raise TaxonomyError(where, "must be a non-empty list of nodes", field="nodes")
    nodes = [_node_from_mapping(raw, n, where) for n, raw in enumerate(raw_nodes)]
    return Tree(tuple(nodes), source=where, retired_ids=tuple(retired))


def _node_from_mapping(raw: Any, position: int, where: str | None) -> Node:
    at = f"nodes[{position}]"
    if not isinstance(raw, Mapping):
        raise TaxonomyError(where, f"expected a mapping, got {type(raw).__name__}", field=at)
    node_id = raw.get("id")
    if not isinstance(node_id, str):
        raise TaxonomyError(where, f"'id' must be a string, got {node_id!r}", field=at)
    name = f"node {node_id!r}"

    def fail(problem: str) -> TaxonomyError:
        return TaxonomyError(where, problem, node=node_id, field=name)

    unknown = sorted(set(map(str, raw)) - _NODE_KEYS)
    if unknown:
        raise fail(f"unknown key(s) {unknown}; allowed: {sorted(_NODE_KEYS)}")
    label = raw.get("label")
    if not isinstance(label, str):
        raise fail(f"'label' must be a string (quote it in YAML), got {label!r}")
    if "parent" not in raw:
        raise fail("'parent' is required (null for a root)")
    parent = raw["parent"]
    if parent is not None and not isinstance(parent, str):
        raise fail(f"'parent' must be a node id or null, got {parent!r}")
    description = raw.get("description")
    if description is not None and not isinstance(description, str):
        raise fail(f"'description' must be a string, got {description!r}")
    synonyms = raw.get("synonyms") or []
    if not isinstance(synonyms, list) or not all(isinstance(s, str) for s in synonyms):
        raise fail(f"'synonyms' must be a list of strings, got {synonyms!r}")
    kit_id = raw.get("kit_id")
    if kit_id is not None and (isinstance(kit_id, bool) or not isinstance(kit_id, int)):
        raise fail(f"'kit_id' must be an integer, got {kit_id!r}")
    return Node(node_id, label, parent, description, tuple(synonyms), kit_id)


def _parse_kit(document: list[Any], where: str | None) -> Tree:
    nodes: list[Node] = []
    stack: list[tuple[Any, str | None, str]] = [
        (raw, None, f"[{n}]") for n, raw in reversed(list(enumerate(document)))
    ]
    while stack:
        raw, parent, at = stack.pop()
        if not isinstance(raw, Mapping):
            problem = f"expected a node mapping, got {type(raw).__name__}"
            raise TaxonomyError(where, problem, field=at)
        kit_id, label = raw.get("id"), raw.get("label")
        if isinstance(kit_id, bool) or not isinstance(kit_id, int):
            raise TaxonomyError(where, f"'id' must be an integer, got {kit_id!r}", field=at)
        node_id = f"kit-{kit_id}"
        if not isinstance(label, str):
            raise TaxonomyError(where, f"'label' must be a string, got {label!r}", node=node_id)
        children = raw.get("children") or []
        if not isinstance(children, list):
            raise TaxonomyError(where, "'children' must be a list", node=node_id)
        nodes.append(Node(node_id, label, parent, kit_id=kit_id))
        stack.extend(
            (child, node_id, f"{at}.children[{n}]")
            for n, child in reversed(list(enumerate(children)))
        )
    if not nodes:
        raise TaxonomyError(where, "the KIT tree has no nodes")
    return Tree(tuple(nodes), source=where)


def _norm(text: str) -> str:
    """Normalised form for matching: case-folded, whitespace collapsed."""
    return " ".join(text.split()).casefold()


def _similarity(a: str, b: str) -> float:
    return difflib.SequenceMatcher(None, a, b).ratio()


def _name_match(node: Node, segment: str) -> bool | None:
    """True if the segment is the node's label, False if only a synonym, None if neither."""
    if _norm(node.label) == segment:
        return True
    if any(_norm(s) == segment for s in node.synonyms):
        return False
    return None


def _check_text(text: str, what: str, fail: Any) -> None:
    if not isinstance(text, str):
        raise fail(f"{what} must be a string, got {text!r}")
    if not text or text != " ".join(text.split()):
        raise fail(f"{what} {text!r} must be non-empty, trimmed, with single spaces")
    if "/" in text:
        raise fail(f"{what} {text!r} must not contain '/' (it separates path steps)")


def _build_index(nodes: tuple[Node, ...], source: str | None, retired: tuple[str, ...]) -> _Index:
    """Validate the node set and derive the lookup tables; raises TaxonomyError naming the node."""
    if not nodes:
        raise TaxonomyError(source, "the tree has no nodes")
    by_id: dict[str, Node] = {}
    retired_set = set(retired)
    for node in nodes:
        if not isinstance(node, Node):
            raise TaxonomyError(source, f"expected Node objects, got {type(node).__name__}")

        def fail(problem: str, node_id: str = node.id) -> TaxonomyError:
            return TaxonomyError(source, problem, node=node_id)

        if not isinstance(node.id, str) or not _ID_RE.fullmatch(node.id):
            raise fail("id must be a slug of lowercase letters and digits joined by '-' or '_'")
        if len(node.id) > _ID_MAX_LEN:
            raise fail(f"id is longer than {_ID_MAX_LEN} characters")
        if node.id in by_id:
            other = by_id[node.id]
            raise fail(
                f"duplicate id: used by nodes labelled {other.label!r} and {node.label!r}; "
                "ids must be unique"
            )
        if node.id in retired_set:
            raise fail("id is listed in retired_ids and must not be reused; pick a new id")
        _check_text(node.label, "label", fail)
        seen = {_norm(node.label)}
        for synonym in node.synonyms:
            _check_text(synonym, "synonym", fail)
            if _norm(synonym) in seen:
                raise fail(f"synonym {synonym!r} repeats the label or another synonym")
            seen.add(_norm(synonym))
        by_id[node.id] = node

    for node in nodes:
        if node.parent is not None and node.parent not in by_id:
            close = difflib.get_close_matches(node.parent, list(by_id), n=3)
            hint = f"; did you mean: {', '.join(close)}?" if close else ""
            raise TaxonomyError(
                source, f"parent {node.parent!r} is not a node id{hint}", node=node.id
            )

    _check_cycles(by_id, source)

    children: dict[str | None, list[str]] = {None: []}
    for node in nodes:
        children.setdefault(node.parent, []).append(node.id)

    def sort_key(node_id: str) -> tuple[str, str, str]:
        label = by_id[node_id].label
        return (label.casefold(), label, node_id)

    ordered_children = {k: tuple(sorted(v, key=sort_key)) for k, v in children.items()}
    order: list[str] = []
    path: dict[str, str] = {}
    depth: dict[str, int] = {}
    by_path: dict[str, str] = {}
    stack = list(reversed(ordered_children[None]))
    while stack:
        node_id = stack.pop()
        node = by_id[node_id]
        if node.parent is None:
            path[node_id], depth[node_id] = node.label, 0
        else:
            path[node_id] = f"{path[node.parent]}/{node.label}"
            depth[node_id] = depth[node.parent] + 1
        order.append(node_id)
        stack.extend(reversed(ordered_children.get(node_id, ())))

    for node in nodes:  # input order, so the later of two clashing nodes is blamed
        key = _norm(path[node.id])
        if key in by_path:
            raise TaxonomyError(
                source,
                f"duplicate path {path[node.id]!r}: also the path of node {by_path[key]!r} "
                "(sibling labels must differ, ignoring case)",
                node=node.id,
            )
        by_path[key] = node.id

    by_name: dict[str, list[tuple[str, bool]]] = {}
    for node_id in order:
        node = by_id[node_id]
        by_name.setdefault(_norm(node.label), []).append((node_id, True))
        for synonym in node.synonyms:
            by_name.setdefault(_norm(synonym), []).append((node_id, False))

    return _Index(
        by_id=by_id,
        order=tuple(order),
        children=ordered_children,
        path=path,
        depth=depth,
        by_path=by_path,
        by_name={k: tuple(v) for k, v in by_name.items()},
    )


def _check_cycles(by_id: Mapping[str, Node], source: str | None) -> None:
    """Raise on the first parent chain that loops, naming a node on the loop."""
    settled: set[str] = set()  # nodes known to reach a root
    for start in sorted(by_id):
        chain: list[str] = []
        on_chain: set[str] = set()
        current: str | None = start
        while current is not None and current not in settled:
            if current in on_chain:
                loop = chain[chain.index(current) :]
                first = min(loop)
                turn = loop.index(first)
                loop = loop[turn:] + loop[:turn]
                shown = " -> ".join([*loop, first])
                problem = f"cycle in parent links (node -> parent): {shown}; never reaches a root"
                raise TaxonomyError(source, problem, node=first)
            chain.append(current)
            on_chain.add(current)
            current = by_id[current].parent
        settled.update(chain)
