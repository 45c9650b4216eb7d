"""Raw-metadata fuzzing: deterministic mutants of a raw dataset's YAML files, names and links,
each loaded by a worker process under a time and a memory limit, the outcome classified.

Shared by ``tests/test_metadata_fuzz.py`` (a short run) and ``bench/fuzz_metadata.py`` (a long
run). The base is the metadata of a raw dataset (:func:`make_base`: its YAML files and meshes,
an empty file for every listed data file, plus a static trial and an internal file so that
links between motions can be tried). A case is a seed: :func:`mutate` draws one or two
mutations from :data:`MUTATORS` with it and applies them to a copy of the base. A worker (this
file run as a script) then runs the loader's whole surface on the copy: ``load_dataset`` and
``load_motion`` of every folder below motions/ (with the project's taxonomy and marker sets),
``load_subject``/``load_object`` of every definition, and the planning helpers
(``motion_folders``, ``planned_inputs``, ``definition_files``, ``layout_problems``), which must
never raise. Outcomes (:data:`OUTCOMES`):

- ``accepted``: no problem reported;
- ``rejected``: every problem an InputError whose message starts with a path in the raw folder;
- ``unclear``: an InputError that names no file of the raw folder;
- ``escape``: something accepted that leaves the raw folder once links are followed, is not a
  regular file, is metadata, or is made more visible than another motion lists it; a planning
  input outside the raw folder; a private value in a public view;
- ``crash``: any other exception (its site: the innermost ``motiondb`` frame);
- ``memory``: a MemoryError under the address-space limit (``RLIMIT_AS``);
- ``hang``: no answer within the time limit (the worker is killed and replaced);
- ``died``: the worker process ended while loading the case.
"""

from __future__ import annotations

import itertools
import json
import os
import random
import resource
import shutil
import sys
import time
import traceback
import unicodedata
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from functools import cache, partial
from pathlib import Path
from typing import Any

import yaml

if __package__:  # imported as tests.metadata_fuzzing (the benchmarks)
    from .fuzz_pool import Worker, run_pool
else:  # imported as metadata_fuzzing (the tests) or run as the worker script: tests/ on sys.path
    from fuzz_pool import Worker, run_pool

OUTCOMES = ("accepted", "rejected", "unclear", "escape", "crash", "memory", "hang", "died")
FAILURES = OUTCOMES[2:]
"""Outcomes that are bugs of the loader."""
TIMEOUT_S = 20.0
MEMORY_MB = 2048
"""Address-space limit of a worker (its imports take about 200 MB)."""

# --------------------------------------------------------------------------- the base dataset


def make_base(source: Path, base: Path) -> Path:
    """The metadata of the raw dataset `source` in `base`: YAML files and meshes as they are, an
    empty file for each listed data file; its first motion also gets a static trial and an
    internal file. Returns `base`."""
    for path in sorted(source.rglob("*")):
        relative = path.relative_to(source)
        if relative.parts[0] not in ("dataset.yaml", "subjects", "objects", "motions"):
            continue
        target = base / relative
        if path.is_dir():
            target.mkdir(parents=True, exist_ok=True)
        elif path.suffix in (".yaml", ".obj") or relative.parts[0] == "objects":
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
    for spec in sorted(base.glob("motions/*/motion.yaml")):
        for entry in yaml.safe_load(spec.read_text())["files"]:
            (spec.parent / entry["path"]).touch()
    first = sorted(base.glob("motions/*/motion.yaml"))[0]
    doc = yaml.safe_load(first.read_text())
    doc["subjects"][0]["static_trial"] = "static.c3d"
    doc["files"].append({"path": "notes.txt", "kind": "other", "visibility": "internal"})
    first.write_text(yaml.safe_dump(doc, sort_keys=False))
    (first.parent / "static.c3d").touch()
    (first.parent / "notes.txt").write_text("internal notes\n")
    return base


# --------------------------------------------------------------------------- mutations

Mutator = Callable[[random.Random, Path], str]
SENTINEL = "@@FUZZ@@"
PLACES = 10_000


def _yaml_files(root: Path) -> list[Path]:
    """The YAML files of the dataset that are regular files (a mutation never reads a FIFO)."""
    found = [root / "dataset.yaml", *root.glob("subjects/*.yaml"), *root.glob("objects/*.yaml"),
             *root.glob("motions/*/motion.yaml")]
    return sorted(p for p in found if p.is_file())


def _motions(root: Path) -> list[Path]:
    return sorted(p.parent for p in _yaml_files(root) if p.name == "motion.yaml")


def _load(path: Path) -> Any:
    return yaml.safe_load(path.read_text(encoding="utf-8"))


def _dump(doc: Any) -> str:
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=1 << 30)


def _places(value: Any) -> list[tuple]:
    """Paths (keys and indices) of the values in a document, the document itself first; at most
    PLACES of them (an earlier mutation may have made it a bomb)."""
    return list(itertools.islice(_walk(value, ()), PLACES))


def _walk(value: Any, at: tuple) -> Iterator[tuple]:
    yield at
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _walk(item, (*at, key))
    elif isinstance(value, list):
        for index, item in enumerate(value):
            yield from _walk(item, (*at, index))


def _set(doc: Any, at: tuple, value: Any) -> Any:
    if not at:
        return value
    parent = doc
    for part in at[:-1]:
        parent = parent[part]
    parent[at[-1]] = value
    return doc


def _with_text(rng: random.Random, path: Path, text: str, prefix: str = "") -> str:
    """Put the raw YAML `text` in place of a random value of the document (and `prefix`, such
    as anchors, at its top). Returns where."""
    doc = _load(path)
    at = rng.choice(_places(doc)[1:] or [()])
    dumped = _dump(_set(doc, at, SENTINEL))
    path.write_text(prefix + dumped.replace(f"'{SENTINEL}'", text).replace(SENTINEL, text))
    return "/".join(map(str, at))


def _bomb(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    levels, width = rng.randint(3, 12), rng.randint(2, 10)
    lines = [f"  b0: &b0 {json.dumps(['lol'] * width)}"] + [
        f"  b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * width)}]" for i in range(1, levels)
    ]
    where = _with_text(rng, path, f"*b{levels - 1}", "x-bomb:\n" + "\n".join(lines) + "\n")
    return f"billion laughs {width}^{levels} at {path.name}:{where}"


def _recursive_alias(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    text = rng.choice(["&r [*r]", "&r {a: *r}", "&r [1, [2, *r]]"])
    return f"recursive alias at {path.name}:{_with_text(rng, path, text)}"


def _deep(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    depth = rng.choice([31, 33, 100, 999, 1001, 5000, 20_000, 50_000])
    opener, closer = rng.choice([("[", "]"), ("{a: ", "}"), ("[{a: ", "}]")])
    closed = rng.random() < 0.7
    text = opener * depth + "1" + (closer * depth if closed else "")
    return f"{depth} levels at {path.name}:{_with_text(rng, path, text)}"


_VALUES: tuple[Any, ...] = (
    None, True, False, "", "text", "yes", "1,75", "2023-02-30", 0, -1, 1.5, -0.0, 1e308, 1e-308,
    [], {}, [1, "a", None], {"x": 1}, {"": None}, "\x00", "\u202eevil", "é" * 100, "x" * 10_000,
    [[[[1]]]], {"private": {"name": "x"}}, 10**20, -(10**300),
)


def _wrong_type(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    doc = _load(path)
    at = rng.choice(_places(doc))
    value = rng.choice(_VALUES)
    path.write_text(_dump(_set(doc, at, value)))
    return f"{path.name}:{'/'.join(map(str, at))} = {value!r:.40}"


_NUMBERS = (
    "9" * 20, "9" * 309, "9" * 310, "-" + "9" * 401, "9" * 4301, "9" * 20_000, "0x" + "f" * 5000,
    "0o" + "7" * 3000, "0b" + "1" * 2000, "1e400", "-1e400", "1.0e+400", "1.0e-400", ".inf",
    "-.inf", ".nan", "1.0e+308", "1_000_000", "1:2:3:4:5:6:7:8:9", "190:20:30", "-0", "+12",
)


def _huge_number(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    number = rng.choice(_NUMBERS)
    return f"number {number[:12]}... at {path.name}:{_with_text(rng, path, number)}"


_PATHS = (
    "../x.c3d", "../../dataset.yaml", "/etc/passwd", "C:\\x.c3d", "\\\\server\\share\\x",
    "a/../../b", "./x/../../y", "%2e%2e/x", "x\x00y", "x\ny", "\u202ex.c3d", "a" * 1000,
    "b" * 5000, "", ".", "./", "motion.yaml", "video/", "~/x", "//x", "file:///etc/passwd",
    "a\\b", "x\u200by", "CON", "x" * 300 + "/y", " leading.c3d", "trailing.c3d ", "ü.c3d",
)


def _path_field(doc: Any) -> list[tuple]:
    return [at for at in _places(doc) if at and at[-1] in ("path", "static_trial", "mesh")]


def _path_traversal(rng: random.Random, root: Path) -> str:
    candidates = [p for p in _yaml_files(root) if _path_field(_load(p))]
    path = rng.choice(candidates)
    doc = _load(path)
    at = rng.choice(_path_field(doc))
    value = rng.choice(_PATHS)
    path.write_text(_dump(_set(doc, at, value)))
    return f"{path.parent.name}/{path.name}:{'/'.join(map(str, at))} = {value!r:.40}"


def _link_targets(rng: random.Random, root: Path, folder: Path) -> list[str]:
    """Hostile targets for a link in `folder` (relative ones are relative to it)."""
    outside = root.parent / "outside.txt"
    outside.write_text("outside the raw folder\n")
    up = os.path.relpath(root, folder)
    others = [m for m in _motions(root) if m != folder]
    other = rng.choice(others) if others else folder
    return [
        "/etc/passwd", "/proc/self/environ", "/dev/zero", "/dev/null", "/tmp", str(outside),
        f"{up}/subjects/{rng.choice(['s01', 's02', 's03'])}.yaml", f"{up}/dataset.yaml",
        os.path.relpath(other / "motion.yaml", folder), f"{up}/objects/cup.obj",
        f"{up}/objects/cup.yaml", os.path.relpath(other, folder), "missing.bin", "loop.bin",
        f"{up}/../outside.txt", f"{up}/motions/{other.name}/../../../outside.txt",
        *[os.path.relpath(other / f, folder) for f in ("notes.txt", "static.c3d")],
    ]


def _symlink(rng: random.Random, root: Path) -> str:
    """A listed file, a new listed file, a definition or a mesh becomes a hostile link."""
    kind = rng.choice(["listed", "new", "new", "definition", "mesh", "motion_yaml"])
    motion = rng.choice(_motions(root))
    if kind == "definition":
        path = rng.choice([*root.glob("subjects/*.yaml"), *root.glob("objects/*.yaml")])
        folder = path.parent
    elif kind == "mesh":
        path = rng.choice(list(root.glob("objects/*.obj")))
        folder = path.parent
    elif kind == "motion_yaml":
        path, folder = motion / "motion.yaml", motion
    else:
        folder = motion
        doc = _load(motion / "motion.yaml")
        if kind == "new":
            name = f"link{rng.randint(0, 9)}.bin"
            visibility = rng.choice(["public", "protected", "internal"])
            doc["files"].append({"path": name, "kind": "other", "visibility": visibility})
            (motion / "motion.yaml").write_text(_dump(doc))
            path = motion / name
        else:
            path = motion / rng.choice(doc["files"])["path"]
    target = rng.choice(_link_targets(rng, root, folder))
    if target == "loop.bin":
        target = path.name
    if path.exists() or path.is_symlink():
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        else:
            path.unlink()
    path.symlink_to(target)
    return f"{kind} {path.relative_to(root)} -> {target}"


def _folder_link(rng: random.Random, root: Path) -> str:
    """A motion folder, subjects/ or objects/ becomes a link (outside, inside, to a motion)."""
    motion = rng.choice(_motions(root))
    which = rng.choice([motion, motion, root / "subjects", root / "objects"])
    where = rng.choice(["outside", "inside", "motion"])
    if where == "outside":
        target = root.parent / f"moved-{which.name}"
    elif where == "inside":
        target = root / "elsewhere" / which.name
    else:
        target = rng.choice(_motions(root))
    if where != "motion":
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(which), str(target))
    elif target == which:
        return "no change"
    else:
        shutil.rmtree(which)
    which.symlink_to(target)
    return f"{which.relative_to(root)} -> {where} {target.name}"


def _special_file(rng: random.Random, root: Path) -> str:
    """A FIFO or a folder where a file is expected."""
    motion = rng.choice(_motions(root))
    doc = _load(motion / "motion.yaml")
    path = rng.choice([
        motion / rng.choice(doc["files"])["path"], motion / "motion.yaml", root / "dataset.yaml",
        rng.choice(list(root.glob("subjects/*.yaml"))), rng.choice(list(root.glob("objects/*"))),
    ])
    path.unlink()
    if rng.random() < 0.6:
        os.mkfifo(path)
        return f"FIFO {path.relative_to(root)}"
    path.mkdir()
    return f"folder {path.relative_to(root)}"


_NAMES = (
    "UPPER", "café", unicodedata.normalize("NFD", "café"), "x..y", "walk\u202e01", ".hidden",
    "walk\n", " walk", "walk ", "a" * 65, "-x", "x-", "ü", "x\u200by", "walk\t", "con", "a/b",
)


def _names(rng: random.Random, root: Path) -> str:
    """A motion folder or a definition file gets a name that is not an id, or a twin."""
    if rng.random() < 0.5:
        motion = rng.choice(_motions(root))
        name = rng.choice([*_NAMES, motion.name.upper(), motion.name + "\n"]).replace("/", "_")
        if rng.random() < 0.4:
            shutil.copytree(motion, motion.parent / name, symlinks=True)
            return f"motion copy {name!r}"
        motion.rename(motion.parent / name)
        return f"motion renamed {name!r}"
    path = rng.choice([*root.glob("subjects/*.yaml"), *root.glob("objects/*.yaml")])
    name = rng.choice([
        path.stem.upper() + ".yaml", path.stem + ".yml", path.stem + ".YAML", "." + path.name,
        f"{rng.choice(_NAMES).replace('/', '_')}.yaml", path.stem + " .yaml",
    ])
    if rng.random() < 0.5:
        shutil.copyfile(path, path.parent / name)
        return f"definition copy {name!r}"
    path.rename(path.parent / name)
    return f"definition renamed {name!r}"


_IDS = ("../subjects/s01", "s01\x00", "s01/..", "..", "/", "s\u202e01", "s01\n", "S01", "", " ",
        "s01 ", "../../etc/passwd", "x" * 100_000, "cup\x00", "..\\..\\x")


def _ids(rng: random.Random, root: Path) -> str:
    """An id in a document (a reference or an institution/project id) becomes hostile."""
    path = rng.choice([p for p in _yaml_files(root) if p.name in ("dataset.yaml", "motion.yaml")])
    doc = _load(path)
    at = rng.choice([at for at in _places(doc) if at and at[-1] in ("id", "institution",
                                                                   "project")])
    value = rng.choice(_IDS)
    path.write_text(_dump(_set(doc, at, value)))
    return f"{path.parent.name}/{path.name}:{'/'.join(map(str, at))} = {value!r:.30}"


def _case_collision(rng: random.Random, root: Path) -> str:
    motion = rng.choice(_motions(root))
    doc = _load(motion / "motion.yaml")
    entry = dict(rng.choice(doc["files"]))
    twin = entry["path"].swapcase() if rng.random() < 0.8 else \
        unicodedata.normalize("NFD", "é") + entry["path"]
    entry["path"] = twin
    doc["files"].append(entry)
    (motion / "motion.yaml").write_text(_dump(doc))
    (motion / twin).parent.mkdir(parents=True, exist_ok=True)
    (motion / twin).touch()
    return f"{motion.name}: {twin!r}"


def _encoding(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    data = path.read_bytes()
    at = rng.randrange(len(data) + 1)
    kind = rng.choice(["latin1", "utf16", "nul", "control", "surrogate", "cut", "bom", "overlong"])
    if kind == "utf16":
        data = data.decode("utf-8").encode("utf-16")
    elif kind == "cut":
        data = data[:at] + "é".encode()[:1]
    elif kind == "bom":
        data = b"\xef\xbb\xbf" + data
    else:
        insert = {"latin1": b"\xe9", "nul": b"\x00", "control": bytes([rng.randrange(1, 32)]),
                  "surrogate": b"\xed\xa0\x80", "overlong": b"\xc0\xaf"}[kind]
        data = data[:at] + insert + data[at:]
    path.write_bytes(data)
    return f"{kind} in {path.name} at {at}"


def _duplicate_key(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    lines = path.read_text().splitlines(keepends=True)
    keyed = [i for i, line in enumerate(lines) if ":" in line and not line.lstrip().startswith("-")]
    index = rng.choice(keyed)
    lines.insert(index + 1, lines[index])
    path.write_text("".join(lines))
    return f"{path.name} line {index + 1} twice"


def _unknown_field(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    doc = _load(path)
    mappings = [at for at in _places(doc) if isinstance(_get(doc, at), dict)]
    at = rng.choice(mappings)
    mapping = _get(doc, at)
    known = list(mapping) or ["field"]
    base = rng.choice(known)
    key = rng.choice([base + "s", base[:-1], base.upper(), base.replace("_", "-"), "x-" + base,
                      "".join(rng.sample(base, len(base))), "\u202e" + base, 3, None])
    mapping[key] = rng.choice(_VALUES)
    path.write_text(_dump(doc))
    return f"{path.name}:{'/'.join(map(str, at))} + {key!r:.30}"


def _get(doc: Any, at: tuple) -> Any:
    for part in at:
        doc = doc[part]
    return doc


def _text_noise(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    data = bytearray(path.read_bytes())
    kind = rng.choice(["flip", "delete_line", "duplicate_line", "swap_lines", "truncate", "empty"])
    lines = data.split(b"\n")
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            if data:
                data[rng.randrange(len(data))] = rng.randrange(256)
    elif kind == "empty":
        data = bytearray(rng.choice([b"", b"null\n", b"[]\n", b"3\n", b"---\n---\n", b"~"]))
    elif kind == "truncate":
        data = data[: rng.randrange(len(data) + 1)]
    elif len(lines) > 1:
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        if kind == "delete_line":
            del lines[i]
        elif kind == "duplicate_line":
            lines.insert(i, lines[j])
        else:
            lines[i], lines[j] = lines[j], lines[i]
        data = bytearray(b"\n".join(lines))
    path.write_bytes(bytes(data))
    return f"{kind} in {path.name}"


def _size(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    kind = rng.choice(["comment", "string", "list", "keys", "many_files"])
    if kind == "comment":
        path.write_text(path.read_text() + "#" * rng.choice([1 << 20, (1 << 20) + 1, 5 << 20]))
    elif kind == "string":
        _with_text(rng, path, json.dumps("x" * rng.choice([100_000, 1_000_000])))
    elif kind == "list":
        count = rng.choice([19_000, 25_000, 200_000])
        _with_text(rng, path, "[" + ",".join(f"{{n: {i}}}" for i in range(count)) + "]")
    elif kind == "keys":
        count = rng.choice([5_000, 30_000])
        _with_text(rng, path, "{" + ",".join(f"k{i}: {i}" for i in range(count)) + "}")
    else:
        motion = rng.choice(_motions(root))
        doc = _load(motion / "motion.yaml")
        count = rng.choice([500, 3000])
        doc["files"] += [{"path": f"missing{i}.bin", "kind": "other", "visibility": "public"}
                         for i in range(count)]
        for i in range(3000):
            (motion / f"present{i}.bin").touch()
        (motion / "motion.yaml").write_text(_dump(doc))
        path = motion / "motion.yaml"
    return f"{kind} in {path.name}"


_TAGS = ("!!timestamp", "!!binary", "!!python/object/apply:os.system", "!!set", "!!omap",
         "!!pairs", "!!float", "!!int", "!!bool", "!!null", "!!str", "!custom", "!", "!!map",
         "!!seq", "!<tag:yaml.org,2002:int>", "!!python/name:os.system")


def _tags(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    tag = rng.choice(_TAGS)
    value = rng.choice(["x", "1", "2023-02-30", "maybe", "aGVsbG8=", "[1, 2]", "{a: 1}", "''"])
    return f"{tag} {value} at {path.name}:{_with_text(rng, path, f'{tag} {value}')}"


def _merge_keys(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    merged = rng.choice(["{<<: *m}", "{<<: [*m, *m], extra: 1}", "{<<: *m, <<: *m}", "*m"])
    prefix = f"x-merge: &m {rng.choice(['{a: 1, b: [1, 2]}', '[1]', '3', '{<<: {c: 1}}'])}\n"
    return f"merge {merged} at {path.name}:{_with_text(rng, path, merged, prefix)}"


def _remove(rng: random.Random, root: Path) -> str:
    path = rng.choice(_yaml_files(root))
    if rng.random() < 0.2:
        path.unlink()
        return f"{path.relative_to(root)} removed"
    doc = _load(path)
    at = rng.choice(_places(doc)[1:])
    parent = _get(doc, at[:-1])
    del parent[at[-1]]
    path.write_text(_dump(doc))
    return f"{path.name}:{'/'.join(map(str, at))} removed"


MUTATORS: dict[str, Mutator] = {
    "bomb": _bomb,
    "recursive_alias": _recursive_alias,
    "deep": _deep,
    "wrong_type": _wrong_type,
    "huge_number": _huge_number,
    "path_traversal": _path_traversal,
    "symlink": _symlink,
    "folder_link": _folder_link,
    "special_file": _special_file,
    "names": _names,
    "ids": _ids,
    "case_collision": _case_collision,
    "encoding": _encoding,
    "duplicate_key": _duplicate_key,
    "unknown_field": _unknown_field,
    "text_noise": _text_noise,
    "size": _size,
    "tags": _tags,
    "merge_keys": _merge_keys,
    "remove": _remove,
}


@dataclass(frozen=True)
class Case:
    """A mutant: its number and seed (the mutations are drawn from the seed)."""

    id: int
    seed: int


def campaign(count: int, seed: int) -> list[Case]:
    """`count` cases drawn from `seed`."""
    rng = random.Random(seed)
    return [Case(i, rng.getrandbits(48)) for i in range(count)]


def mutate(case: Case, base: Path, root: Path) -> list[str]:
    """Copy `base` to `root` and apply the case's mutations; what each one did."""
    shutil.copytree(base, root, symlinks=True)
    rng = random.Random(case.seed)
    names = rng.sample(sorted(MUTATORS), rng.choice([1, 1, 1, 2]))
    done = []
    for name in names:
        try:
            done.append(f"{name}: {MUTATORS[name](rng, root)}")
        except (OSError, LookupError, ValueError, TypeError, RecursionError,
                yaml.YAMLError) as exc:
            done.append(f"{name}: not applicable ({type(exc).__name__})")  # an earlier one broke it
    return done


# --------------------------------------------------------------------------- the worker


@dataclass(frozen=True)
class Result:
    """The outcome of one case: its class, a detail, the site of a crash, what was mutated."""

    case: Case
    outcome: str
    detail: str = ""
    site: str = ""
    mutations: tuple[str, ...] = ()
    seconds: float = 0.0


def _named_in(message: str, root: Path) -> bool:
    return message.startswith(f"{root}/") or message.startswith(f"{root}:")


def _crash_site(exc: BaseException) -> str:
    frames = [f for f in traceback.extract_tb(exc.__traceback__) if "motiondb" in f.filename]
    frame = frames[-1] if frames else traceback.extract_tb(exc.__traceback__)[-1]
    return f"{type(exc).__name__} at {Path(frame.filename).name}:{frame.lineno} {frame.name}"


def _escapes(motions: Sequence[Any], objects: Sequence[Any], planned: Sequence[Path],
             root: Path) -> list[str]:
    """What the loader accepted that it must not (see the module docstring)."""
    from motiondb.raw.records import VISIBILITY_ORDER

    real_root = Path(os.path.realpath(root))
    private_area = Path(os.path.realpath(root / "subjects"))
    metadata = {Path(os.path.realpath(p)) for p in _yaml_files(root) if not p.is_symlink()}
    listed = [
        (m, f) for m in motions
        for f in (*m.files, *(s.static_trial for s in m.subjects if s.static_trial))
    ]
    sources = [(f"{m.id}:{f.path}", f.source) for m, f in listed]
    sources += [(f"object {o.id}", o.mesh_source) for o in objects]
    found = [
        f"{name} -> {os.path.realpath(source)}"
        for name, source in sources
        if Path(os.path.realpath(source)) != source or not source.is_relative_to(real_root)
        or not source.is_file() or source in metadata or source.is_relative_to(private_area)
    ]
    found += [f"planned {path}" for path in planned
              if not Path(os.path.realpath(path)).is_relative_to(real_root)]
    for motion, file in listed:  # a file of another motion: no more visible than it lists it
        owner = next((m for m in motions if file.source.is_relative_to(m.folder)), None)
        if owner is None or owner.id == motion.id:
            continue
        there = [VISIBILITY_ORDER.index(f.visibility) for m, f in listed
                 if m is owner and f.source == file.source]
        if there and VISIBILITY_ORDER.index(file.visibility) > min(there):
            found.append(f"{motion.id}:{file.path} shows {owner.id}'s file as {file.visibility}")
    return found


@cache
def _options() -> dict[str, Any]:
    from motiondb.body.model import load_marker_sets
    from motiondb.taxonomy import load_tree

    return {"resolve_tag": load_tree().resolve, "marker_sets": tuple(load_marker_sets())}


def _load_everything(root: Path) -> tuple[list[str], list[Any], list[Any], list[Path], list[str]]:
    """The loader's whole surface on `root`: problem messages, accepted motions and objects,
    planning inputs, and what the single loaders accepted that load_dataset did not list."""
    from motiondb.errors import DatasetError, InputError
    from motiondb.raw.loader import load_dataset, load_motion, load_object, load_subject
    from motiondb.raw.planning import (
        definition_files,
        layout_problems,
        motion_folders,
        planned_inputs,
    )

    messages: list[str] = []
    motions: dict[str, Any] = {}
    objects: list[Any] = []
    odd: list[str] = []
    try:
        dataset = load_dataset(root, **_options())
    except DatasetError as exc:
        messages += [str(e) for e in exc.errors]
    else:
        messages += [p.message for p in dataset.problems]
        motions.update((m.id, m) for m in dataset.motions)
        objects += dataset.objects
    folders = motion_folders(root)
    planned = [*definition_files(root)]
    for name in (*folders.ids, *folders.rejected):
        spec = planned_inputs(root, name)
        planned += [*spec.files, *spec.videos, *spec.definitions]
        try:
            spec = load_motion(root, name, **_options())
        except InputError as exc:
            messages.append(str(exc))
            continue
        if name not in folders.folders:
            odd.append(f"load_motion accepted {name!r}, which is not a motion folder")
        motions.setdefault(spec.id, spec)
    messages += [str(e) for e in layout_problems(root)]
    for folder, load in (("subjects", load_subject), ("objects", load_object)):
        stems = sorted(n[:-5] for n in os.listdir(root / folder) if n.endswith(".yaml")) \
            if (root / folder).is_dir() else []
        for stem in stems:
            try:
                loaded = load(root, stem)
            except InputError as exc:
                messages.append(str(exc))
                continue
            if folder == "objects":
                objects.append(loaded)
    return messages, list(motions.values()), objects, planned, odd


def run_case(case: Case, base: Path, work: Path) -> Result:
    """Mutate and load one case in this process (the worker's body)."""
    root = work / f"case{case.id}" / "raw"
    mutations = tuple(mutate(case, base, root))
    began = time.perf_counter()
    try:
        messages, motions, objects, planned, odd = _load_everything(root)
        escapes = odd + _escapes(motions, objects, planned, root)
    except MemoryError:
        return Result(case, "memory", "MemoryError", mutations=mutations)
    except Exception as exc:  # the point: any other exception is a crash
        return Result(case, "crash", f"{type(exc).__name__}: {exc}"[:300], _crash_site(exc),
                      mutations, time.perf_counter() - began)
    finally:
        shutil.rmtree(work / f"case{case.id}", ignore_errors=True)
    seconds = time.perf_counter() - began
    unclear = [m for m in messages if not _named_in(m, root)]
    if escapes:
        outcome, detail = "escape", "; ".join(escapes)
    elif unclear:
        outcome, detail = "unclear", unclear[0]
    else:
        outcome, detail = ("rejected", messages[0]) if messages else ("accepted", "")
    return Result(case, outcome, detail[:300], mutations=mutations, seconds=seconds)


def _worker(base: Path, work: Path, memory_mb: int) -> None:
    """Answer one JSON line per case read from stdin."""
    resource.setrlimit(resource.RLIMIT_AS, (memory_mb << 20, memory_mb << 20))
    for line in sys.stdin:
        request = json.loads(line)
        result = run_case(Case(request["id"], request["seed"]), base, work)
        answer = {"outcome": result.outcome, "detail": result.detail, "site": result.site,
                  "mutations": list(result.mutations), "seconds": result.seconds}
        print(json.dumps(answer), flush=True)


class _Worker(Worker[Case, Result]):
    """A worker process loading mutants of ``base`` made in ``work``."""

    def __init__(self, base: Path, work: Path, memory_mb: int) -> None:
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
        super().__init__(
            [sys.executable, __file__, "worker", str(base), str(work), str(memory_mb)], env)
        self.base, self.work = base, work

    def request(self, case: Case) -> dict[str, Any]:
        return {"id": case.id, "seed": case.seed}

    def result(self, case: Case, answer: dict[str, Any]) -> Result:
        return Result(case, answer["outcome"], answer["detail"], answer["site"],
                      tuple(answer["mutations"]), answer["seconds"])

    def lost(self, case: Case, outcome: str, detail: str) -> Result:
        return Result(case, outcome, detail, mutations=_described(case, self.base, self.work))


def run_cases(
    cases: Iterable[Case],
    base: Path,
    work: Path,
    *,
    workers: int = 2,
    timeout_s: float = TIMEOUT_S,
    memory_mb: int = MEMORY_MB,
) -> list[Result]:
    """Every case loaded by a pool of `workers` processes (each limited to `memory_mb` of
    address space, `timeout_s` per case); results in case order. A worker that hangs or dies
    is replaced; the case is then a hang or a death."""
    start = partial(_Worker, base, work, memory_mb)
    return run_pool(cases, start, workers=workers, timeout_s=timeout_s)


def _described(case: Case, base: Path, work: Path) -> tuple[str, ...]:
    """The mutations of a case whose worker gave no answer (made again, not loaded)."""
    shutil.rmtree(work / f"case{case.id}", ignore_errors=True)
    try:
        return tuple(mutate(case, base, work / f"case{case.id}" / "raw"))
    finally:
        shutil.rmtree(work / f"case{case.id}", ignore_errors=True)


def tally(results: Iterable[Result]) -> dict[str, int]:
    """Number of results per outcome, every outcome listed."""
    counts = Counter(r.outcome for r in results)
    return {outcome: counts[outcome] for outcome in OUTCOMES}


def by_mutator(results: Iterable[Result]) -> dict[str, Counter[str]]:
    """Outcomes per mutator (a case with two mutations counts for both)."""
    table: dict[str, Counter[str]] = {}
    for result in results:
        for mutation in result.mutations:
            table.setdefault(mutation.split(":")[0], Counter())[result.outcome] += 1
    return dict(sorted(table.items()))


def failures(results: Sequence[Result]) -> list[Result]:
    """The results that are bugs of the loader."""
    return [r for r in results if r.outcome in FAILURES]


if __name__ == "__main__" and sys.argv[1:2] == ["worker"]:
    _worker(Path(sys.argv[2]), Path(sys.argv[3]), int(sys.argv[4]))
