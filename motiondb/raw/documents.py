"""Metadata documents: YAML read within limits, and checked against the JSON Schemas.

YAML files are read within limits (`MAX_YAML_BYTES`, `MAX_YAML_NODES` counting every use of an
alias, `MAX_YAML_DEPTH`), so that no file can hang, exhaust or crash the loader. Each document is
checked against its JSON Schema in config/schemas/ (Draft 2020-12), every violation in
"expected ..., found ..." form. Ids (subjects, objects, motions, institutions, projects) are
slugs, as the dataset schema defines them (`is_id`).
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import sys
import unicodedata
from collections.abc import Iterable, Iterator, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any, ClassVar

import jsonschema
import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.cyaml import CParser
from yaml.resolver import Resolver

from motiondb.errors import InputError
from motiondb.raw.messages import did_you_mean, file_type, one_of, os_problem, quoted_list, short
from motiondb.resources import SCHEMA_DIR

#: Largest metadata file read (bytes); hand-written metadata is a few kilobytes.
MAX_YAML_BYTES = 1 << 20
#: Most values (scalars, lists, mappings) in one YAML document, counting an alias as the values
#: it repeats: this bounds the work of every later step (a "billion laughs" file has 10⁹).
MAX_YAML_NODES = 20_000
#: Deepest nesting of lists and mappings in one YAML document, aliases expanded.
MAX_YAML_DEPTH = 32


def read_yaml(path: Path) -> Any:
    """The YAML document in the regular file `path`, read within the limits (MAX_YAML_BYTES,
    MAX_YAML_NODES, MAX_YAML_DEPTH, integers a float can hold, no tags but ``!!str``);
    InputError naming the file, and the line when known, for anything else. Never blocks (a
    FIFO is refused, not read)."""
    text = _utf8(path, _read_bytes(path))
    try:
        return yaml.load(text, Loader=_YamlLoader)
    except yaml.YAMLError as exc:
        raise InputError(path, _yaml_problem(exc, text)) from None


def _read_bytes(path: Path) -> bytes:
    """The bytes of the regular file `path`, at most MAX_YAML_BYTES; opened without blocking."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
    try:
        descriptor = os.open(path, flags)
    except FileNotFoundError:
        raise InputError(path, "expected a file here, found none") from None
    except OSError as exc:
        raise InputError(path, f"expected a readable file, found {os_problem(exc)}") from None
    try:
        mode = os.fstat(descriptor).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(path, f"expected a regular file, found {file_type(mode)}")
        with os.fdopen(descriptor, "rb", closefd=False) as handle:
            data = handle.read(MAX_YAML_BYTES + 1)
    finally:
        os.close(descriptor)
    if len(data) > MAX_YAML_BYTES:
        raise InputError(
            path, f"expected a metadata file of at most {MAX_YAML_BYTES} bytes, found a larger one"
        )
    return data


def _utf8(path: Path, data: bytes) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - data.rfind(b"\n", 0, exc.start)
        problem = (
            f"expected UTF-8 text, found the byte 0x{data[exc.start]:02x} at line {line}, column "
            f"{column} (save the file as UTF-8)"
        )
        raise InputError(path, problem) from None


# --- YAML within limits -------------------------------------------------------------------------


class _Refused(yaml.MarkedYAMLError):
    """A YAML document beyond the loader's limits; `problem` reads "expected ..., found ..."."""


class _YamlLoader(Composer, CParser, SafeConstructor, Resolver):
    """Safe YAML (libyaml's parser) that keeps dates as text (the schemas check them), rejects
    duplicate keys, and stays within MAX_YAML_NODES and MAX_YAML_DEPTH, aliases expanded."""

    yaml_implicit_resolvers: ClassVar[dict[str, list[tuple[str, re.Pattern[str]]]]] = {
        first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }

    def __init__(self, stream: str) -> None:
        CParser.__init__(self, stream)
        Composer.__init__(self)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        self._depth = 0
        self._nodes = 0
        self._extent: dict[int, tuple[int, int]] = {}  # id(node) -> (values, depth), expanded

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        """Compose as PyYAML does, counting the values and depth an alias brings in."""
        mark = self.peek_event().start_mark
        if self.check_event(yaml.AliasEvent):
            node = super().compose_node(parent, index)
            if id(node) not in self._extent:
                raise _Refused(None, None, "expected an alias of a complete value, found one "
                               "inside the value it names (a recursive alias)", mark)
            self._count(*self._extent[id(node)], mark)
            return node
        tag = getattr(self.peek_event(), "tag", None)
        if tag not in (None, "!", "tag:yaml.org,2002:str"):
            shown = tag.replace("tag:yaml.org,2002:", "!!")
            raise _Refused(None, None, "expected untagged values (quote text rather than tag "
                           f"it), found the tag {shown!r}", mark)
        self._count(1, 1, mark)
        self._depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        extents = [self._extent[id(child)] for child in _children(node)]
        self._extent[id(node)] = (
            1 + sum(n for n, _ in extents), 1 + max((d for _, d in extents), default=0)
        )
        return node

    def _count(self, nodes: int, depth: int, mark: yaml.Mark) -> None:
        self._nodes += nodes
        if self._nodes > MAX_YAML_NODES:
            raise _Refused(None, None, f"expected at most {MAX_YAML_NODES} values (each use of "
                           "an alias counting as the values it repeats), found more", mark)
        if self._depth + depth > MAX_YAML_DEPTH:
            raise _Refused(None, None, f"expected at most {MAX_YAML_DEPTH} levels of nested "
                           "lists and mappings, found more", mark)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        self.flatten_mapping(node)
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if not isinstance(key, str | int | float | bool):
                continue  # the base class rejects unhashable keys
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"found the key {key!r} twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        """An integer, when a float can hold it (YAML integers have no size limit)."""
        try:
            value = super().construct_yaml_int(node)
        except ValueError:  # beyond Python's limit of digits for a conversion
            value = None
        if value is None or abs(value) > sys.float_info.max:
            digits = len(node.value.lstrip("+-"))
            raise _Refused(None, None, f"expected a number a float can hold (up to about 1.8e308), "
                           f"found an integer written with {digits} digits", node.start_mark)
        return value


_YamlLoader.add_constructor("tag:yaml.org,2002:int", _YamlLoader.construct_yaml_int)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [item for pair in node.value for item in pair]
    return node.value if isinstance(node, yaml.SequenceNode) else []


def _yaml_problem(exc: yaml.YAMLError, text: str) -> str:
    if isinstance(exc, yaml.reader.ReaderError):  # libyaml: a position in the UTF-8 bytes
        data = text.encode("utf-8")
        start = data.rfind(b"\n", 0, exc.position) + 1
        line = data.count(b"\n", 0, exc.position) + 1
        column = len(data[start : exc.position].decode("utf-8", "replace")) + 1
        return (
            f"expected YAML text, found the control character U+{exc.character:04X} at line "
            f"{line}, column {column}"
        )
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    if isinstance(exc, _Refused):
        return f"{exc.problem}{where}"
    problem = getattr(exc, "problem", None) or str(exc)
    return f"expected valid YAML, found a syntax error{where}: {problem}"


# --- schemas ------------------------------------------------------------------------------------


@cache
def _schema(name: str) -> dict[str, Any]:
    return yaml.safe_load((SCHEMA_DIR / f"{name}.yaml").read_text(encoding="utf-8"))


@cache
def _validator(name: str) -> jsonschema.Draft202012Validator:
    schema = _schema(name)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def schema_errors(doc: Any, schema: str, path: Path) -> list[InputError]:
    """Every violation of `schema` by `doc`, sorted by field."""
    violations = sorted(
        _validator(schema).iter_errors(doc), key=lambda e: _path_key(e.absolute_path)
    )
    found = [
        InputError(path, problem, field=at or None)
        for violation in violations
        for at, problem in _explain(violation, _schema(schema))
    ]
    return _unique(found)


@cache
def _part(name: str,
          fields: tuple[str, ...]) -> tuple[dict[str, Any], jsonschema.Draft202012Validator]:
    """Schema `name` restricted to its properties `fields` (others allowed, unchecked)."""
    full = _schema(name)
    part = {**full, "properties": {f: full["properties"][f] for f in fields},
            "required": [f for f in full.get("required", []) if f in fields],
            "additionalProperties": True}
    return part, jsonschema.Draft202012Validator(part)


def field_errors(doc: Any, schema: str, fields: tuple[str, ...], path: Path) -> list[InputError]:
    """Every violation of `schema`'s definitions of the fields `fields` by `doc` (a mapping;
    its other fields are not checked), sorted by field."""
    part, validator = _part(schema, fields)
    violations = sorted(validator.iter_errors(doc), key=lambda e: _path_key(e.absolute_path))
    return _unique(InputError(path, problem, field=at or None)
                   for violation in violations for at, problem in _explain(violation, part))


def non_finite_errors(doc: Any, path: Path) -> list[InputError]:
    """NaN and infinite numbers, which YAML accepts (.nan, .inf) but no field does."""
    return [
        InputError(path, f"expected a finite number, found {value}", field=_json_path(at))
        for at, value in _numbers(doc, ())
        if not math.isfinite(value) and at[:1] != ("private",)
    ]


def _numbers(value: Any, at: tuple[Any, ...]) -> Iterator[tuple[tuple[Any, ...], float]]:
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _numbers(item, (*at, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _numbers(item, (*at, index))
    elif isinstance(value, float):
        yield at, value


def _unique(errors: Iterable[InputError]) -> list[InputError]:
    return list({str(error): error for error in errors}.values())


# --- schema violations as messages --------------------------------------------------------------

_TYPE_WORDS = {
    "string": "text",
    "number": "a number",
    "integer": "a whole number",
    "boolean": "true or false",
    "object": "a mapping",
    "array": "a list",
    "null": "null",
}

_BOUNDS = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}


def _explain(error: jsonschema.ValidationError, root: Mapping[str, Any]) -> list[tuple[str, str]]:
    """(field, problem) pairs for one schema violation, in "expected ..., found ..." form."""
    at = list(error.absolute_path)
    kind, value, schema, instance = (
        error.validator,
        error.validator_value,
        error.schema,
        error.instance,
    )
    private = at[:1] == ["private"]
    described = schema.get("description") if isinstance(schema, Mapping) else None
    if kind == "required":
        props = schema.get("properties", {})
        return [
            (
                _json_path([*at, name]),
                f"required field is missing; expected {_expectation(props.get(name, {}), root)}",
            )
            for name in value
            if name not in instance
        ]
    if kind == "additionalProperties":
        allowed = sorted(schema.get("properties", {}))
        return [
            (_json_path([*at, key]), _unknown_field(str(key), allowed))
            for key in instance
            if key not in allowed
        ]
    found = _found(instance, private)
    if kind == "type":
        expected = _type_words(value) + (f" ({described})" if described else "")
        return [
            (_json_path(at), f"expected {expected}, found {found}{_quote_hint(value, instance)}")
        ]
    if kind in ("enum", "const"):
        options = value if kind == "enum" else [value]
        hint = did_you_mean(str(instance), [str(o) for o in options])
        return [(_json_path(at), f"expected {one_of(options)}, found {found}{hint}")]
    if kind == "pattern":
        expected = described or f"text matching the pattern {value}"
        return [(_json_path(at), f"expected {expected}, found {found}")]
    if kind in _BOUNDS:
        expected = "a number" + (f" ({described})" if described else "")
        return [(_json_path(at), f"expected {expected} {_BOUNDS[kind]} {value}, found {found}")]
    if kind in ("minItems", "maxItems", "minProperties", "minLength", "maxLength"):
        which = "at most" if kind.startswith("max") else "at least"
        unit = "character(s)" if kind.endswith("Length") else "item(s)"
        unit = "entries" if kind == "minProperties" else unit
        expected = f"{which} {value} {unit}" + (f" ({described})" if described else "")
        return [(_json_path(at), f"expected {expected}, found {found}")]
    if kind == "not":
        return [(_json_path(at), f"expected no such field here: {described or 'not allowed'}")]
    return [(_json_path(at), error.message)]


def _expectation(schema: Mapping[str, Any], root: Mapping[str, Any]) -> str:
    """What a (possibly $ref) subschema expects, in words."""
    ref = schema.get("$ref", "")
    if ref.startswith("#/$defs/"):
        schema = {**root["$defs"][ref.removeprefix("#/$defs/")], **schema}
    if "description" in schema:
        return schema["description"]
    if "enum" in schema:
        return one_of(schema["enum"])
    return _type_words(schema.get("type", "a value"))


def _type_words(types: str | Sequence[str]) -> str:
    names = [types] if isinstance(types, str) else list(types)
    return " or ".join(_TYPE_WORDS.get(name, name) for name in names)


def _found(value: Any, private: bool = False) -> str:
    """A short description of a found value (private values are described, never shown)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, dict):
        return f"a mapping of {len(value)} field(s)"
    if isinstance(value, list):
        return f"a list of {len(value)} item(s)"
    if private:
        return "a value (not shown: private)"
    if isinstance(value, str):
        return f"text {short(value)}"
    if isinstance(value, int | float):
        text = repr(value)
        return f"the number {text}" if len(text) <= 30 else f"a number of {len(text)} digits"
    return f"{type(value).__name__} {short(repr(value))}"


def _quote_hint(types: str | Sequence[str], value: Any) -> str:
    if "string" not in ([types] if isinstance(types, str) else types):
        return ""
    if isinstance(value, bool):
        return " (YAML reads unquoted yes/no/on/off/true/false as booleans; quote the value)"
    if isinstance(value, int | float):
        return " (YAML reads it as a number; quote the value to keep it as text)"
    return ""


def _unknown_field(key: str, allowed: Sequence[str]) -> str:
    hint = did_you_mean(key, allowed)
    if hint:
        return f"unknown field{hint}"
    return f"unknown field; expected one of {quoted_list(allowed)}"


def _json_path(parts: Iterable[Any]) -> str:
    """A JSON path such as ``subjects[1].marker_set`` ('' for the whole document)."""
    text = ""
    for part in parts:
        if isinstance(part, int) and not isinstance(part, bool):
            text += f"[{part}]"
        elif isinstance(part, str) and part.isidentifier():
            text += f".{part}" if text else part
        else:
            text += f"[{json.dumps(str(part))}]"
    return text


def _path_key(parts: Iterable[Any]) -> tuple[tuple[int, int, str], ...]:
    return tuple((0, p, "") if isinstance(p, int) else (1, 0, str(p)) for p in parts)


# --- ids ----------------------------------------------------------------------------------------


@cache
def _slug() -> tuple[re.Pattern[str], str]:
    """The id pattern and its description, from the dataset schema (the one definition)."""
    slug = _schema("dataset")["$defs"]["slug"]
    return re.compile(slug["pattern"]), slug["description"]


def is_id(value: str) -> bool:
    """Whether `value` is an id (a slug)."""
    return _slug()[0].fullmatch(value) is not None


def id_problem(name: str, what: str, siblings: Iterable[str]) -> str | None:
    """The problem of a file or folder name that is not an id, naming a sibling it differs
    from only in letter case (the two collide on case-insensitive file systems)."""
    if is_id(name):
        return None
    folded = unicodedata.normalize("NFC", name).casefold()
    twin = next(
        (s for s in sorted(siblings)
         if s != name and unicodedata.normalize("NFC", s).casefold() == folded),
        None,
    )
    collision = f" (it differs from {twin!r} only in letter case)" if twin else ""
    return f"expected {what} to be {_slug()[1]}, found {short(name, 100)}{collision}"
