"""Ingestion of one motion: validate its metadata, read its C3D, probe its videos, and turn
them into per-motion tables (markers, analog, force plates, IMU, events) in SI units.

Expected failures (bad metadata, unreadable or inconsistent files) do not raise: the result
carries ``status = "failed"`` and an error naming the file, so that the workflow reports the
motion and goes on with the others.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path, PurePosixPath

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from motiondb import privacy
from motiondb.db import tables
from motiondb.errors import InputError
from motiondb.files import sha256
from motiondb.formats import c3d
from motiondb.formats.obj import part_bounds, read_obj
from motiondb.layout import raw_motion_file, raw_path, stage_tables
from motiondb.manifest import (
    FileEntry,
    Manifest,
    ObjectEntry,
    ObjectMarker,
    SubjectEntry,
    VideoEntry,
)
from motiondb.media import video
from motiondb.raw.folder import MOTIONS_DIR, RawFolder
from motiondb.raw.loader import load_motion
from motiondb.raw.planning import blur_overrides_of, published_source
from motiondb.raw.records import MotionFile, MotionSpec, ObjectModel, Subject
from motiondb.recon.objects import layout_warning

_IMU_CHANNEL = re.compile(r"^(?P<sensor>.+)\.(?P<kind>Acc|Gyr)(?P<axis>[XYZ])$")
_FORCE_CHANNEL = re.compile(r"^(?P<sensor>.+)\.F(?P<axis>[xyzXYZ])$")
_FORCE_UNITS = {"N": 1.0, "kN": 1000.0, "mN": 1e-3}


@dataclass(frozen=True)
class MotionIngest:
    """Result of ingesting one motion: its manifest, its per-motion tables
    (:func:`motiondb.layout.stage_tables` of ``ingest``) and the markers of its subjects'
    static trials (internal: never published; None without static trials)."""

    manifest: Manifest
    tables: dict[str, pa.Table]
    static_markers: pa.Table | None = None


def static_markers(motion_id: str, spec: MotionSpec) -> pa.Table | None:
    """The markers of the subjects' static trials in the long ``markers`` layout (entity: the
    subject; only the markers of its prefix), None when no subject has one."""
    parts = []
    for subject in spec.subjects:
        if subject.static_trial is None:
            continue
        recording = c3d.read_c3d(subject.static_trial.source)
        owner = [subject.id if _norm_prefix(p) == _norm_prefix(subject.prefix) else None
                 for p in recording.prefixes]
        table = markers_table(motion_id, recording, owner)
        parts.append(table.filter(pc.equal(table["entity_id"], subject.id)))
    return pa.concat_tables(parts) if parts else None


PER_MOTION_TABLES = stage_tables("ingest")


def failed_ingest(motion_id: str, error: InputError | str,
                  known: Manifest | None = None) -> MotionIngest:
    """The result of a motion whose ingestion failed: what was ``known`` of it, the error, and
    empty tables."""
    manifest = replace(known or Manifest(motion_id, "failed"), status="failed", error=str(error))
    return MotionIngest(manifest, {name: tables.empty(name) for name in PER_MOTION_TABLES})


def _norm_prefix(prefix: str) -> str:
    return prefix.strip().rstrip(":").strip()


def _shares_labels(labels: list[str], marker_set: tuple[str, ...]) -> bool:
    """Whether any label is in the marker set (case-insensitively, as marker set detection)."""
    return bool({label.upper() for label in labels} & {label.upper() for label in marker_set})


def _prefix_error(
    recording: c3d.C3DRecording,
    spec: MotionSpec,
    index: int,
    mine: list[str],
    owner: list[str | None],
    marker_sets: Mapping[str, tuple[str, ...]],
) -> InputError | None:
    """Why ``subjects[index]``, whose marker labels ``mine`` (those with its prefix) share no
    label with its marker set, has the wrong prefix: markers of a prefix no subject declares
    match a marker set. None when none does."""
    subject = spec.subjects[index]
    declared = {_norm_prefix(s.prefix) for s in spec.subjects}
    groups: dict[str, list[str]] = {}
    for prefix, label, entity in zip(recording.prefixes, recording.labels, owner, strict=True):
        if entity is None and _norm_prefix(prefix) not in declared:
            groups.setdefault(prefix, []).append(label)
    matches = {p: c3d.detect_marker_set(labels, marker_sets) for p, labels in groups.items()}
    found = {p: match for p, match in matches.items() if match.name is not None}
    if not found:
        return None
    best = max(found, key=lambda p: (found[p].name == subject.marker_set, len(found[p].matched)))
    own = (
        f"its {len(mine)} markers with prefix {json.dumps(subject.prefix)} share no label "
        f"with marker set {subject.marker_set!r}"
        if mine
        else f"no marker label carries its prefix {json.dumps(subject.prefix)}"
    )
    others = "; ".join(
        f"prefix {json.dumps(p)}: {len(groups[p])} markers, best marker set "
        f"{m.name} ({len(m.matched)} matched)"
        for p, m in found.items()
    )
    return InputError(
        spec.folder / "motion.yaml",
        f"subject {subject.id}: in {spec.c3d.path}, {own}, but labels with other prefixes "
        f"match a marker set ({others}); write prefix: {json.dumps(best)} under "
        f"subjects[{index}] in motions/{spec.id}/motion.yaml",
        field=f"subjects[{index}].prefix",
    )


def assign_markers(
    recording: c3d.C3DRecording,
    spec: MotionSpec,
    object_models: Mapping[str, ObjectModel],
    marker_sets: Mapping[str, tuple[str, ...]],
) -> tuple[list[str | None], list[dict], list[str]]:
    """Entity (subject or object id) of every marker column, per-entity facts and warnings
    (including near-symmetric object marker layouts, whose poses are ambiguous).

    Raises InputError (motion.yaml, ``subjects[i].prefix``) when a subject's markers share no
    label with its marker set while markers of a prefix no subject declares match one: the
    prefix is missing or wrong (CMU and HDM05 files prefix every label, ``TakeoMonday:LFHD``).
    """
    owner: list[str | None] = [None] * len(recording.labels)
    facts: list[dict] = []
    warnings: list[str] = []
    for obj in spec.objects:
        model = object_models[obj.id]
        names = {m.name for m in model.markers}
        symmetric = layout_warning(obj.id, np.array([m.position_m for m in model.markers]))
        if symmetric:
            warnings.append(symmetric)
        found = [
            i
            for i, (p, label) in enumerate(zip(recording.prefixes, recording.labels, strict=True))
            if _norm_prefix(p) == _norm_prefix(obj.prefix) and label in names
        ]
        for i in found:
            owner[i] = obj.id
        if len(found) < 3:
            warnings.append(f"object {obj.id}: only {len(found)} of its markers in the C3D file")
        facts.append(
            {"kind": "object", "id": obj.id, "prefix": obj.prefix, "n_markers": len(found)}
        )
    for index, subject in enumerate(spec.subjects):
        mine = [
            i
            for i, p in enumerate(recording.prefixes)
            if owner[i] is None and _norm_prefix(p) == _norm_prefix(subject.prefix)
        ]
        for i in mine:
            owner[i] = subject.id
        labels = [recording.labels[i] for i in mine]
        if not _shares_labels(labels, marker_sets.get(subject.marker_set, ())):
            error = _prefix_error(recording, spec, index, labels, owner, marker_sets)
            if error is not None:
                raise error
        match = c3d.detect_marker_set(labels, marker_sets)
        if not mine:
            warnings.append(f"subject {subject.id}: no markers with prefix {subject.prefix!r}")
        elif match.name != subject.marker_set:
            best = "no known marker set" if match.name is None else f"{match.name!r} best"
            warnings.append(
                f"subject {subject.id}: declared marker set {subject.marker_set!r} "
                f"but the labels match {best}"
            )
        expected = set(marker_sets.get(subject.marker_set, ()))
        missing = sorted(expected - set(labels))
        unknown = sorted(set(labels) - expected)
        if missing:
            warnings.append(
                f"subject {subject.id}: markers of {subject.marker_set} missing: "
                + ", ".join(missing)
            )
        if unknown:
            warnings.append(
                f"subject {subject.id}: markers not in {subject.marker_set} "
                "(kept): " + ", ".join(map(c3d.printable, unknown))
            )
        facts.append(
            {
                "kind": "subject",
                "id": subject.id,
                "prefix": subject.prefix,
                "marker_set": subject.marker_set,
                "detected_marker_set": match.name,
                "n_markers": len(mine),
            }
        )
    stray = [
        c3d.printable(f"{p}:{label}" if p else label)
        for p, label, o in zip(recording.prefixes, recording.labels, owner, strict=True)
        if o is None
    ]
    if stray:
        warnings.append("markers of no subject or object (kept): " + ", ".join(stray))
    return owner, facts, warnings


def markers_table(motion_id: str, recording: c3d.C3DRecording, owner: list[str | None]) -> pa.Table:
    """Long marker table of a recording."""
    n_frames, n_markers = recording.markers.shape[:2]
    xyz = recording.markers.reshape(-1, 3)
    return tables.to_arrow(
        "markers",
        {
            "motion_id": [motion_id] * (n_frames * n_markers),
            "entity_id": owner * n_frames,
            "frame": np.repeat(np.arange(n_frames, dtype=np.int32), n_markers),
            "time_s": np.repeat(recording.times, n_markers),
            "marker": list(recording.labels) * n_frames,
            "x_m": xyz[:, 0],
            "y_m": xyz[:, 1],
            "z_m": xyz[:, 2],
        },
    )


def analog_table(motion_id: str, recording: c3d.C3DRecording) -> pa.Table:
    """Long analog table: every channel in its stored unit."""
    analog = recording.analog
    n, k = analog.data.shape
    return tables.to_arrow(
        "analog",
        {
            "motion_id": [motion_id] * (n * k),
            "channel": [label for label in analog.labels for _ in range(n)],
            "unit": [unit for unit in analog.units for _ in range(n)],
            "sample": np.tile(np.arange(n, dtype=np.int32), k),
            "time_s": np.tile(recording.analog_times, k),
            "value": analog.data.T.reshape(-1),
        },
    )


def force_plate_table(motion_id: str, recording: c3d.C3DRecording) -> pa.Table:
    """Force plate ground reactions in the lab frame."""
    columns: dict[str, list] = {f.name: [] for f in tables.TABLES["force_plates"].schema}
    for plate in recording.force_plates:
        n = plate.forces.shape[0]
        columns["motion_id"] += [motion_id] * n
        columns["plate"] += [plate.number] * n
        columns["sample"] += list(range(n))
        columns["time_s"] += recording.analog_times[:n].tolist()
        for i, a in enumerate("xyz"):
            columns[f"f{a}_n"] += plate.forces[:, i].tolist()
            columns[f"m{a}_nm"] += plate.moments[:, i].tolist()
            columns[f"cop_{a}_m"] += plate.cop[:, i].tolist()
        columns["tz_nm"] += plate.free_moment[:, 2].tolist()
    return tables.to_arrow("force_plates", columns)


def _sensor_table(
    name: str, motion_id: str, recording: c3d.C3DRecording,
    sensors: Mapping[str, Mapping[str, np.ndarray]],
) -> pa.Table:
    """Per-sample table ``name`` of sensors (sensor → value column → analog samples); value
    columns a sensor lacks are NaN."""
    columns: dict[str, list] = {f.name: [] for f in tables.TABLES[name].schema}
    values = [c for c in columns if c not in ("motion_id", "sensor", "sample", "time_s")]
    n = recording.analog.n_samples
    for sensor, channels in sorted(sensors.items()):
        columns["motion_id"] += [motion_id] * n
        columns["sensor"] += [sensor] * n
        columns["sample"] += list(range(n))
        columns["time_s"] += recording.analog_times.tolist()
        for column in values:
            found = channels.get(column)
            columns[column] += found.tolist() if found is not None else [float("nan")] * n
    return tables.to_arrow(name, columns)


def imu_table(motion_id: str, recording: c3d.C3DRecording) -> pa.Table:
    """IMU streams from analog channels labelled ``<sensor>.Acc{X,Y,Z}`` / ``.Gyr{X,Y,Z}``."""
    sensors: dict[str, dict[str, np.ndarray]] = {}
    units = {"acc": "mps2", "gyr": "radps"}
    for i, label in enumerate(recording.analog.labels):
        match = _IMU_CHANNEL.match(label)
        if match:
            kind = match["kind"].lower()
            column = f"{kind}_{match['axis'].lower()}_{units[kind]}"
            sensors.setdefault(match["sensor"], {})[column] = recording.analog.data[:, i]
    return _sensor_table("imu", motion_id, recording, sensors)


def force_sensor_table(motion_id: str, recording: c3d.C3DRecording) -> pa.Table:
    """External 3-axis force sensors (e.g. a hand-held push sensor) from analog channels
    labelled ``<sensor>.Fx/Fy/Fz`` in N (other force units are converted)."""
    sensors: dict[str, dict[str, np.ndarray]] = {}
    for i, (label, unit) in enumerate(zip(recording.analog.labels, recording.analog.units,
                                          strict=True)):
        match = _FORCE_CHANNEL.match(label)
        if match:
            scale = _FORCE_UNITS.get(unit.strip(), 1.0)
            sensors.setdefault(match["sensor"], {})[f"f{match['axis'].lower()}_n"] = (
                recording.analog.data[:, i] * scale
            )
    return _sensor_table("force_sensors", motion_id, recording, sensors)


def resample_to_frames(
    values: np.ndarray, analog_times: np.ndarray, frame_times: np.ndarray, per_frame: int
) -> np.ndarray:
    """Analog samples (n, ...) averaged over one frame period (``per_frame`` samples) centred
    on each sample (a boxcar low-pass against aliasing; one-sided at the ends), then linearly
    interpolated at the frame times; NaN where a window holds a NaN or a frame lies outside
    the analog data."""
    values = np.asarray(values, dtype=float).reshape(len(values), -1)
    out = np.full((len(frame_times), values.shape[1]), np.nan)
    if len(analog_times) == 0:
        return out
    width = max(1, min(per_frame, len(values)))
    # one frame period centred on the sample: an odd window, half weights at its ends if even
    kernel = np.ones(width + 1 - width % 2)
    if width % 2 == 0:
        kernel[[0, -1]] = 0.5
    count = np.convolve(np.ones(len(values)), kernel, mode="same")  # shorter at the ends
    smooth = np.stack(
        [np.convolve(column, kernel, mode="same") / count for column in values.T], axis=1
    )
    inside = (frame_times >= analog_times[0]) & (frame_times <= analog_times[-1])
    for c in range(values.shape[1]):
        out[inside, c] = np.interp(frame_times[inside], analog_times, smooth[:, c])
    return out


def sensor_frames_table(motion_id: str, produced: dict[str, pa.Table],
                        recording: c3d.C3DRecording) -> pa.Table:
    """Force plate, force sensor and IMU streams resampled onto the capture's frame times."""
    columns: dict[str, list] = {f.name: [] for f in tables.TABLES["sensor_frames"].schema}
    frame_times = recording.times
    per_frame = round(recording.analog.rate_hz / recording.rate_hz) if recording.rate_hz else 1
    sources = (("force_plates", "plate", "plate", "force_plate"),
               ("force_sensors", "sensor", "", "force_sensor"), ("imu", "sensor", "", "imu"))
    for table_name, key, label, kind in sources:
        table = produced[table_name]
        if table.num_rows == 0:
            continue
        quantities = [f.name for f in tables.TABLES[table_name].schema
                      if f.name not in ("motion_id", key, "sample", "time_s")]
        frame = table.to_pandas()
        for source, rows in frame.groupby(key, sort=True):
            rows = rows.sort_values("sample")
            resampled = resample_to_frames(rows[quantities].to_numpy(), rows.time_s.to_numpy(),
                                           frame_times, per_frame)
            name = f"{label}{source}"
            for q, quantity in enumerate(quantities):
                columns["motion_id"] += [motion_id] * len(frame_times)
                columns["kind"] += [kind] * len(frame_times)
                columns["source"] += [name] * len(frame_times)
                columns["quantity"] += [quantity] * len(frame_times)
                columns["frame"] += list(range(len(frame_times)))
                columns["time_s"] += frame_times.tolist()
                columns["value"] += resampled[:, q].tolist()
    return tables.to_arrow("sensor_frames", columns)


def events_table(motion_id: str, recording: c3d.C3DRecording) -> pa.Table:
    """Events of the C3D file."""
    events = sorted(recording.events, key=lambda e: (e.time_s, e.context, e.label))
    return tables.to_arrow(
        "events",
        {
            "motion_id": [motion_id] * len(events),
            "label": [e.label for e in events],
            "context": [e.context for e in events],
            "time_s": [e.time_s for e in events],
        },
    )


def _videos(spec: MotionSpec, duration_s: float) -> tuple[list[VideoEntry], list[str]]:
    facts, warnings = [], []
    for file in spec.files:
        if file.kind != "video":
            continue
        info = video.probe(file.source)
        problems = video.check_sync(info, file.sync_offset_s or 0.0, duration_s)
        warnings += [f"{file.path}: {p}" for p in problems]
        facts.append(VideoEntry(file.path, file.camera, info.codec, info.width, info.height,
                                info.fps, info.n_frames, info.duration_s, file.sync_offset_s,
                                not problems))
    return facts, warnings


def _file_entry(root: Path, motion_id: str, file: MotionFile,
                checksums: Mapping[str, dict]) -> FileEntry:
    facts = checksums.get(file.path, {})
    overrides = None
    if file.kind == "video":  # <stem>.blur.yaml beside the listed path, where its link leads
        beside = blur_overrides_of(PurePosixPath(f"{MOTIONS_DIR}/{motion_id}/{file.path}"))
        if (root / beside).exists():
            overrides = str(published_source(root, beside))
    return FileEntry(file.path, file.kind, file.visibility, str(file.source), facts.get("bytes"),
                     facts.get("sha256"), file.sync_offset_s, file.camera, overrides)


def _known(root: Path, spec: MotionSpec, subject: Callable[[str], Subject],
           object_model: Callable[[str], ObjectModel],
           documents: Mapping[str, tuple[Path, Mapping]],
           checksums: Mapping[str, dict], withheld: tuple[dict, ...]) -> Manifest:
    """The manifest of a motion whose metadata loaded (capture facts still unknown)."""
    subjects = []
    for s in spec.subjects:
        record = subject(s.id)
        document = documents.get(s.marker_set)
        subjects.append(SubjectEntry(
            s.id, record.height_m, record.mass_kg, s.marker_set, s.prefix,
            _file_entry(root, spec.id, s.static_trial, checksums) if s.static_trial else None,
            raw_path(document[0].relative_to(root).as_posix()) if document else None,
            document[1] if document else None))
    objects = []
    for o in spec.objects:
        model = object_model(o.id)
        parts = ()
        if model.kind == "environment":
            parts = tuple(part_bounds(*read_obj(str(model.mesh_source))))
        objects.append(ObjectEntry(
            o.id, model.kind,
            tuple(ObjectMarker(m.name, tuple(m.position_m)) for m in model.markers),
            o.prefix, parts))
    return Manifest(
        spec.id, "ok", raw_root=str(root), date=spec.date.isoformat(), session=spec.session,
        institution=spec.institution, project=spec.project,
        subjects=tuple(subjects), objects=tuple(objects),
        files=tuple(_file_entry(root, spec.id, f, checksums) for f in spec.files),
        withheld=withheld)


def ingest_motion(
    root: str | Path,
    motion_id: str,
    *,
    marker_sets: Mapping[str, tuple[str, ...] | InputError],
    object_model: Callable[[str], ObjectModel],
    subject: Callable[[str], Subject],
    documents: Mapping[str, tuple[Path, Mapping]] | None = None,
    folder: RawFolder | None = None,
) -> MotionIngest:
    """Validate and read one motion of the raw dataset at ``root``: its capture (the
    description is motiondb.raw.description's).

    ``marker_sets`` maps every marker set a motion may name to its labels, or to the error of
    its file (a dataset's own marker set with problems: a motion that names it fails with
    them); ``documents`` holds the validated files of the dataset's own sets (id → (file,
    document); :mod:`motiondb.raw.markersets`), which go into the manifest.
    ``object_model(object_id)`` gives an object's model (marker names and positions),
    ``subject(subject_id)`` a subject (its size goes into the manifest; its private values
    must not be in the motion's public metadata or files: such a motion fails, see
    :func:`privacy_findings`). ``folder``: the raw folder as already listed (a batch's
    motions share it; see :func:`motiondb.raw.loader.load_motion`).
    """
    root = Path(root)
    try:
        spec = load_motion(root, motion_id, marker_sets=tuple(marker_sets), capture=True,
                           folder=folder)
    except InputError as exc:
        return failed_ingest(motion_id, exc)
    checksums, withheld = file_facts(spec)
    try:
        known = _known(root, spec, subject, object_model, documents or {}, checksums, withheld)
    except InputError as exc:
        return failed_ingest(motion_id, exc, Manifest(motion_id, "failed", withheld=withheld))
    broken = [marker_sets[s.marker_set] for s in spec.subjects
              if isinstance(marker_sets[s.marker_set], InputError)]
    if broken:
        return failed_ingest(motion_id, broken[0], known)
    labels = {name: value for name, value in marker_sets.items() if isinstance(value, tuple)}
    gate = privacy.Gate([v for s in spec.subjects
                         for v in privacy.private_values_of(s.id, subject(s.id).private)])
    leaks = privacy_findings(spec, gate)
    if leaks:  # nothing of the motion's metadata is kept: it would publish the value
        return failed_ingest(motion_id, "privacy gate: " + "; ".join(map(str, leaks)),
                             Manifest(motion_id, "failed", withheld=withheld))
    try:
        recording = c3d.read_c3d(spec.c3d.source)
        owner, entities, warnings = assign_markers(
            recording, spec, {o.id: object_model(o.id) for o in spec.objects}, labels
        )
        videos, video_warnings = _videos(spec, recording.duration_s)
        static = static_markers(motion_id, spec)
    except InputError as exc:
        return failed_ingest(motion_id, exc, known)
    produced = {
        "markers": markers_table(motion_id, recording, owner),
        "analog": analog_table(motion_id, recording),
        "force_plates": force_plate_table(motion_id, recording),
        "force_sensors": force_sensor_table(motion_id, recording),
        "imu": imu_table(motion_id, recording),
        "events": events_table(motion_id, recording),
    }
    produced["sensor_frames"] = sensor_frames_table(motion_id, produced, recording)
    facts = {(e["kind"], e["id"]): e for e in entities}
    manifest = replace(
        known,
        warnings=(*recording.warnings, *warnings, *video_warnings),
        subjects=tuple(replace(s, detected_marker_set=facts[("subject", s.id)].get(
                                   "detected_marker_set"),
                               n_markers=facts[("subject", s.id)]["n_markers"])
                       for s in known.subjects),
        objects=tuple(replace(o, n_markers=facts[("object", o.id)]["n_markers"])
                      for o in known.objects),
        rate_hz=recording.rate_hz, n_frames=recording.n_frames,
        duration_s=recording.duration_s, videos=tuple(videos),
        analog_units=tuple(recording.analog.units),
        rows={name: table.num_rows for name, table in sorted(produced.items())},
    )
    return MotionIngest(manifest, produced, static)


def file_facts(spec: MotionSpec) -> tuple[dict[str, dict], tuple[dict, ...]]:
    """Bytes and SHA-256 of the motion's public files by path (the files table lists them
    without opening them again), and path (as the files table writes it) and SHA-256 of the
    files that must never be published as they are: those not public, static trials, and every
    recorded video (published only anonymised). Each file is read once, at its real path."""
    checksums, withheld = {}, []
    files = [*spec.files, *(s.static_trial for s in spec.subjects if s.static_trial)]
    for file in sorted(files, key=lambda f: f.path):
        digest = sha256(file.source)
        if file.visibility == "public":
            checksums[file.path] = {"bytes": file.source.stat().st_size, "sha256": digest}
        if file.visibility != "public" or file.kind == "video":
            withheld.append({"path": raw_motion_file(spec.id, file.path), "sha256": digest})
    return checksums, tuple(withheld)


def privacy_findings(spec: MotionSpec, gate: privacy.Gate) -> list[privacy.Finding]:
    """Private values of the motion's subjects in its public capture metadata (file paths,
    camera names) or in the bytes of its public raw files (C3D parameters such as
    ``SUBJECTS:NAMES``, force and IMU files); recorded videos are published only anonymised.
    (The comment is checked with the description, motiondb.raw.description.)"""
    where = f"motions/{spec.id}/motion.yaml"
    findings = []
    for index, file in enumerate(spec.files):
        findings += gate.check_text(f"{where}: files[{index}]",
                                    f"{file.path} {file.camera or ''}")
        if file.visibility == "public" and file.kind != "video":
            findings += gate.check_file(f"motions/{spec.id}/{file.path}", file.source)
    return findings
