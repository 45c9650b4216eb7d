"""The analysis tables of one reconstructed motion: joint_positions, com, angular_momentum,
contacts, support_poses, and the inverse dynamics' joint_torques, root_residuals and
dynamics_residuals (schemas in :mod:`motiondb.db.tables`, computations in
:mod:`motiondb.analysis.mechanics` and :mod:`motiondb.analysis.dynamics`).

Each subject is analysed on the model its reconstruction used (scaled to height and mass, and
calibrated when the reconstruction was); environment objects of the motion become support
surfaces from their meshes and reconstructed poses. A motion that failed ingestion, or frames
that were not fitted, give empty tables or NaN rows, never an error.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import pyarrow as pa
import pyarrow.compute as pc

from motiondb.analysis import dynamics as inverse
from motiondb.analysis import mechanics
from motiondb.body.kinematics import Kinematics, build, segment_origins
from motiondb.body.model import ROOT_JOINTS, ROOT_RPY, BodyModel
from motiondb.db import tables
from motiondb.formats.mmm import MMMMotion
from motiondb.layout import stage_tables
from motiondb.manifest import Manifest
from motiondb.recon.calibration import subject_model

ANALYSIS_TABLES = stage_tables("analysis")


@dataclass(frozen=True)
class SubjectAnalysis:
    """One subject's analysis results (frames in time order)."""

    subject_id: str
    times: np.ndarray
    joints: tuple[tuple[str, str], ...]  # (segment, joint) of each column of joint_positions_m
    joint_positions_m: np.ndarray  # (n, len(joints), 3) segment origins in the lab frame
    dynamics: mechanics.Dynamics
    contacts: mechanics.Contacts
    margin_m: np.ndarray
    phases: list[mechanics.Phase]
    torque_joints: tuple[str, ...]  # the coordinates of the columns of torques_nm
    torques_nm: np.ndarray  # (n, len(torque_joints)) joint torques
    residual: np.ndarray  # (n, 6) root residual wrench about the pelvis origin
    external: tuple[inverse.External, ...]  # the measured wrenches and the segments they load
    measured: np.ndarray  # (n,) frames whose external forces are all measured
    summary: inverse.Summary
    mass_kg: float


def configurations(
    root_poses: pa.Table, joint_angles: pa.Table, subject_id: str, kin: Kinematics
) -> tuple[np.ndarray, np.ndarray]:
    """Times (n,) and configurations (n, nq) of one subject from the reconstruction tables."""
    root = root_poses.filter(pc.equal(root_poses["subject_id"], subject_id)).sort_by("frame")
    n = root.num_rows
    q = np.zeros((n, kin.nq))
    columns = ("x_m", "y_m", "z_m", "yaw_rad", "pitch_rad", "roll_rad")  # = ROOT_JOINTS order
    for i, name in enumerate(columns):
        q[:, i] = root[name].to_numpy(zero_copy_only=False)
    index = {name: i for i, name in enumerate(kin.coordinate_names)}
    joints = joint_angles.filter(pc.equal(joint_angles["subject_id"], subject_id))
    frames = joints["frame"].to_numpy()
    values = joints["angle_rad"].to_numpy(zero_copy_only=False)
    columns_of = np.array([index[j] for j in joints["joint"].to_pylist()], dtype=int)
    q[frames, columns_of] = values
    unfitted = ~np.isfinite(q[:, : len(ROOT_JOINTS)]).all(axis=1)
    q[unfitted] = np.nan
    return root["time_s"].to_numpy(), q


def environment_boxes(
    object_poses: pa.Table, meshes: Mapping[str, Sequence[tuple[Sequence[float], Sequence[float]]]],
    n_frames: int,
) -> list[mechanics.Box]:
    """Support boxes of the environment objects (``meshes``: object id → bounds (low, high) of
    each connected part of its mesh, e.g. each step of a staircase) posed per frame by the
    reconstructed object poses (NaN frames: not tracked)."""
    boxes = []
    for object_id in sorted(meshes):
        rows = object_poses.filter(pc.equal(object_poses["object_id"], object_id))
        rows = rows.sort_by("frame").to_pydict()
        rotation = np.full((n_frames, 3, 3), np.nan)
        translation = np.full((n_frames, 3), np.nan)
        for k, frame in enumerate(rows["frame"]):
            rpy = (rows["roll_rad"][k], rows["pitch_rad"][k], rows["yaw_rad"][k])
            if np.isfinite(rpy).all():
                rotation[frame] = pin.rpy.rpyToMatrix(*rpy)
                translation[frame] = (rows["x_m"][k], rows["y_m"][k], rows["z_m"][k])
        for low, high in meshes[object_id]:
            centre, half = mechanics.mesh_box(low, high)
            boxes.append(mechanics.Box(object_id, centre, half, rotation, translation))
    return boxes


def analyse_subject(
    subject_id: str,
    kin: Kinematics,
    times: np.ndarray,
    q: np.ndarray,
    rate_hz: float,
    boxes: Sequence[mechanics.Box],
    options: mechanics.ContactOptions = mechanics.DEFAULT_OPTIONS,
    sensors: pa.Table | None = None,
    dynamics_options: inverse.DynamicsOptions = inverse.DEFAULT_OPTIONS,
) -> SubjectAnalysis:
    """Joint centres, CoM, angular momentum, contacts, support margin, phases and inverse
    dynamics (with the force plates and sensors of ``sensors``, a ``sensor_frames`` table) of
    one subject."""
    v = mechanics.joint_velocities(q, rate_hz, options.smoothing_s)
    data = kin.new_data()  # scratch data, made once (tens of ms for the MMM model)
    joints = joint_centres(kin.body)
    positions = segment_origins(kin, q, [segment for segment, _ in joints], data)
    dyn = mechanics.dynamics(kin, q, v, data)
    points = mechanics.contact_points(kin, q, data)
    contacts = mechanics.detect_contacts(points, boxes, rate_hz, options)
    margin = mechanics.support_margin(dyn.com_m, contacts.support_points)
    fitted = np.isfinite(q).all(axis=1)
    phases = mechanics.support_phases(contacts, fitted)
    sensors = sensors if sensors is not None else tables.empty("sensor_frames")
    in_contact = dict(zip(contacts.names, contacts.in_contact, strict=True))
    plates = inverse.plate_wrenches(sensors, len(q))
    external = [*inverse.assign_plates(plates, {f: points[f] for f in inverse.FEET}),
                *inverse.sensor_wrenches(sensors, kin, q, data=data)]
    qd, qdd = inverse.derivatives(q, rate_hz, dynamics_options)
    tau = inverse.joint_torques(kin, q, qd, qdd, external, data)
    residual = inverse.root_residuals(kin, q, tau)
    measured = inverse.measured_frames(external, in_contact, np.isfinite(residual).all(axis=1))
    summary = inverse.summarise(residual, external, measured, kin.body.mass)
    torque_joints = kin.body.joint_set("markers")
    index = [kin.coordinate_names.index(j) for j in torque_joints]
    return SubjectAnalysis(subject_id, times, joints, positions, dyn, contacts, margin, phases,
                           torque_joints, tau[:, index], residual, tuple(external), measured,
                           summary, kin.body.mass)


def joint_centres(body: BodyModel) -> tuple[tuple[str, str], ...]:
    """(segment, joint) of the joint centres the analysis reports: every segment moved by the
    joints the markers fit (body.joint_set("markers"): no fingers, no eyes), and the pelvis
    as the root; the joint is named after its coordinates (BPx, BPz, BPy: BP; LKx: LK)."""
    fitted = set(body.joint_set("markers"))
    found = []
    for segment in body.segments:
        names = [j.name for j in segment.joints]
        if not names:
            if segment.parent is None:
                found.append((segment.name, "root"))
        elif set(names) <= fitted:
            found.append((segment.name, _joint_name(names)))
    return tuple(found)


def _joint_name(coordinates: Sequence[str]) -> str:
    """A joint's name from its coordinates: their common prefix without an axis letter."""
    prefix = coordinates[0]
    for name in coordinates[1:]:
        while not name.startswith(prefix):
            prefix = prefix[:-1]
    return prefix[:-1] if len(prefix) > 1 and prefix[-1] in "xyz" else prefix


def subject_tables(motion_id: str, result: SubjectAnalysis, rate_hz: float) -> dict[str, pa.Table]:
    """The analysis tables of one subject."""
    n = len(result.times)
    frames = np.arange(n, dtype=np.int32)

    def per_item(k: int) -> dict[str, object]:
        """The key columns of a table with ``k`` rows per frame."""
        return {"motion_id": [motion_id] * (n * k), "subject_id": [result.subject_id] * (n * k),
                "frame": np.repeat(frames, k), "time_s": np.repeat(result.times, k)}

    base = per_item(1)

    joints = result.joints
    xyz = result.joint_positions_m.reshape(n * len(joints), 3)
    positions = tables.to_arrow(
        "joint_positions",
        {
            **per_item(len(joints)),
            "segment": [segment for segment, _ in joints] * n,
            "joint": [joint for _, joint in joints] * n,
            **{f"{a}_m": xyz[:, i] for i, a in enumerate("xyz")},
        },
    )
    dyn = result.dynamics
    com = tables.to_arrow(
        "com",
        {
            **base,
            **{f"{a}_m": dyn.com_m[:, i] for i, a in enumerate("xyz")},
            **{f"v{a}_mps": dyn.com_velocity_mps[:, i] for i, a in enumerate("xyz")},
            "support_margin_m": result.margin_m,
        },
    )
    momentum = tables.to_arrow(
        "angular_momentum",
        {**base, **{f"l{a}_kgm2ps": dyn.angular_momentum[:, i] for i, a in enumerate("xyz")}},
    )
    c = result.contacts
    contacts = tables.to_arrow(
        "contacts",
        {
            **per_item(len(c.names)),
            "segment": list(c.names) * n,
            "in_contact": c.in_contact.T.reshape(-1),
            "distance_m": c.distance_m.T.reshape(-1),
            "speed_mps": c.speed_mps.T.reshape(-1),
            "surface": c.surface.T.reshape(-1).tolist(),
        },
    )
    p = result.phases
    start = np.array([x.start_frame for x in p], dtype=np.int32)
    end = np.array([x.end_frame for x in p], dtype=np.int32)
    t0 = result.times[start] if p else np.zeros(0)
    t1 = result.times[end] + 1.0 / rate_hz if p else np.zeros(0)
    poses = tables.to_arrow(
        "support_poses",
        {
            "motion_id": [motion_id] * len(p),
            "subject_id": [result.subject_id] * len(p),
            "phase": np.arange(len(p), dtype=np.int32),
            "support": [x.support for x in p],
            "kind": [x.kind for x in p],
            "n_contacts": np.array([x.n_contacts for x in p], dtype=np.int32),
            "start_frame": start,
            "end_frame": end,
            "start_time_s": t0,
            "end_time_s": t1,
            "duration_s": t1 - t0,
            "previous_support": [x.previous for x in p],
        },
    )
    k = len(result.torque_joints)
    torques = tables.to_arrow("joint_torques", {
        **per_item(k), "joint": list(result.torque_joints) * n,
        "torque_nm": result.torques_nm.reshape(-1)})
    wrench = result.residual
    residuals = tables.to_arrow("root_residuals", {
        **base, **{f"f{a}_n": wrench[:, i] for i, a in enumerate("xyz")},
        **{f"m{a}_nm": wrench[:, 3 + i] for i, a in enumerate("xyz")},
        "is_measured": result.measured})
    s = result.summary
    summary = tables.to_arrow("dynamics_residuals", {
        "motion_id": [motion_id], "subject_id": [result.subject_id],
        "frames_used": np.array([s.frames], dtype=np.int32), "mass_kg": [result.mass_kg],
        "residual_force_rms_n": [s.force_rms_n],
        "residual_force_rms_pct_weight": [s.force_rms_pct_weight],
        "residual_force_rms_pct_peak": [s.force_rms_pct_peak],
        "residual_moment_rms_nm": [s.moment_rms_nm], "peak_force_n": [s.peak_force_n]})
    return {"joint_positions": positions, "com": com, "angular_momentum": momentum,
            "contacts": contacts, "support_poses": poses, "joint_torques": torques,
            "root_residuals": residuals, "dynamics_residuals": summary}


def analyse_motion(
    motion_id: str,
    rate_hz: float,
    n_frames: int,
    reconstruction: Mapping[str, pa.Table],
    models: Mapping[str, BodyModel],
    meshes: Mapping[str, Sequence[tuple[Sequence[float], Sequence[float]]]],
    options: mechanics.ContactOptions = mechanics.DEFAULT_OPTIONS,
    dynamics_options: inverse.DynamicsOptions = inverse.DEFAULT_OPTIONS,
) -> tuple[dict[str, pa.Table], list[SubjectAnalysis]]:
    """All analysis tables of one motion of ``n_frames`` frames at ``rate_hz`` from its
    reconstruction tables (``root_poses``, ``joint_angles``, ``object_poses``) and its
    ``sensor_frames`` (force plates and sensors; optional), its subjects' models and the
    bounds of its environment meshes' parts (object id → [(low, high), ...])."""
    empty = {name: tables.empty(name) for name in ANALYSIS_TABLES}
    if reconstruction["root_poses"].num_rows == 0:
        return empty, []
    boxes = environment_boxes(reconstruction["object_poses"], meshes, n_frames)
    parts: dict[str, list[pa.Table]] = {name: [] for name in ANALYSIS_TABLES}
    results = []
    for subject_id in sorted(models):
        kin = build(models[subject_id])
        times, q = configurations(reconstruction["root_poses"], reconstruction["joint_angles"],
                                  subject_id, kin)
        result = analyse_subject(subject_id, kin, times, q, rate_hz, boxes, options,
                                 reconstruction.get("sensor_frames"), dynamics_options)
        results.append(result)
        for name, table in subject_tables(motion_id, result, rate_hz).items():
            parts[name].append(table)
    out = {name: pa.concat_tables(p) if p else empty[name] for name, p in parts.items()}
    return out, results


def analyse(
    manifest: Manifest,
    reconstruction: Mapping[str, pa.Table],
    options: mechanics.ContactOptions = mechanics.DEFAULT_OPTIONS,
    dynamics_options: inverse.DynamicsOptions = inverse.DEFAULT_OPTIONS,
) -> tuple[dict[str, pa.Table], list[SubjectAnalysis]]:
    """:func:`analyse_motion` of an ingested motion: subject sizes and environment mesh bounds
    from its manifest, each subject on the model it was reconstructed on (scaled to its height
    and mass, and calibrated when ``subject_calibration`` has its rows)."""
    if not manifest.ok:
        return {name: tables.empty(name) for name in ANALYSIS_TABLES}, []
    models = {s.id: subject_model(s.height_m, s.mass_kg, reconstruction["subject_calibration"],
                                  s.id) for s in manifest.subjects}
    meshes = {o.id: o.mesh_parts_m for o in manifest.objects if o.mesh_parts_m}
    return analyse_motion(manifest.motion_id, float(manifest.rate_hz), int(manifest.n_frames),
                          reconstruction, models, meshes, options, dynamics_options)


def mmm_configurations(motion: MMMMotion, kin: Kinematics) -> np.ndarray:
    """Configurations (n, nq) of an MMM motion's root pose and joint angles (joints the motion
    lacks stay 0; the pose and joint sensors must share the time axis)."""
    n = len(motion.pose_times_s)
    if len(motion.joint_times_s) != n:
        raise ValueError(f"motion {motion.name}: pose and joint sensors differ in length")
    q = np.zeros((n, kin.nq))
    q[:, :3] = motion.root_position_m
    q[:, ROOT_RPY] = motion.root_rpy_rad
    index = {name: i for i, name in enumerate(kin.coordinate_names)}
    for j, name in enumerate(motion.joint_names):
        q[:, index[name]] = motion.joint_angles_rad[:, j]
    return q
