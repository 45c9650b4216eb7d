"""The calibrate job: each subject's calibration per capture session
(:mod:`motiondb.recon.session`), before the motions are reconstructed on it.

One job for the dataset (a session's motions fall into any batch). It reads the motions'
manifests (each only when ingestion wrote it anew: ``calibrations/members.json`` keeps what the
last job read, by the manifest's SHA-256; ``calibrations/state.json`` its last record), groups
the subjects' motions by session, and for every session whose inputs changed (its sources'
marker tables, the subject's size and marker set, the options, MotionDB's version and the
model) fits the calibration again; the others are kept. A session whose calibration fails is
recorded as failed, and its motions are fitted on the height-scaled model. With calibration
switched off the record lists no session.

Outputs per session: ``calibrations/<subject>/<session>.json`` (the document) and the
calibrated model as ``.urdf``, ``.osim`` and ``.xml`` (MMM, :mod:`motiondb.formats.simox`); the
job's record (``calibrations/record.json``) gives each session's status, fingerprint, sources,
motions and the SHA-256 of its files.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from motiondb.body import markersets
from motiondb.body.model import load_model, scale
from motiondb.db import tables
from motiondb.errors import MotionDBError
from motiondb.files import sha256, write_atomic
from motiondb.formats.osim import to_osim
from motiondb.formats.simox import to_simox
from motiondb.formats.urdf import to_urdf
from motiondb.jobs.batches import MotionRun, fingerprint, public_roots
from motiondb.layout import Layout
from motiondb.manifest import Manifest, read_manifest
from motiondb.recon.ik import IKOptions
from motiondb.recon.reconstruct import marker_matrix
from motiondb.recon.session import (
    SessionMember,
    SessionOptions,
    calibrate_session,
    calibration_document,
    choose_sources,
    document_text,
    session_groups,
)
from motiondb.stage import guarded

STAGE = "calibrate"
RECORD_FORMAT = 1
SUFFIXES = (".json", ".urdf", ".osim", ".xml")
"""The files of a session's calibration: its document and the calibrated model."""


@dataclass(frozen=True)
class SessionRun:
    """A session's entry in the record."""

    subject_id: str
    session: str
    status: str
    error: str | None
    fingerprint: str
    sources: tuple[str, ...]
    motions: tuple[str, ...]
    outputs: Mapping[str, str]

    def as_json(self) -> dict:
        """The entry as the record holds it."""
        return {"subject_id": self.subject_id, "session": self.session, "status": self.status,
                "error": self.error, "fingerprint": self.fingerprint,
                "sources": list(self.sources), "motions": list(self.motions),
                "outputs": dict(self.outputs)}


def read_calibration_record(path: str | Path) -> dict[tuple[str, str], SessionRun]:
    """The sessions of a calibrate record (or of the job's state, the last record it wrote)
    by (subject id, session); none when missing or unreadable."""
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    if doc.get("format") != RECORD_FORMAT:
        return {}
    return {(e["subject_id"], e["session"]): SessionRun(
        e["subject_id"], e["session"], e["status"], e["error"], e["fingerprint"],
        tuple(e["sources"]), tuple(e["motions"]), e["outputs"]) for e in doc["sessions"]}


MEMBERS_FORMAT = 2


def read_calibration_records(paths: Iterable[str | Path]) -> dict[tuple[str, str], SessionRun]:
    """The sessions of the calibrate records given (a rule's input: none when calibration is
    off, else the one record)."""
    return {key: run for path in paths for key, run in read_calibration_record(path).items()}


def _members_of(manifest: Manifest) -> list[list]:
    """(subject, session, height, mass, marker set, has a static trial) of a manifest's
    subjects (ok motions)."""
    if not manifest.ok:
        return []
    return [[s.id, manifest.session or manifest.date or "", s.height_m, s.mass_kg, s.marker_set,
             s.static_trial is not None] for s in manifest.subjects]


@dataclass(frozen=True)
class CalibrateJob:
    """What the calibrate job works on: the results, the options, the digest of the project
    files it reads (model, marker sets: ``shared``) and ingestion's runs of every motion."""

    layout: Layout
    enabled: bool
    options: SessionOptions
    ik: IKOptions
    shared: str
    ingested: Mapping[str, MotionRun]
    timeout_s: float | None
    log: logging.Logger

    def members(self) -> dict[tuple[str, str], list[SessionMember]]:
        """Every ok motion's subjects by session, from the manifests (read again only when
        ingestion wrote them anew)."""
        state = self.layout.calibration_members
        try:
            doc = json.loads(state.read_text(encoding="utf-8"))
            known = doc["motions"] if doc.get("format") == MEMBERS_FORMAT else {}
        except (OSError, ValueError, KeyError, AttributeError):
            known = {}
        found = {}
        for motion_id, run in sorted(self.ingested.items()):
            digest = run.outputs.get("manifest.json")
            entry = known.get(motion_id)
            if entry is None or entry[0] != digest:
                entry = [digest, self._read_members(motion_id) if run.status == "ok" else []]
            found[motion_id] = entry
        write_atomic(state, json.dumps({"format": MEMBERS_FORMAT, "motions": found},
                                        separators=(",", ":"), sort_keys=True) + "\n")
        return session_groups(
            (subject, session, SessionMember(motion_id, height, mass, marker_set, static))
            for motion_id, (_, facts) in found.items()
            for subject, session, height, mass, marker_set, static in facts)

    def _read_members(self, motion_id: str) -> list[list]:
        """A motion's subjects as :func:`_members_of` gives them; none (logged) when its
        manifest cannot be read: that motion is not calibrated on, the others are."""
        try:
            return _members_of(read_manifest(self.layout.manifest(motion_id)))
        except (OSError, ValueError, MotionDBError) as exc:
            self.log.error("motion %s: manifest unreadable, left out of the calibrations: %s",
                           motion_id, exc)
            return []

    def fingerprint(self, subject_id: str, sources: tuple[str, ...],
                    members: list[SessionMember]) -> str:
        """What a session's calibration is made from: its sources' marker tables (their
        SHA-256: the markers and their times), the subject's size and marker set, the
        options (never a local path: a moved dataset keeps its calibrations)."""
        first, static = members[0], _static(members, sources)
        return fingerprint(STAGE, self.shared, self.options.frames, self.ik, subject_id,
                           [first.height_m, first.mass_kg, first.marker_set], static,
                           [[m, self.ingested[m].outputs.get(
                               "static_markers.parquet" if static else "markers.parquet")]
                            for m in sources])

    def fit(self, subject_id: str, session: str, members: list[SessionMember],
            sources: tuple[str, ...]) -> dict[str, str]:
        """Fit one session's calibration and write its files; their SHA-256 by suffix."""
        layout, first = self.layout, members[0]
        manifests = [read_manifest(layout.manifest(m)) for m in sources]
        entry = next(s for s in manifests[0].subjects if s.id == subject_id)
        documents = {entry.marker_set: (entry.marker_set_file, entry.marker_set_document)} \
            if entry.marker_set_document is not None else {}
        marker_model = markersets.resolve([entry.marker_set], documents)[entry.marker_set]
        static = _static(members, sources)
        if static:  # the one source's static trial
            table = pq.read_table(layout.static_markers(sources[0]))
            table = table.filter(pc.equal(table["entity_id"], subject_id))
            times = np.unique(table["time_s"].to_numpy())
            observed = [marker_matrix(table, subject_id, marker_model.labels, len(times))]
            rate = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else 1.0
        else:
            observed = [marker_matrix(pq.read_table(layout.motion_table(m.motion_id,
                                                                        "markers")),
                                      subject_id, marker_model.labels, m.n_frames)
                        for m in manifests]
            rate = float(manifests[0].rate_hz)
        body = scale(load_model(), first.height_m, first.mass_kg)
        try:
            cal, refs = calibrate_session(body, marker_model, observed, rate,
                                          self.options.frames, self.ik)
        except MotionDBError as exc:
            raise MotionDBError(f"subject {subject_id} ({entry.marker_set} markers), session "
                                f"{session}, calibrated on {', '.join(sources)}: {exc}") from exc
        doc = calibration_document(subject_id, session, first, cal, sources, refs,
                                   len(members), "static" if static else "motions")
        texts = {".json": document_text(doc), ".urdf": to_urdf(cal.body, cal.markers),
                 ".osim": to_osim(cal.body, cal.markers), ".xml": to_simox(cal.body, cal.markers)}
        for suffix, text in texts.items():
            write_atomic(layout.calibration(subject_id, session, suffix), text)
        return {suffix: sha256(layout.calibration(subject_id, session, suffix))
                for suffix in SUFFIXES}

    def run(self) -> list[SessionRun]:
        """Calibrate every session whose inputs changed; write and return the record (and a
        copy as the job's state: Snakemake removes a job's outputs before it runs)."""
        state = self.layout.calibration_state
        previous = read_calibration_record(state)
        runs = []
        groups = self.members() if self.enabled else {}
        for (subject_id, session), members in groups.items():
            before = previous.get((subject_id, session))
            ids = [m.motion_id for m in members]
            trials = [m.motion_id for m in members if m.static_trial]
            sources = (trials[0],) if trials else choose_sources(
                ids, before.sources if before else None, self.options.motions,
                self.options.refit_on_new_motions)
            wanted = self.fingerprint(subject_id, sources, members)
            if before is not None and before.fingerprint == wanted and before.status == "ok" \
                    and self._still_there(subject_id, session, before.outputs):
                runs.append(SessionRun(subject_id, session, "ok", None, wanted, sources,
                                       tuple(ids), before.outputs))
                continue
            label = f"{subject_id}, session {session}"
            outputs, status = guarded(label, STAGE, lambda s=subject_id, n=session, g=members,
                                      c=sources: self.fit(s, n, g, c), self.log,
                                      timeout_s=self.timeout_s,
                                      roots=public_roots(self.layout, None))
            if outputs is None:
                for suffix in SUFFIXES:
                    self.layout.calibration(subject_id, session, suffix).unlink(missing_ok=True)
            else:
                self.log.info("calibrated subject %s, session %s on %s", subject_id, session,
                              ", ".join(sources))
            runs.append(SessionRun(subject_id, session, status.status, status.error, wanted,
                                   sources, tuple(ids), outputs or {}))
        self._remove_stale({(r.subject_id, r.session) for r in runs})
        doc = {"format": RECORD_FORMAT, "enabled": self.enabled,
               "sessions": [r.as_json() for r in runs]}
        text = json.dumps(doc, indent=1, sort_keys=True) + "\n"
        write_atomic(self.layout.calibration_record, text)
        write_atomic(state, text)
        return runs

    def _still_there(self, subject_id: str, session: str, outputs: Mapping[str, str]) -> bool:
        paths = [self.layout.calibration(subject_id, session, s) for s in SUFFIXES]
        return all(p.is_file() and outputs.get(p.suffix) == sha256(p) for p in paths)

    def _remove_stale(self, kept: set[tuple[str, str]]) -> None:
        """Delete the files of sessions no longer calibrated."""
        for path in sorted(self.layout.calibrations.glob("*/*")):
            if path.suffix in SUFFIXES and (path.parent.name, path.stem) not in kept:
                path.unlink()


def _static(members: list[SessionMember], sources: tuple[str, ...]) -> bool:
    """Whether a session's calibration comes from the static trial of its one source (a
    session with a static trial is calibrated on it)."""
    return len(sources) == 1 and any(m.static_trial for m in members if m.motion_id == sources[0])


def calibration_tables(layout: Layout, sessions: Mapping[tuple[str, str], SessionRun]
                       ) -> dict[str, pa.Table]:
    """The ``calibrations`` and ``calibration_values`` tables of a record's sessions (their
    documents read back)."""
    rows: dict[str, list] = {c.name: [] for c in tables.TABLES["calibrations"].columns}
    values: dict[str, list] = {c.name: [] for c in tables.TABLES["calibration_values"].columns}
    for (subject_id, session), run in sorted(sessions.items()):
        doc, status, error = {}, run.status, run.error
        if run.status == "ok":
            try:
                doc = json.loads(layout.calibration(subject_id, session).read_text(
                    encoding="utf-8"))
            except (OSError, ValueError) as exc:  # this session's row says so; the rest stand
                status, error = "failed", f"calibration unreadable: {exc}"
        row = {
            "subject_id": subject_id, "session": session, "status": status,
            "error": error, "source": doc.get("source"),
            "source_motions": ",".join(run.sources), "marker_set": doc.get("marker_set"),
            "frames": len(doc.get("frames", [])) if doc else None, "motions": len(run.motions),
            "error_before_m": doc.get("error_before_m"), "error_after_m": doc.get("error_after_m"),
            "model_urdf": layout.public(layout.calibration(subject_id, session, ".urdf"))
            if doc else None,
            "model_osim": layout.public(layout.calibration(subject_id, session, ".osim"))
            if doc else None,
            "model_mmm": layout.public(layout.calibration(subject_id, session, ".xml"))
            if doc else None,
        }
        for name, value in row.items():
            rows[name].append(value)
        entries = [("segment_scale", g, v) for g, v in doc.get("scale_factors", {}).items()]
        entries += [(f"marker_offset_{axis}_m", marker, change[k])
                    for marker, change in doc.get("offset_changes_m", {}).items()
                    for k, axis in enumerate("xyz")]
        for quantity, name, value in sorted(entries):
            for column, v in (("subject_id", subject_id), ("session", session),
                              ("quantity", quantity), ("name", name), ("value", value)):
                values[column].append(v)
    return {"calibrations": tables.to_arrow("calibrations", rows),
            "calibration_values": tables.to_arrow("calibration_values", values)}
