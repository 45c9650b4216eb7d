"""Reconstruction of one ingested motion: every subject on its own scaled MMM model by marker
IK, every object as a 6-D pose from its markers; tables of poses, joint angles and fit quality.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from motiondb.body import markersets
from motiondb.body.kinematics import Kinematics, build
from motiondb.body.model import ROOT_JOINTS, ROOT_RPY, MarkerSet
from motiondb.db import tables
from motiondb.formats.mmm import MMMMotion, SensorStream
from motiondb.layout import stage_tables
from motiondb.manifest import Manifest
from motiondb.recon.ik import FrameFit, IKOptions, Solver
from motiondb.recon.objects import ObjectFit, fit_object
from motiondb.recon.session import SessionCalibration, session_model

MODEL_FILE = "model/mmm.urdf"
"""The MMM reference model (1 m, 1 kg; scaled by each motion's ModelProcessorConfig) in a
release, relative to its root; motion files (``motions/<id>/motion.xml``) name it from there."""
OBJECT_FILE = "objects/{object_id}.urdf"
"""An object's model in a release, relative to its root (its mesh beside it)."""
_FROM_MOTION = "../../"

RECONSTRUCTION_TABLES = stage_tables("reconstruct")


@dataclass(frozen=True)
class SubjectFit:
    """A subject's fit: model, frames, solver speed."""

    subject_id: str
    kin: Kinematics
    fit: FrameFit
    seconds: float
    times: np.ndarray
    calibration: SessionCalibration | None = None
    calibration_frames: frozenset[int] = frozenset()
    """The frames of this motion the calibration was fitted on (in-sample)."""


def marker_matrix(
    markers: pa.Table, entity: str, names: tuple[str, ...], n_frames: int
) -> np.ndarray:
    """(n_frames, len(names), 3) positions of an entity's markers from the long marker table;
    markers the recording lacks stay NaN."""
    rows = markers.filter(pa.compute.equal(markers["entity_id"], entity)).to_pydict()
    out = np.full((n_frames, len(names), 3), np.nan)
    column = {n: i for i, n in enumerate(names)}
    for frame, marker, x, y, z in zip(
        rows["frame"], rows["marker"], rows["x_m"], rows["y_m"], rows["z_m"], strict=True
    ):
        i = column.get(marker)
        if i is not None:
            out[frame, i] = (x, y, z)
    return out


def fit_subject(
    subject_id: str,
    height_m: float,
    mass_kg: float,
    marker_model: MarkerSet,
    markers: np.ndarray,
    rate_hz: float,
    options: IKOptions,
    calibration: SessionCalibration | None = None,
    motion_id: str = "",
) -> SubjectFit:
    """Fit one subject's markers (in the marker set's order) on the height-scaled model or,
    with its session ``calibration`` (of the same marker set), on the calibrated model; the
    frames of ``motion_id`` the calibration was fitted on are marked in-sample."""
    if calibration is not None and calibration.marker_set != marker_model.name:
        calibration = None  # its offsets are another marker set's
    body, marker_model = session_model(height_m, mass_kg, marker_model, calibration)
    kin = build(body, marker_model)
    solver = Solver(kin, options)
    start = time.perf_counter()
    fit = solver.fit(markers, rate_hz)
    seconds = time.perf_counter() - start
    times = np.arange(len(markers)) / rate_hz
    used = calibration.frames_of(motion_id) if calibration is not None else frozenset()
    return SubjectFit(subject_id, kin, fit, seconds, times, calibration, used)


def subject_tables(motion_id: str, result: SubjectFit, solver: str) -> dict[str, pa.Table]:
    """Root poses, joint angles (long), per-frame fit quality and the summary of one subject."""
    fit, kin = result.fit, result.kin
    n = len(fit.q)
    frames = np.arange(n, dtype=np.int32)
    in_sample = np.isin(frames, sorted(result.calibration_frames))
    base = {
        "motion_id": [motion_id] * n,
        "subject_id": [result.subject_id] * n,
        "frame": frames,
        "time_s": result.times,
    }
    yaw, pitch, roll = fit.q[:, 3], fit.q[:, 4], fit.q[:, 5]
    root = tables.to_arrow(
        "root_poses",
        {
            **base,
            "x_m": fit.q[:, 0],
            "y_m": fit.q[:, 1],
            "z_m": fit.q[:, 2],
            "roll_rad": roll,
            "pitch_rad": pitch,
            "yaw_rad": yaw,
        },
    )
    joints = [i for i, name in enumerate(kin.coordinate_names) if name not in ROOT_JOINTS]
    names = [kin.coordinate_names[i] for i in joints]
    angles = tables.to_arrow(
        "joint_angles",
        {
            "motion_id": [motion_id] * (n * len(joints)),
            "subject_id": [result.subject_id] * (n * len(joints)),
            "frame": np.repeat(frames, len(joints)),
            "time_s": np.repeat(result.times, len(joints)),
            "joint": names * n,
            "angle_rad": fit.q[:, joints].reshape(-1),
        },
    )
    quality = tables.to_arrow(
        "fit_frames",
        {
            **base,
            "fitted": fit.fitted,
            "mean_error_m": fit.mean_error_m,
            "max_error_m": fit.max_error_m,
            "markers_used": fit.markers_used,
            "iterations": fit.iterations,
            "calibration_frame": in_sample,
        },
    )
    fitted = fit.fitted
    held_out = fitted & ~in_sample
    role = ("none" if result.calibration is None
            else "source" if result.calibration.fitted_on(motion_id) else "held_out")
    summary = tables.to_arrow(
        "fit_summary",
        {
            "motion_id": [motion_id],
            "subject_id": [result.subject_id],
            "solver": [solver],
            "frames": [n],
            "frames_fitted": [int(fitted.sum())],
            "mean_error_m": [float(np.nanmean(fit.mean_error_m)) if fitted.any() else None],
            "worst_frame_error_m": [float(np.nanmax(fit.mean_error_m)) if fitted.any() else None],
            "max_error_m": [float(np.nanmax(fit.max_error_m)) if fitted.any() else None],
            "calibration": [role],
            "held_out_frames": [int(held_out.sum())],
            "held_out_mean_error_m": [float(np.mean(fit.mean_error_m[held_out]))
                                      if held_out.any() else None],
        },
    )
    return {
        "root_poses": root,
        "joint_angles": angles,
        "fit_frames": quality,
        "fit_summary": summary,
    }


def fit_problems(fits: Sequence[SubjectFit]) -> list[str]:
    """Why a reconstruction is unusable: subjects of which no frame could be fitted."""
    return [
        f"subject {fit.subject_id}: no frame fitted (0 of {len(fit.fit.fitted)}; at most "
        f"{int(np.max(fit.fit.markers_used, initial=0))} of its {len(fit.kin.marker_names)} "
        "markers seen in a frame, half are needed)"
        for fit in fits
        if not fit.fit.fitted.any()
    ]


def calibration_table(motion_id: str, result: SubjectFit) -> pa.Table:
    """The session calibration a subject was fitted on (empty when none): scale factors by
    group, the norm of each marker's offset change (m) and the calibration's in-sample mean
    marker error on its frames before and after."""
    cal = result.calibration
    rows: list[tuple[str, str, float]] = []
    if cal is not None:
        rows += [
            ("error_before_m", "", cal.error_before_m),
            ("error_after_m", "", cal.error_after_m),
        ]
        rows += [("segment_scale", g, float(v)) for g, v in sorted(cal.scale_factors.items())]
        rows += [
            ("marker_shift_m", m, float(np.linalg.norm(v)))
            for m, v in sorted(cal.offset_changes_m.items())
        ]
    return tables.to_arrow(
        "subject_calibration",
        {
            "motion_id": [motion_id] * len(rows),
            "subject_id": [result.subject_id] * len(rows),
            "quantity": [r[0] for r in rows],
            "name": [r[1] for r in rows],
            "value": [r[2] for r in rows],
        },
    )


def object_table(motion_id: str, fits: list[ObjectFit], times: np.ndarray) -> pa.Table:
    """Object poses of a motion."""
    columns: dict[str, list] = {f.name: [] for f in tables.TABLES["object_poses"].schema}
    n = len(times)
    for fit in fits:
        columns["motion_id"] += [motion_id] * n
        columns["object_id"] += [fit.object_id] * n
        columns["frame"] += list(range(n))
        columns["time_s"] += list(times)
        for i, axis in enumerate("xyz"):
            columns[f"{axis}_m"] += fit.position_m[:, i].tolist()
        for i, angle in enumerate(("roll_rad", "pitch_rad", "yaw_rad")):
            columns[angle] += fit.rpy_rad[:, i].tolist()
        columns["error_m"] += fit.error_m.tolist()
        columns["max_error_m"] += fit.max_error_m.tolist()
        columns["markers_used"] += fit.markers_used.tolist()
        columns["status"] += list(fit.status)
    return tables.to_arrow("object_poses", columns)


def reconstruct(
    motion_id: str,
    n_frames: int,
    rate_hz: float,
    markers: pa.Table,
    subjects: Mapping[str, tuple[float, float, MarkerSet]],
    objects: Mapping[str, tuple[tuple[str, ...], np.ndarray]],
    options: IKOptions,
    calibrations: Mapping[str, SessionCalibration] | None = None,
    object_max_gap_s: float = 0.1,
) -> tuple[dict[str, pa.Table], list[SubjectFit], list[ObjectFit]]:
    """All reconstruction tables of one motion of ``n_frames`` frames at ``rate_hz``.

    ``subjects`` maps subject ids to (height m, mass kg, marker set), ``objects`` maps object
    ids to (marker names, marker positions in the object frame), both in the motion's order;
    ``calibrations``: the session calibration of each subject that has one (the others are
    fitted on the height-scaled model); object pose gaps up to ``object_max_gap_s`` are
    interpolated.
    """
    subject_fits = []
    parts: dict[str, list[pa.Table]] = {name: [] for name in RECONSTRUCTION_TABLES}
    for subject_id, (height, mass, marker_set) in subjects.items():
        matrix = marker_matrix(markers, subject_id, marker_set.labels, n_frames)
        result = fit_subject(subject_id, height, mass, marker_set, matrix, rate_hz, options,
                             (calibrations or {}).get(subject_id), motion_id)
        subject_fits.append(result)
        parts["subject_calibration"].append(calibration_table(motion_id, result))
        for name, table in subject_tables(motion_id, result, options.solver).items():
            parts[name].append(table)
    object_fits = []
    for object_id, (names, local) in objects.items():
        matrix = marker_matrix(markers, object_id, names, n_frames)
        object_fits.append(fit_object(object_id, local, matrix, rate_hz, object_max_gap_s))
    parts["object_poses"].append(object_table(motion_id, object_fits,
                                              np.arange(n_frames) / rate_hz))
    empty = {name: tables.empty(name) for name in RECONSTRUCTION_TABLES}
    out = {name: pa.concat_tables(p) if p else empty[name] for name, p in parts.items()}
    return out, subject_fits, object_fits


_STREAM_ELEMENTS = {
    "force_plate": ("ForcePlate", {"Force": ("fx_n", "fy_n", "fz_n"),
                                   "Torque": ("mx_nm", "my_nm", "mz_nm"),
                                   "CoP": ("cop_x_m", "cop_y_m", "cop_z_m")}),
    "force_sensor": ("Force", {"Force": ("fx_n", "fy_n", "fz_n")}),
    "imu": ("IMU", {"Acceleration": ("acc_x_mps2", "acc_y_mps2", "acc_z_mps2"),
                    "AngularVelocity": ("gyr_x_radps", "gyr_y_radps", "gyr_z_radps")}),
}


def sensor_streams(sensor_frames: pa.Table) -> list[SensorStream]:
    """MMM sensor streams (force plates, force sensors, IMUs) from the per-frame table."""
    frame = sensor_frames.to_pandas()
    streams = []
    for (kind, source), rows in frame.groupby(["kind", "source"], sort=True):
        mmm_kind, elements = _STREAM_ELEMENTS[kind]
        wide = rows.pivot(index="frame", columns="quantity", values="value").sort_index()
        times = rows.drop_duplicates("frame").set_index("frame").time_s.sort_index()
        values = {
            element: wide[list(names)].to_numpy()
            for element, names in elements.items()
            if set(names) <= set(wide.columns)
        }
        streams.append(SensorStream.create(mmm_kind, str(source), times.to_numpy(), values))
    return streams


def mmm_motions(
    subject_fits: list[SubjectFit],
    object_fits: list[ObjectFit],
    markers: Mapping[str, tuple[tuple[str, ...], np.ndarray]],
    rate_hz: float,
    streams: Sequence[SensorStream] = (),
) -> list[MMMMotion]:
    """The reconstruction as MMM motions: one per subject (model pose, joint angles, observed
    markers) and one per object (pose, markers). ``markers`` maps entity ids to marker names
    and observed positions (n, k, 3); the sensor ``streams`` (force plates, force sensors,
    IMUs) go with the first subject."""
    motions = []
    for index, result in enumerate(subject_fits):
        q, kin = result.fit.q, result.kin
        joints = [i for i, n in enumerate(kin.coordinate_names) if n not in ROOT_JOINTS]
        names, observed = markers[result.subject_id]
        body = kin.body
        motions.append(
            MMMMotion.create(
                result.subject_id,
                times_s=result.times,
                root_position_m=q[:, :3],
                root_rpy_rad=q[:, ROOT_RPY],
                joint_names=tuple(kin.coordinate_names[i] for i in joints),
                joint_angles_rad=q[:, joints],
                marker_names=names,
                markers_m=observed,
                model_path=_FROM_MOTION + MODEL_FILE,
                height_m=body.height,
                mass_kg=body.mass,
                sensor_streams=streams if index == 0 else (),
            )
        )
    for fit in object_fits:
        names, observed = markers[fit.object_id]
        motions.append(
            MMMMotion.create(
                fit.object_id,
                times_s=np.arange(len(fit.position_m)) / rate_hz,
                root_position_m=fit.position_m,
                root_rpy_rad=fit.rpy_rad,
                marker_names=names,
                markers_m=observed,
                model_path=_FROM_MOTION + OBJECT_FILE.format(object_id=fit.object_id),
            )
        )
    return motions


def reconstruct_motion(
    manifest: Manifest,
    markers: pa.Table,
    options: IKOptions,
    calibrations: Mapping[str, SessionCalibration] | None = None,
    object_max_gap_s: float = 0.1,
    sensor_frames: pa.Table | None = None,
) -> tuple[dict[str, pa.Table], list[MMMMotion], list[SubjectFit]]:
    """Reconstruct an ingested motion from its manifest (subject sizes and marker sets, object
    marker layouts) and its markers on the subjects' session ``calibrations``; returns the
    tables, the MMM motions (with the ``sensor_frames`` streams) and the subject fits."""
    documents = {s.marker_set: (s.marker_set_file, s.marker_set_document)
                 for s in manifest.subjects if s.marker_set_document is not None}
    sets = markersets.resolve({s.marker_set for s in manifest.subjects}, documents)
    subjects = {s.id: (s.height_m, s.mass_kg, sets[s.marker_set]) for s in manifest.subjects}
    objects = {o.id: (tuple(m.name for m in o.markers),
                      np.array([m.position_m for m in o.markers])) for o in manifest.objects}
    produced, subject_fits, object_fits = reconstruct(
        manifest.motion_id, manifest.n_frames, manifest.rate_hz, markers, subjects, objects,
        options, calibrations, object_max_gap_s,
    )
    n = manifest.n_frames
    observed = {
        f.subject_id: (
            f.kin.marker_names,
            marker_matrix(markers, f.subject_id, f.kin.marker_names, n),
        )
        for f in subject_fits
    }
    observed |= {
        o: (names, marker_matrix(markers, o, names, n)) for o, (names, _) in objects.items()
    }
    streams = sensor_streams(sensor_frames) if sensor_frames is not None else []
    motions = mmm_motions(subject_fits, object_fits, observed, manifest.rate_hz, streams)
    return produced, motions, subject_fits
