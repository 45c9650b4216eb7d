"""The published tables: one explicit schema per table (columns, units, descriptions, keys).

This is the single source of truth for table layouts: the workflow writes Parquet files with
these schemas, and the index, site and release read their descriptions from here. Units are SI
and appear in column names (``_m``, ``_s``, ``_kg``, ``_n``, ``_nm``, ``_rad``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass

import pyarrow as pa
import pyarrow.parquet as pq

from motiondb.files import write_atomic


@dataclass(frozen=True)
class Column:
    """A column: name, Arrow type, description (with unit), nullability."""

    name: str
    type: pa.DataType
    description: str
    nullable: bool = True


@dataclass(frozen=True)
class Table:
    """A table: name, description, primary key and columns."""

    name: str
    description: str
    primary_key: tuple[str, ...]
    columns: tuple[Column, ...]

    @property
    def schema(self) -> pa.Schema:
        """Arrow schema with each column's description as field metadata."""
        return pa.schema(
            [
                pa.field(c.name, c.type, c.nullable, {"description": c.description})
                for c in self.columns
            ],
            metadata={
                "table": self.name,
                "description": self.description,
                "primary_key": ",".join(self.primary_key),
            },
        )


def _c(name: str, kind: pa.DataType, description: str, nullable: bool = True) -> Column:
    return Column(name, kind, description, nullable)


_S, _F, _I, _B = pa.string(), pa.float64(), pa.int32(), pa.bool_()
MOTION = _c("motion_id", _S, "motion id (folder name in the raw dataset)", False)
FRAME = _c("frame", _I, "frame index from 0", False)
TIME = _c("time_s", _F, "time since the start of the capture, s", False)
SUBJECT = _c("subject_id", _S, "subject id", False)

TABLES = {
    t.name: t
    for t in (
        Table(
            "dataset",
            "The dataset itself (dataset.yaml): one row.",
            ("name",),
            (
                _c("name", _S, "dataset name", False),
                _c("version", _S, "dataset version", False),
                _c("license", _S, "SPDX license id of the data", False),
                _c("citation", _S, "how to cite the dataset", False),
                _c("doi", _S, "DOI of the citation (bare)"),
                _c("description", _S, "what the dataset holds"),
                _c("homepage", _S, "the dataset's web page"),
            ),
        ),
        Table(
            "institutions",
            "Institutions that recorded motions.",
            ("institution_id",),
            (
                _c("institution_id", _S, "institution id", False),
                _c("name", _S, "full name"),
                _c("country", _S, "ISO 3166-1 alpha-2 country code"),
            ),
        ),
        Table(
            "projects",
            "Recording projects.",
            ("project_id",),
            (
                _c("project_id", _S, "project id", False),
                _c("name", _S, "full name"),
                _c("institution_id", _S, "institution running the project"),
            ),
        ),
        Table(
            "subjects",
            "Recorded subjects (public fields only).",
            ("subject_id",),
            (
                _c("subject_id", _S, "subject id", False),
                _c("sex", _S, "female, male, other or unknown"),
                _c("age_years", _F, "age at recording, years"),
                _c("height_m", _F, "body height, m"),
                _c("mass_kg", _F, "body mass, kg"),
            ),
        ),
        Table(
            "anthropometrics",
            "Manual anthropometric measurements of the KIT protocol.",
            ("subject_id", "measurement"),
            (
                _c("subject_id", _S, "subject id", False),
                _c("measurement", _S, "measurement name (total_leg, thigh, ...)", False),
                _c("value_m", _F, "measured length, m"),
            ),
        ),
        Table(
            "objects",
            "Object models: manipulated objects and environmental elements.",
            ("object_id",),
            (
                _c("object_id", _S, "object id", False),
                _c("label", _S, "short name"),
                _c("kind", _S, "manipulated or environment"),
                _c("mass_kg", _F, "mass, kg"),
                _c("mesh", _S, "mesh file, relative to the dataset's objects/ folder"),
                _c("n_markers", _I, "number of markers on the object"),
                _c("description", _S, "free text"),
            ),
        ),
        Table(
            "object_markers",
            "Marker positions in each object's own frame.",
            ("object_id", "marker"),
            (
                _c("object_id", _S, "object id", False),
                _c("marker", _S, "marker name", False),
                _c("x_m", _F, "x in the object frame, m"),
                _c("y_m", _F, "y in the object frame, m"),
                _c("z_m", _F, "z in the object frame, m"),
            ),
        ),
        Table(
            "motions",
            "Recorded motions with capture figures and ingestion status.",
            ("motion_id",),
            (
                MOTION,
                _c("date", _S, "recording date, YYYY-MM-DD"),
                _c("institution_id", _S, "institution"),
                _c("project_id", _S, "project"),
                _c("comment", _S, "free text"),
                _c("status", _S, "ok, or failed when a stage failed (see failed_stage, error)",
                   False),
                _c("failed_stage", _S, "first stage that failed: ingest, reconstruct, analysis, "
                   "video or privacy (motion_stages has every stage)"),
                _c("error", _S, "why that stage failed, naming the file"),
                _c("data_visibility", _S, "visibility of the motion's capture data (its C3D file) "
                   "and of everything derived from it: only public frame data is published"),
                _c("rate_hz", _F, "marker frame rate, Hz"),
                _c("n_frames", _I, "number of marker frames"),
                _c("duration_s", _F, "capture duration, s"),
                _c("n_subjects", _I, "number of subjects"),
                _c("n_objects", _I, "number of tracked objects"),
                _c("has_video", _B, "at least one video"),
                _c("has_force", _B, "force plates or force sensor channels"),
                _c("has_imu", _B, "IMU channels"),
            ),
        ),
        Table(
            "motion_stages",
            "Outcome of every per-motion stage (a failure in one motion is that motion's).",
            ("motion_id", "stage"),
            (
                MOTION,
                _c("stage", _S, "ingest, reconstruct, analysis or video", False),
                _c("status", _S, "ok, failed, or skipped (an earlier stage failed, nothing to do)",
                   False),
                _c("error", _S, "why it failed or was skipped, naming the file"),
            ),
        ),
        Table(
            "motion_subjects",
            "Subjects of each motion.",
            ("motion_id", "subject_id"),
            (
                MOTION,
                _c("subject_id", _S, "subject id", False),
                _c("marker_set", _S, "marker set worn"),
                _c("prefix", _S, "C3D label prefix of the subject's markers"),
                _c("detected_marker_set", _S, "marker set that best matches the recorded labels"),
                _c("n_markers", _I, "number of recorded markers of this subject"),
            ),
        ),
        Table(
            "motion_objects",
            "Objects of each motion.",
            ("motion_id", "object_id"),
            (
                MOTION,
                _c("object_id", _S, "object id", False),
                _c("prefix", _S, "C3D label prefix of the object's markers"),
                _c("n_markers", _I, "number of the object's markers found in the C3D file"),
            ),
        ),
        Table(
            "motion_tags",
            "Motion description tree nodes annotated on each motion.",
            ("motion_id", "node_id"),
            (
                MOTION,
                _c("node_id", _S, "motion description tree node id", False),
            ),
        ),
        Table(
            "files",
            "Raw and derived files of each motion.",
            ("motion_id", "path"),
            (
                MOTION,
                _c(
                    "path",
                    _S,
                    "raw/<path in the raw dataset> or derived/<path in the results>",
                    False,
                ),
                _c("kind", _S, "c3d, video, force, imu, other, or a derived table name"),
                _c("bytes", pa.int64(), "file size, bytes"),
                _c("sha256", _S, "SHA-256 of the file's bytes"),
                _c("visibility", _S, "public, protected or internal"),
                _c("originated_from", _S, "the raw file a derived file was made from"),
            ),
        ),
        Table(
            "markers",
            "Marker trajectories, long format; NaN where a marker is missing.",
            ("motion_id", "entity_id", "frame", "marker"),
            (
                MOTION,
                _c("entity_id", _S, "subject or object id; null for unassigned markers"),
                FRAME,
                TIME,
                _c("marker", _S, "marker label (prefix removed)", False),
                _c("x_m", _F, "x in the lab frame, m"),
                _c("y_m", _F, "y in the lab frame, m"),
                _c("z_m", _F, "z in the lab frame, m"),
            ),
        ),
        Table(
            "analog",
            "Analog channels, long format, in the channels' units.",
            ("motion_id", "channel", "sample"),
            (
                MOTION,
                _c("channel", _S, "channel label", False),
                _c("unit", _S, "channel unit as stored"),
                _c("sample", _I, "sample index from 0", False),
                TIME,
                _c("value", _F, "scaled value in `unit`"),
            ),
        ),
        Table(
            "force_plates",
            "Force plate ground reaction in the lab frame per analog sample.",
            ("motion_id", "plate", "sample"),
            (
                MOTION,
                _c("plate", _I, "plate number from 1", False),
                _c("sample", _I, "analog sample index from 0", False),
                TIME,
                *(_c(f"f{a}_n", _F, f"force {a}, N") for a in "xyz"),
                *(
                    _c(f"m{a}_nm", _F, f"moment {a} about the plate surface centre, N·m")
                    for a in "xyz"
                ),
                *(
                    _c(f"cop_{a}_m", _F, f"centre of pressure {a}, m (NaN when unloaded)")
                    for a in "xyz"
                ),
                _c("tz_nm", _F, "free moment about the plate normal, N·m"),
            ),
        ),
        Table(
            "force_sensors",
            "External 3-axis force sensors (e.g. a hand-held push sensor) per analog sample.",
            ("motion_id", "sensor", "sample"),
            (
                MOTION,
                _c("sensor", _S, "sensor name (channel label prefix)", False),
                _c("sample", _I, "analog sample index from 0", False),
                TIME,
                *(_c(f"f{a}_n", _F, f"force {a} in sensor axes, N") for a in "xyz"),
            ),
        ),
        Table(
            "sensor_frames",
            "Force plate, force sensor and IMU streams resampled onto the capture's frame "
            "times (boxcar over one frame's analog samples, then linear interpolation).",
            ("motion_id", "source", "quantity", "frame"),
            (
                MOTION,
                _c("kind", _S, "force_plate | force_sensor | imu", False),
                _c("source", _S, "plate<N> for force plates, else the sensor name", False),
                _c("quantity", _S, "column of the source table, with its unit (e.g. fz_n)",
                   False),
                FRAME,
                TIME,
                _c("value", _F, "value in the unit the quantity names"),
            ),
        ),
        Table(
            "imu",
            "IMU streams: specific force and angular velocity in sensor axes.",
            ("motion_id", "sensor", "sample"),
            (
                MOTION,
                _c("sensor", _S, "sensor name (channel label prefix)", False),
                _c("sample", _I, "sample index from 0", False),
                TIME,
                *(_c(f"acc_{a}_mps2", _F, f"specific force {a}, m/s²") for a in "xyz"),
                *(_c(f"gyr_{a}_radps", _F, f"angular velocity {a}, rad/s") for a in "xyz"),
            ),
        ),
        Table(
            "root_poses",
            "Reconstructed root (pelvis) pose per frame; NaN where not fitted.",
            ("motion_id", "subject_id", "frame"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                *(_c(f"{a}_m", _F, f"root position {a} in the lab frame, m") for a in "xyz"),
                _c("roll_rad", _F, "root roll, rad (R = Rz(yaw)·Ry(pitch)·Rx(roll))"),
                _c("pitch_rad", _F, "root pitch, rad"),
                _c("yaw_rad", _F, "root yaw, rad"),
            ),
        ),
        Table(
            "joint_angles",
            "Reconstructed MMM joint angles, long format.",
            ("motion_id", "subject_id", "frame", "joint"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                _c("joint", _S, "MMM joint name (BPx, LKx, ...)", False),
                _c("angle_rad", _F, "joint angle, rad; NaN where the frame was not fitted"),
            ),
        ),
        Table(
            "fit_frames",
            "Per-frame fit quality of the reconstruction.",
            ("motion_id", "subject_id", "frame"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                _c("fitted", _B, "the frame has a solution"),
                _c("mean_error_m", _F, "mean distance between observed and virtual markers, m"),
                _c("max_error_m", _F, "largest marker distance in the frame, m"),
                _c("markers_used", _I, "markers visible in the frame"),
                _c("iterations", _I, "solver iterations (subplex: objective evaluations)"),
                _c("calibration_frame", _B, "the subject's session calibration was fitted on "
                   "this frame: its error is in-sample"),
            ),
        ),
        Table(
            "fit_summary",
            "Fit quality per motion and subject.",
            ("motion_id", "subject_id"),
            (
                MOTION,
                SUBJECT,
                _c("solver", _S, "IK solver"),
                _c("frames", _I, "frames of the motion"),
                _c("frames_fitted", _I, "frames with a solution"),
                _c("mean_error_m", _F, "mean over frames of the per-frame mean marker error, m"),
                _c("worst_frame_error_m", _F, "mean marker error of the worst frame, m"),
                _c("max_error_m", _F, "largest single marker error, m"),
                _c("calibration", _S, "the model fitted: none (scaled by height), held_out "
                   "(calibrated on other motions or a static trial of the session), source "
                   "(calibrated on frames including some of this motion's)", False),
                _c("held_out_frames", _I, "fitted frames the calibration was not fitted on"),
                _c("held_out_mean_error_m", _F, "mean_error_m over the held-out frames only "
                   "(out of sample), m"),
            ),
        ),
        Table(
            "fit_quality",
            "Fit quality by motion category (as the seed paper's Table III).",
            ("category",),
            (
                _c("category", _S, "motion category: the most specific `motion/...` tag", False),
                _c("motions", _I, "motions (subject fits) in the category"),
                _c("frames", pa.int64(), "fitted frames no calibration was fitted on"),
                _c("mean_error_m", _F, "average marker error over those frames (out of "
                   "sample), m"),
                _c("worst_frame_error_m", _F, "average over motions of the worst frame's error, m"),
            ),
        ),
        Table(
            "calibrations",
            "Each subject's calibration per capture session (rules/calibrate.smk): where it "
            "came from and its errors; values in calibration_values.",
            ("subject_id", "session"),
            (
                SUBJECT,
                _c("session", _S, "capture session (motion.yaml session, default the date)",
                   False),
                _c("status", _S, "ok or failed (its motions are fitted on the height-scaled "
                   "model)", False),
                _c("error", _S, "why it failed"),
                _c("source", _S, "static (a static trial) or motions (frames pooled over "
                   "motions of the session)"),
                _c("source_motions", _S, "the motions it was fitted on (static: whose static "
                   "trial), comma-separated"),
                _c("marker_set", _S, "marker set of the offsets"),
                _c("frames", _I, "calibration frames"),
                _c("motions", _I, "motions of the subject in the session"),
                _c("error_before_m", _F, "mean marker error on the calibration frames, "
                   "height-scaled model (in-sample), m"),
                _c("error_after_m", _F, "the same with the calibrated model (in-sample), m"),
                _c("model_urdf", _S, "the calibrated model, URDF (public path)"),
                _c("model_osim", _S, "the calibrated model, OpenSim (public path)"),
                _c("model_mmm", _S, "the calibrated model, MMM (Simox XML; public path)"),
            ),
        ),
        Table(
            "calibration_values",
            "Fitted values of each session calibration: segment scale factors by scale group "
            "and marker offset changes (m, segment frame).",
            ("subject_id", "session", "quantity", "name"),
            (
                SUBJECT,
                _c("session", _S, "capture session", False),
                _c("quantity", _S, "segment_scale (factor), marker_offset_x_m / _y_m / _z_m "
                   "(change of the marker's placement, m)", False),
                _c("name", _S, "scale group or marker", False),
                _c("value", _F, "value in the quantity's unit"),
            ),
        ),
        Table(
            "subject_calibration",
            "Per-subject model calibration (when switched on).",
            ("motion_id", "subject_id", "quantity", "name"),
            (
                MOTION,
                SUBJECT,
                _c(
                    "quantity",
                    _S,
                    "segment_scale (factor), marker_shift_m (m), error_before_m"
                    " / error_after_m (mean marker error on the calibration frames, m)",
                    False,
                ),
                _c("name", _S, "scale group or marker; empty for the errors", False),
                _c("value", _F, "value in the quantity's unit"),
            ),
        ),
        Table(
            "object_poses",
            "Reconstructed 6-D object poses per frame (motiondb.objects).",
            ("motion_id", "object_id", "frame"),
            (
                MOTION,
                _c("object_id", _S, "object id", False),
                FRAME,
                TIME,
                *(_c(f"{a}_m", _F, f"object frame origin {a} in the lab frame, m") for a in "xyz"),
                _c("roll_rad", _F, "roll, rad (R = Rz(yaw)·Ry(pitch)·Rx(roll))"),
                _c("pitch_rad", _F, "pitch, rad"),
                _c("yaw_rad", _F, "yaw, rad"),
                _c("error_m", _F, "mean distance of the visible markers to the fitted pose, m"),
                _c("max_error_m", _F, "largest distance of a visible marker to the pose, m"),
                _c("markers_used", _I, "markers in the fit (visible, outliers left out)"),
                _c("status", _S, "fitted | interpolated (short gap) | gap (pose NaN)"),
            ),
        ),
        Table(
            "com",
            "Whole-body centre of mass per frame (motiondb.analysis); NaN where not fitted.",
            ("motion_id", "subject_id", "frame"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                *(_c(f"{a}_m", _F, f"CoM {a} in the lab frame, m") for a in "xyz"),
                *(
                    _c(f"v{a}_mps", _F, f"CoM velocity {a}, m/s (smoothed finite differences)")
                    for a in "xyz"
                ),
                _c(
                    "support_margin_m",
                    _F,
                    "signed distance of the CoM's ground projection to the support polygon"
                    " (convex hull of the supporting contact points), m: > 0 inside, < 0"
                    " outside; NaN without support",
                ),
            ),
        ),
        Table(
            "joint_positions",
            "Joint centres per frame in the lab frame: the origin of each body segment (the hip "
            "for the thigh, the knee for the shank, the root for the pelvis), fingers and eyes "
            "left out; what motion-generation datasets derive from MMM motions.",
            ("motion_id", "subject_id", "frame", "segment"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                _c("segment", _S, "MMM segment whose origin this is (pelvis, l_thigh, ...)",
                   False),
                _c("joint", _S, "the joint at that origin (BP, LH, LK, ...; root for the pelvis)",
                   False),
                *(_c(f"{a}_m", _F, f"position {a} in the lab frame, m; NaN where not fitted")
                  for a in "xyz"),
            ),
        ),
        Table(
            "joint_torques",
            "Inverse dynamics per frame and joint (motiondb.analysis.dynamics): RNEA of the "
            "reconstructed motion on the subject's model (q̇, q̈ by a quartic Savitzky–Golay "
            "filter, "
            "analysis.dynamics_window_s) with the measured force plates on the feet and force "
            "sensors on their segments. Frames whose contacts are not all measured (see "
            "root_residuals.is_measured) miss the unmeasured forces.",
            ("motion_id", "subject_id", "frame", "joint"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                _c("joint", _S, "joint coordinate (LKx, RAx, ...), those the markers fit", False),
                _c("torque_nm", _F, "net joint torque about the joint's axis acting on the child "
                   "segment, N·m; NaN where not fitted"),
            ),
        ),
        Table(
            "root_residuals",
            "Residual wrench at the root per frame: the force and moment about the pelvis origin "
            "(lab axes) that the measured external forces leave unexplained (RNEA's root "
            "generalised forces).",
            ("motion_id", "subject_id", "frame"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                *(_c(f"f{a}_n", _F, f"residual force {a}, N") for a in "xyz"),
                *(_c(f"m{a}_nm", _F, f"residual moment {a} about the pelvis origin, N·m")
                  for a in "xyz"),
                _c("is_measured", _B, "every supporting body in contact is a foot on a loaded "
                   "force plate (the frames the summaries use)", False),
            ),
        ),
        Table(
            "dynamics_residuals",
            "Per motion and subject, the root residuals as AddBiomechanics reports them, over "
            "the frames whose external forces are all measured.",
            ("motion_id", "subject_id"),
            (
                MOTION,
                SUBJECT,
                _c("frames_used", _I, "frames with every contact measured", False),
                _c("mass_kg", _F, "the model's body mass, kg"),
                _c("residual_force_rms_n", _F, "RMS of the residual force magnitude, N"),
                _c("residual_force_rms_pct_weight", _F, "the same, % of body weight (m·g)"),
                _c("residual_force_rms_pct_peak", _F,
                   "the same, % of the peak measured external force over those frames"),
                _c("residual_moment_rms_nm", _F,
                   "RMS of the residual moment magnitude about the pelvis origin, N·m"),
                _c("peak_force_n", _F, "peak magnitude of the summed measured forces, N"),
            ),
        ),
        Table(
            "angular_momentum",
            "Whole-body angular momentum about the CoM per frame, "
            "L = Σ mᵢ (rᵢ − r_CoM) × (ṙᵢ − ṙ_CoM) + Iᵢ ωᵢ, in lab-frame axes.",
            ("motion_id", "subject_id", "frame"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                *(_c(f"l{a}_kgm2ps", _F, f"angular momentum about lab axis {a}, kg·m²/s")
                  for a in "xyz"),
            ),
        ),
        Table(
            "contacts",
            "Support contacts per frame and body part (feet, hands, knees, elbows): near the "
            "floor or an environment element and slow.",
            ("motion_id", "subject_id", "frame", "segment"),
            (
                MOTION,
                SUBJECT,
                FRAME,
                TIME,
                _c("segment", _S, "contact body: l_foot, r_foot, l_hand, ..., r_elbow", False),
                _c("in_contact", _B, "the body part supports the body in this frame"),
                _c("distance_m", _F, "distance of its nearest point to a support surface, m"),
                _c("speed_mps", _F, "speed of that point, m/s"),
                _c("surface", _S, "nearest support surface: floor or an environment object id"),
            ),
        ),
        Table(
            "support_poses",
            "Whole-body support poses as phases (runs of frames with the same supporting "
            "body parts) and their transitions.",
            ("motion_id", "subject_id", "phase"),
            (
                MOTION,
                SUBJECT,
                _c("phase", _I, "phase index from 0 in time order", False),
                _c("support", _S, "supporting parts joined by '+' (l_foot+r_foot, ...), "
                   "none in flight, unknown where not fitted"),
                _c("kind", _S, "double_support, single_support, flight, multi_contact "
                   "(hands, knees or elbows involved) or unknown"),
                _c("n_contacts", _I, "number of supporting body parts"),
                _c("start_frame", _I, "first frame of the phase"),
                _c("end_frame", _I, "last frame of the phase"),
                _c("start_time_s", _F, "time of the first frame, s"),
                _c("end_time_s", _F, "time just after the last frame (last + 1/rate), s"),
                _c("duration_s", _F, "end_time_s − start_time_s = frames / rate, s"),
                _c("previous_support", _S, "support of the preceding phase (the transition "
                   "into this one); null for the first"),
            ),
        ),
        Table(
            "videos",
            "Web versions of the motions' videos (rules/video.smk): H.264 MP4 with faces blurred, "
            "poster and thumbnail strip; sync: video time = capture time + sync_offset_s.",
            ("motion_id", "video"),
            (
                MOTION,
                _c("video", _S, "video name (raw path without suffix, '/' as '_')", False),
                _c("source", _S, "raw/<path in the raw dataset> of the recorded video"),
                _c("camera", _S, "camera name from motion.yaml"),
                _c("visibility", _S, "public, protected or internal (only public is published)"),
                _c("sync_offset_s", _F, "video time minus capture time, s"),
                _c("status", _S, "ok, failed or skipped (no face detector); see error", False),
                _c("error", _S, "why the video could not be processed, naming the file"),
                _c("path", _S, "anonymised MP4 below the results folder; null unless published"),
                _c("poster", _S, "poster JPEG below the results folder; null unless published"),
                _c("thumbs", _S, "thumbnail strip JPEG below the results folder; null unless "
                   "published"),
                _c("codec", _S, "codec of the web version (h264, yuv420p, faststart)"),
                _c("fps", _F, "frame rate, frames/s"),
                _c("frames", _I, "number of frames"),
                _c("width_px", _I, "frame width of the web version, pixels"),
                _c("height_px", _I, "frame height of the web version, pixels"),
                _c("duration_s", _F, "frames / fps, s"),
                _c("bytes", pa.int64(), "size of the anonymised MP4, bytes"),
                _c("sha256", _S, "SHA-256 of the anonymised MP4"),
                _c("detector", _S, "face detector used"),
                _c("frames_analysed", _I, "frames the face detector ran on"),
                _c("frames_with_faces", _I, "analysed frames with at least one detected face"),
                _c("frames_blurred", _I, "frames with at least one blurred box (after tracking "
                   "and manual overrides)"),
                _c("fraction_blurred", _F, "frames_blurred / frames"),
                _c("boxes_added", _I, "boxes added by the manual override file (box-frames)"),
                _c("boxes_removed", _I, "tracked boxes removed by the override file (box-frames)"),
            ),
        ),
        Table(
            "events",
            "Events of the C3D files (e.g. foot strike / foot off).",
            ("motion_id", "time_s", "label", "context"),
            (
                MOTION,
                _c("label", _S, "event label", False),
                _c("context", _S, "Left, Right or General", False),
                TIME,
            ),
        ),
    )
}


def empty(name: str) -> pa.Table:
    """An empty table with the named schema."""
    return TABLES[name].schema.empty_table()


def to_arrow(name: str, columns: dict[str, object]) -> pa.Table:
    """Build the named table from column arrays (all columns of the schema required)."""
    schema = TABLES[name].schema
    missing = [f.name for f in schema if f.name not in columns]
    if missing:
        raise ValueError(f"table {name}: missing columns {missing}")
    return pa.table({f.name: columns[f.name] for f in schema}, schema=schema)


def write_table(path: str, table: pa.Table) -> None:
    """Write a table as Parquet (zstd, no timestamps), atomically and deterministically."""
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd", write_statistics=True)
    write_atomic(path, sink.getvalue().to_pybytes())
