"""The documents of a release: README, LICENSE, CITATION.cff, datapackage.json, croissant.json
and the DuckDB views script.

Pure functions from the dataset description (``dataset.yaml``), the release date and the
published tables (names, row counts, bytes, SHA-256) to text; schemas, descriptions and units
come from :mod:`motiondb.db.tables`. Templates live in ``config/release/``.
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import jinja2
import pyarrow as pa
import yaml

from motiondb.db.tables import TABLES
from motiondb.raw.records import DatasetInfo
from motiondb.resources import CONFIG_DIR

TEMPLATE_DIR = CONFIG_DIR / "release"
PARQUET_MEDIA_TYPE = "application/vnd.apache.parquet"
CROISSANT_PARQUET = "application/x-parquet"

# Unit of a column from its name's suffix (motiondb.db.tables puts units in column names).
_UNIT_SUFFIXES = (
    ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_kgm2ps", "kg·m²/s"),
    ("_radps", "rad/s"),
    ("_rad", "rad"),
    ("_nm", "N·m"),
    ("_kg", "kg"),
    ("_hz", "Hz"),
    ("_years", "year"),
    ("_m", "m"),
    ("_s", "s"),
    ("_n", "N"),
)
_FRICTIONLESS_TYPES = {
    pa.string(): "string",
    pa.float64(): "number",
    pa.int32(): "integer",
    pa.int64(): "integer",
    pa.bool_(): "boolean",
}
_CROISSANT_TYPES = {
    pa.string(): "sc:Text",
    pa.float64(): "sc:Float",
    pa.int32(): "sc:Integer",
    pa.int64(): "sc:Integer",
    pa.bool_(): "sc:Boolean",
}
# The JSON-LD context of Croissant 1.0 (MLCommons Croissant specification, section "@context").
CROISSANT_CONTEXT: dict[str, Any] = {
    "@language": "en",
    "@vocab": "https://schema.org/",
    "citeAs": "cr:citeAs",
    "column": "cr:column",
    "conformsTo": "dct:conformsTo",
    "cr": "http://mlcommons.org/croissant/",
    "rai": "http://mlcommons.org/croissant/RAI/",
    "data": {"@id": "cr:data", "@type": "@json"},
    "dataType": {"@id": "cr:dataType", "@type": "@vocab"},
    "dct": "http://purl.org/dc/terms/",
    "equivalentProperty": "cr:equivalentProperty",
    "examples": {"@id": "cr:examples", "@type": "@json"},
    "extract": "cr:extract",
    "field": "cr:field",
    "fileProperty": "cr:fileProperty",
    "fileObject": "cr:fileObject",
    "fileSet": "cr:fileSet",
    "format": "cr:format",
    "includes": "cr:includes",
    "isLiveDataset": "cr:isLiveDataset",
    "jsonPath": "cr:jsonPath",
    "key": "cr:key",
    "md5": "cr:md5",
    "parentField": "cr:parentField",
    "path": "cr:path",
    "recordSet": "cr:recordSet",
    "references": "cr:references",
    "regex": "cr:regex",
    "repeated": "cr:repeated",
    "replace": "cr:replace",
    "samplingRate": "cr:samplingRate",
    "sc": "https://schema.org/",
    "separator": "cr:separator",
    "source": "cr:source",
    "subField": "cr:subField",
    "transform": "cr:transform",
}


@dataclass(frozen=True)
class PublishedTable:
    """A table of the release: name, path in the release (for a partitioned table the glob of
    its parts ``tables/<name>/*.parquet``), rows, bytes, SHA-256 (of a one-file table), and
    the paths of a partitioned table's parts."""

    name: str
    path: str
    rows: int
    bytes: int
    sha256: str | None
    parts: tuple[str, ...] = ()


@dataclass(frozen=True)
class License:
    """A dataset license: SPDX id, full name, URL of the legal text, plain summary."""

    id: str
    name: str
    url: str
    summary: str | None = None


@dataclass(frozen=True)
class ArchiveSummary:
    """What the README says about one archive: file name, file count, motions."""

    file: str
    files: int
    motions: tuple[str, ...] = ()


def slug(name: str) -> str:
    """A file-name-safe lower-case form of a name (``MotionDB sample`` → ``motiondb-sample``)."""
    text = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")
    return text or "dataset"


def unit_of(column: str) -> str | None:
    """The unit a column name declares by its suffix (``height_m`` → ``m``), or None."""
    if column == "bytes":
        return "byte"
    for suffix, unit in _UNIT_SUFFIXES:
        if column.endswith(suffix):
            return unit
    return None


@cache
def _licenses() -> dict[str, dict[str, str]]:
    return yaml.safe_load((TEMPLATE_DIR / "licenses.yaml").read_text())


def license_of(spdx_id: str) -> License:
    """The license an SPDX identifier names (unknown ids point to their SPDX page)."""
    known = _licenses().get(spdx_id)
    if known is None:
        return License(spdx_id, spdx_id, f"https://spdx.org/licenses/{spdx_id}.html")
    return License(spdx_id, known["name"], known["url"], known.get("summary"))


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        autoescape=False,
    )


def _common(info: DatasetInfo, date: str) -> dict[str, Any]:
    return {
        "name": info.name,
        "version": info.version,
        "date": date,
        "description": info.description,
        "homepage": info.homepage,
        "license_id": info.license,
        "license": license_of(info.license),
        "citation_text": info.citation.text,
        "doi": info.citation.doi,
        "institutions": info.institutions,
    }


def readme(
    info: DatasetInfo,
    date: str,
    root: str,
    tables: Sequence[PublishedTable],
    metadata: ArchiveSummary,
    parts: Sequence[ArchiveSummary],
) -> str:
    """The release's README.md."""
    rows = [
        {"name": t.name, "rows": t.rows, "description": TABLES[t.name].description}
        for t in tables
    ]
    units = [f"`{suffix}` ({unit})" for suffix, unit in _UNIT_SUFFIXES]
    return _environment().get_template("README.md.j2").render(
        **_common(info, date), root=root, tables=rows, metadata=metadata, parts=parts,
        units=units,
    )


def license_text(info: DatasetInfo, date: str) -> str:
    """The release's LICENSE file: the dataset license by name and URL, and how to cite."""
    return _environment().get_template("LICENSE.j2").render(**_common(info, date))


def citation_cff(info: DatasetInfo, date: str) -> str:
    """The release's CITATION.cff (Citation File Format 1.2.0)."""
    return _environment().get_template("CITATION.cff.j2").render(**_common(info, date))


def _field_type(table: str, field: pa.Field, types: Mapping[pa.DataType, str]) -> str:
    try:
        return types[field.type]
    except KeyError:
        raise ValueError(
            f"table {table}: column {field.name} has unsupported type {field.type}"
        ) from None


def datapackage(info: DatasetInfo, date: str, tables: Sequence[PublishedTable]) -> dict:
    """Frictionless Data Package descriptor of the release's tables."""
    licence = license_of(info.license)
    resources = []
    for published in tables:
        table = TABLES[published.name]
        fields = []
        for column, field in zip(table.columns, table.schema, strict=True):
            entry: dict[str, Any] = {
                "name": column.name,
                "type": _field_type(table.name, field, _FRICTIONLESS_TYPES),
                "description": column.description,
            }
            if unit_of(column.name):
                entry["unit"] = unit_of(column.name)
            if not column.nullable:
                entry["constraints"] = {"required": True}
            fields.append(entry)
        resource: dict[str, Any] = {
            "name": table.name,
            "path": list(published.parts) if published.parts else published.path,
            "format": "parquet",
            "mediatype": PARQUET_MEDIA_TYPE,
            "bytes": published.bytes,
        }
        if published.sha256:  # a multipart resource has a checksum per part in the manifests
            resource["hash"] = f"sha256:{published.sha256}"
        resources.append({**resource, "description": table.description,
                          "schema": {"fields": fields, "primaryKey": list(table.primary_key)}})
    descriptor: dict[str, Any] = {
        "name": slug(info.name),
        "title": info.name,
        "version": info.version,
        "created": f"{date}T00:00:00Z",
        "licenses": [{"name": licence.id, "path": licence.url, "title": licence.name}],
        "contributors": [{"title": i.name, "role": "publisher"} for i in info.institutions],
        "resources": resources,
    }
    if info.description:
        descriptor["description"] = info.description
    if info.homepage:
        descriptor["homepage"] = info.homepage
    return descriptor


def croissant(info: DatasetInfo, date: str, tables: Sequence[PublishedTable]) -> dict:
    """MLCommons Croissant 1.0 metadata (JSON-LD) of the release's tables."""
    distribution, record_sets = [], []
    for published in tables:
        table = TABLES[published.name]
        file_id = published.path
        if published.parts:  # a partitioned table: its parts as one file set
            kind = "fileSet"
            distribution.append({
                "@type": "cr:FileSet",
                "@id": file_id,
                "name": published.path,
                "description": f"The {table.name} table as Parquet, a file per batch of "
                               "motions.",
                "encodingFormat": CROISSANT_PARQUET,
                "includes": published.path,
            })
        else:
            kind = "fileObject"
            distribution.append({
                "@type": "cr:FileObject",
                "@id": file_id,
                "name": published.path,
                "description": f"The {table.name} table as Parquet.",
                "contentUrl": published.path,
                "contentSize": f"{published.bytes} B",
                "encodingFormat": CROISSANT_PARQUET,
                "sha256": published.sha256,
            })
        fields = []
        for column, field in zip(table.columns, table.schema, strict=True):
            unit = unit_of(column.name)
            fields.append({
                "@type": "cr:Field",
                "@id": f"{table.name}/{column.name}",
                "name": column.name,
                "description": column.description + (f" [unit: {unit}]" if unit else ""),
                "dataType": _field_type(table.name, field, _CROISSANT_TYPES),
                "source": {kind: {"@id": file_id}, "extract": {"column": column.name}},
            })
        record_sets.append({
            "@type": "cr:RecordSet",
            "@id": table.name,
            "name": table.name,
            "description": table.description,
            "key": [{"@id": f"{table.name}/{key}"} for key in table.primary_key],
            "field": fields,
        })
    licence = license_of(info.license)
    metadata: dict[str, Any] = {
        "@context": CROISSANT_CONTEXT,
        "@type": "sc:Dataset",
        "conformsTo": "http://mlcommons.org/croissant/1.0",
        "name": info.name,
        "description": info.description or info.name,
        "version": info.version,
        "datePublished": date,
        "license": licence.url,
        "citeAs": info.citation.text,
        "creator": [{"@type": "sc:Organization", "name": i.name} for i in info.institutions],
        "distribution": distribution,
        "recordSet": record_sets,
    }
    if info.homepage:
        metadata["url"] = info.homepage
    if info.citation.doi:
        metadata["sameAs"] = f"https://doi.org/{info.citation.doi}"
    return metadata


def _sql_string(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def _sql_name(name: str) -> str:
    return '"' + name.replace('"', '""') + '"'


def views_sql(info: DatasetInfo, tables: Sequence[PublishedTable]) -> str:
    """A DuckDB script creating one view per table over ``tables/<name>.parquet`` (or the parts
    ``tables/<name>/*.parquet``), commented with the table and column descriptions (units
    included)."""
    lines = [
        f"-- DuckDB views over the Parquet tables of {info.name} {info.version}.",
        "-- Run in the release folder: duckdb motiondb.duckdb -c \".read views.sql\"",
        "-- The views read tables/ relative to the release folder: start DuckDB in it, or",
        "-- elsewhere first SET file_search_path = '<release folder>' (DuckDB tries the",
        "-- working directory first and never the database file's folder).",
    ]
    for published in tables:
        table = TABLES[published.name]
        view = _sql_name(table.name)
        lines += [
            "",
            f"CREATE OR REPLACE VIEW {view} AS "
            f"SELECT * FROM read_parquet({_sql_string(published.path)});",
            f"COMMENT ON VIEW {view} IS {_sql_string(table.description)};",
        ]
        lines += [
            f"COMMENT ON COLUMN {view}.{_sql_name(c.name)} IS {_sql_string(c.description)};"
            for c in table.columns
        ]
    return "\n".join(lines) + "\n"


def to_json(document: Mapping) -> str:
    """Deterministic JSON text of a document (key order as built, UTF-8, trailing newline)."""
    return json.dumps(document, indent=1, ensure_ascii=False) + "\n"
