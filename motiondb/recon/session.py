"""Subject calibration per capture session: one calibration of a subject's model (segment scale
factors and marker offsets, :func:`motiondb.recon.calibration.calibrate`) for every motion of
that subject in one session, fitted once and kept.

A session is what ``motion.yaml`` says (``session``, default the motion's date). A subject's
calibration of a session is fitted on frames pooled over a few of its motions of the session
(:func:`choose_sources`: ``motions`` of them, spread over the session's motions in id order);
once fitted, its sources are kept while they are still motions of the session, so that adding
a motion to a session does not recalibrate it (unless ``refit_on_new_motions``, which picks the
sources again from the session's motions as they are now). Every motion of the session is then
reconstructed on the calibrated model: for the motions that were not sources every frame is out
of sample, for the sources the frames the calibration was fitted on are marked (the
``fit_frames`` table's ``calibration_frame``) and the held-out errors leave them out.

When the raw data has a static trial of the subject in the session (``subjects[].static_trial``
of any of its motions of the session; the first motion in id order that has one), the
calibration is fitted on the static trial instead, and every motion's frames are out of sample.

A calibration document (JSON, :func:`calibration_document`) holds what the calibration came
from and what it found; :func:`session_model` turns it back into the calibrated model.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from motiondb.body.model import BodyModel, MarkerSet, load_model, scale
from motiondb.errors import MotionDBError
from motiondb.recon.calibration import Calibration, CalibrationOptions, calibrate, calibrated_model
from motiondb.recon.ik import IKOptions

DOCUMENT_FORMAT = 1


@dataclass(frozen=True)
class SessionOptions:
    """How session calibrations are made (``calibration`` of the configuration)."""

    motions: int
    frames: int
    refit_on_new_motions: bool


@dataclass(frozen=True)
class SessionMember:
    """A motion of a subject's session: its id, the subject's size and marker set in it."""

    motion_id: str
    height_m: float
    mass_kg: float
    marker_set: str
    static_trial: bool = False


def session_groups(
    members: Iterable[tuple[str, str, SessionMember]],
) -> dict[tuple[str, str], list[SessionMember]]:
    """(subject id, session) -> its motions in id order, from (subject, session, member)."""
    groups: dict[tuple[str, str], list[SessionMember]] = {}
    for subject_id, session, member in members:
        groups.setdefault((subject_id, session), []).append(member)
    return {key: sorted(found, key=lambda m: m.motion_id) for key, found in sorted(groups.items())}


def choose_sources(members: Sequence[str], previous: Sequence[str] | None, count: int,
                   refit: bool) -> tuple[str, ...]:
    """The motions a session calibration is fitted on: the ``previous`` sources while every
    one is still a member (and not ``refit``), else ``count`` members spread evenly over
    ``members`` (in id order; all of them when there are not more)."""
    if previous and not refit and set(previous) <= set(members):
        return tuple(previous)
    ordered = sorted(members)
    if len(ordered) <= count:
        return tuple(ordered)
    picks = np.linspace(0, len(ordered) - 1, count).round().astype(int)
    return tuple(ordered[k] for k in sorted(set(picks.tolist())))


def calibrate_session(
    body: BodyModel,
    markers: MarkerSet,
    observed: Sequence[np.ndarray],
    rate_hz: float,
    frames: int,
    ik_options: IKOptions | None = None,
) -> tuple[Calibration, list[tuple[int, int]]]:
    """Calibrate ``body`` on frames pooled over several recordings (``observed``: one (n, m, 3)
    array per source motion, markers in ``markers``' order, m); the calibration and its frames
    as (source index, frame)."""
    if not observed:
        raise MotionDBError("a session calibration needs at least one source motion")
    pooled = np.concatenate([np.asarray(o, dtype=float) for o in observed])
    starts = np.cumsum([0, *(len(o) for o in observed)])
    options = CalibrationOptions() if ik_options is None else CalibrationOptions(ik=ik_options)
    cal = calibrate(body, markers, pooled, rate_hz, frames=frames, options=options)
    refs = []
    for k in cal.frames:
        source = int(np.searchsorted(starts, k, side="right") - 1)
        refs.append((source, int(k - starts[source])))
    return cal, refs


def calibration_document(
    subject_id: str, session: str, member: SessionMember, cal: Calibration,
    sources: Sequence[str], refs: Sequence[tuple[int, int]], motions: int,
    source: str = "motions",
) -> dict:
    """The JSON document of a session calibration (``member``: the subject's size and marker
    set; ``refs``: its frames as (index into ``sources``, frame); ``source``: ``motions``
    (frames of the source motions) or ``static`` (frames of the static trial of the one source
    motion))."""
    return {
        "format": DOCUMENT_FORMAT, "subject_id": subject_id, "session": session,
        "source": source, "source_motions": list(sources),
        "height_m": member.height_m, "mass_kg": member.mass_kg,
        "marker_set": member.marker_set, "motions": motions,
        "frames": [[sources[s], f] for s, f in refs],
        "scale_factors": dict(sorted(cal.scale_factors.items())),
        "segment_scales": dict(sorted(cal.segment_scales.items())),
        "offset_changes_m": {m: list(v) for m, v in sorted(cal.offset_changes_m.items())},
        "error_before_m": cal.error_before_m, "error_after_m": cal.error_after_m,
        "at_bounds": list(cal.at_bounds),
    }


def document_text(doc: Mapping) -> str:
    """A calibration document's file text (deterministic)."""
    return json.dumps(doc, indent=1, sort_keys=True) + "\n"


@dataclass(frozen=True)
class SessionCalibration:
    """A session calibration as a reconstruction uses it."""

    subject_id: str
    session: str
    marker_set: str
    source: str
    source_motions: tuple[str, ...]
    frames: tuple[tuple[str, int], ...]
    scale_factors: Mapping[str, float]
    segment_scales: Mapping[str, float]
    offset_changes_m: Mapping[str, tuple[float, float, float]]
    error_before_m: float
    error_after_m: float

    def frames_of(self, motion_id: str) -> frozenset[int]:
        """The frames of ``motion_id`` the calibration was fitted on (none when it was fitted
        on a static trial)."""
        if self.source == "static":
            return frozenset()
        return frozenset(f for m, f in self.frames if m == motion_id)

    def fitted_on(self, motion_id: str) -> bool:
        """Whether frames of ``motion_id`` itself were among the calibration's."""
        return bool(self.frames_of(motion_id))


def read_calibration(text: str) -> SessionCalibration:
    """A session calibration from its document's text (MotionDBError for another format)."""
    doc = json.loads(text)
    if doc.get("format") != DOCUMENT_FORMAT:
        raise MotionDBError(f"expected a calibration document of format {DOCUMENT_FORMAT}, "
                            f"found {doc.get('format')!r}")
    return SessionCalibration(
        doc["subject_id"], doc["session"], doc["marker_set"], doc["source"],
        tuple(doc["source_motions"]),
        tuple((m, int(f)) for m, f in doc["frames"]),
        {k: float(v) for k, v in doc["scale_factors"].items()},
        {k: float(v) for k, v in doc["segment_scales"].items()},
        {k: (float(v[0]), float(v[1]), float(v[2])) for k, v in doc["offset_changes_m"].items()},
        float(doc["error_before_m"]), float(doc["error_after_m"]))


def session_model(height_m: float, mass_kg: float, markers: MarkerSet,
                  calibration: SessionCalibration | None) -> tuple[BodyModel, MarkerSet]:
    """The subject's model and markers: scaled to height and mass, then calibrated when a
    ``calibration`` of the same marker set is given."""
    body = scale(load_model(), height_m, mass_kg)
    if calibration is None or calibration.marker_set != markers.name:
        return body, markers
    return calibrated_model(body, markers, calibration.segment_scales,
                            calibration.offset_changes_m)
