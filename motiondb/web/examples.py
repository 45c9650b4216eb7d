"""Example DuckDB SQL queries against the published tables, run on the index when the site is built.

The index (:mod:`motiondb.db.index`) holds every published table under its own name, as a reader
of ``results/index/motiondb.duckdb`` sees it; every example orders its rows so that the captured
results are deterministic.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import duckdb


@dataclass(frozen=True)
class SqlExample:
    """A titled SQL query with a one-line explanation."""

    title: str
    explanation: str
    sql: str


SQL_EXAMPLES = (
    SqlExample(
        "Walking motions slower than 1 m/s",
        "Average horizontal speed of the reconstructed root (pelvis) between the first and the "
        "last fitted frame, for motions tagged walk.",
        """WITH fitted AS (
  SELECT * FROM root_poses WHERE isfinite(x_m) AND isfinite(y_m)
), speed AS (
  SELECT motion_id, subject_id,
         sqrt(power(arg_max(x_m, frame) - arg_min(x_m, frame), 2)
              + power(arg_max(y_m, frame) - arg_min(y_m, frame), 2))
         / (max(time_s) - min(time_s)) AS speed_mps
  FROM fitted GROUP BY motion_id, subject_id
)
SELECT s.motion_id, s.subject_id, round(s.speed_mps, 3) AS speed_mps
FROM speed AS s JOIN motion_tags AS t USING (motion_id)
WHERE t.node_id = 'walk' AND s.speed_mps < 1.0
ORDER BY s.speed_mps, s.motion_id, s.subject_id""",
    ),
    SqlExample(
        "Mean knee flexion by subject height",
        "Mean of the left and right knee joint angles (LKx, RKx) over all fitted frames of each "
        "subject, in degrees (MMM sign convention), with the subject's height.",
        """SELECT s.subject_id, s.height_m,
       count(DISTINCT j.motion_id) AS motions,
       round(degrees(avg(j.angle_rad)), 2) AS mean_knee_angle_deg,
       round(degrees(avg(abs(j.angle_rad))), 2) AS mean_abs_knee_angle_deg
FROM joint_angles AS j JOIN subjects AS s USING (subject_id)
WHERE j.joint IN ('LKx', 'RKx') AND isfinite(j.angle_rad)
GROUP BY s.subject_id, s.height_m
ORDER BY s.height_m, s.subject_id""",
    ),
    SqlExample(
        "Double-support phases longer than 0.3 s",
        "Phases of the support_poses table (motion analysis) in which both feet support the "
        "body for more than 0.3 s, with their timing.",
        """SELECT motion_id, subject_id, phase, round(start_time_s, 2) AS start_s,
       round(duration_s, 2) AS duration_s
FROM support_poses
WHERE kind = 'double_support' AND duration_s > 0.3
ORDER BY duration_s DESC, motion_id, subject_id, phase""",
    ),
    SqlExample(
        "Peak forces and CoM speed",
        "Largest vertical ground reaction per force plate, largest hand-held push force, and "
        "the fastest horizontal centre-of-mass speed of each motion that has them.",
        """WITH plates AS (
  SELECT motion_id, max(fz_n) AS peak_plate_fz_n FROM force_plates GROUP BY motion_id
), pushes AS (
  SELECT motion_id, max(sqrt(fx_n * fx_n + fy_n * fy_n + fz_n * fz_n)) AS peak_push_n
  FROM force_sensors GROUP BY motion_id
), com_speed AS (
  SELECT motion_id, max(sqrt(vx_mps * vx_mps + vy_mps * vy_mps)) AS peak_com_speed_mps
  FROM com WHERE isfinite(vx_mps) AND isfinite(vy_mps) GROUP BY motion_id
)
SELECT motion_id, round(peak_plate_fz_n, 1) AS peak_plate_fz_n,
       round(peak_push_n, 1) AS peak_push_n, round(peak_com_speed_mps, 2) AS peak_com_speed_mps
FROM com_speed LEFT JOIN plates USING (motion_id) LEFT JOIN pushes USING (motion_id)
WHERE peak_plate_fz_n IS NOT NULL OR peak_push_n IS NOT NULL
ORDER BY motion_id""",
    ),
    SqlExample(
        "Knee torques and how well the forces explain the motion",
        "Peak knee flexion torques (N·m and N·m/kg) over the frames whose external forces are "
        "all measured, beside the residuals AddBiomechanics reports (RMS residual force in % "
        "of body weight and of the peak force, RMS residual moment).",
        """WITH measured AS (
  SELECT motion_id, subject_id, frame FROM root_residuals WHERE is_measured
), knees AS (
  SELECT t.motion_id, t.subject_id, max(abs(t.torque_nm)) AS peak_knee_nm
  FROM joint_torques AS t JOIN measured USING (motion_id, subject_id, frame)
  WHERE t.joint IN ('LKx', 'RKx') AND isfinite(t.torque_nm)
  GROUP BY t.motion_id, t.subject_id
)
SELECT motion_id, subject_id, frames_used, round(peak_knee_nm, 1) AS peak_knee_nm,
       round(peak_knee_nm / mass_kg, 2) AS peak_knee_nm_per_kg,
       round(residual_force_rms_pct_weight, 2) AS residual_force_pct_bw,
       round(residual_force_rms_pct_peak, 2) AS residual_force_pct_peak,
       round(residual_moment_rms_nm, 2) AS residual_moment_nm
FROM dynamics_residuals JOIN knees USING (motion_id, subject_id)
WHERE frames_used > 0
ORDER BY motion_id, subject_id""",
    ),
    SqlExample(
        "Recorded time per subject",
        "Number of motions and total capture duration of each subject.",
        """SELECT ms.subject_id, count(*) AS motions, round(sum(m.duration_s), 2) AS total_s
FROM motion_subjects AS ms JOIN motions AS m USING (motion_id)
GROUP BY ms.subject_id ORDER BY ms.subject_id""",
    ),
    SqlExample(
        "Motions with the largest marker error",
        "The five subject fits with the largest mean marker error (mm) on the frames no "
        "calibration was fitted on.",
        """SELECT motion_id, subject_id, calibration,
       round(held_out_mean_error_m * 1000, 3) AS mean_error_mm,
       round(worst_frame_error_m * 1000, 3) AS worst_frame_mm
FROM fit_summary
ORDER BY held_out_mean_error_m DESC, motion_id, subject_id LIMIT 5""",
    ),
)


def _cell(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def run_sql_examples(
    con: duckdb.DuckDBPyConnection, examples: tuple[SqlExample, ...] = SQL_EXAMPLES
) -> list[dict]:
    """Run every example on an open index connection; results as strings.

    An example that fails (e.g. a table is missing) is reported with its error instead of rows.
    """
    out = []
    for example in examples:
        try:
            cursor = con.execute(example.sql)
            columns = [d[0] for d in cursor.description]
            rows = [[_cell(v) for v in row] for row in cursor.fetchall()]
            out.append({"example": example, "columns": columns, "rows": rows, "error": None})
        except duckdb.Error as exc:
            error = str(exc).splitlines()[0]
            out.append({"example": example, "columns": [], "rows": [], "error": error})
    return out


def read_tables(con: duckdb.DuckDBPyConnection, sql: str) -> frozenset[str]:
    """The names a query reads from (its tables, views and common table expressions), from
    DuckDB's own parse of it."""
    (text,) = con.execute("SELECT json_serialize_sql(?)", [sql]).fetchone()
    found, pending = set(), [json.loads(text)]
    while pending:
        node = pending.pop()
        if isinstance(node, dict):
            if node.get("type") == "BASE_TABLE":
                found.add(node["table_name"])
            pending.extend(node.values())
        elif isinstance(node, list):
            pending.extend(node)
    return frozenset(found)
