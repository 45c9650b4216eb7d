"""Validation figures of the motion analysis: ``python -m bench analysis [--results DIR]``.

Reads a workflow results folder (default ``results``) made from the bundled sample: foot
contacts of the reconstructed motions against the sample's ground truth (missed and wrong
frames, as the seed paper's 4.53 % / 2.13 %), the CoM's margin inside the support polygon in
quiet standing, and, with ``../shared/data``, CoM and angular momentum against the values
MMMTools stored in a legacy MMM file. Writes ``<results>/bench/mechanics.md``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from motiondb.files import write_atomic
from motiondb.resources import SHARED_DATA

_STANDING = {"pour_cup": None, "whisk_bowl": None, "push_recovery": 0.8}  # until t (s)


def contact_rows(results: Path) -> list[tuple[str, int, int, int, int]]:
    """Per motion: true contact frames, detected, missed, wrong (feet of every subject)."""
    rows = []
    for truth_path in sorted((results / "sample" / "ground_truth").glob("*/contacts.parquet")):
        motion = truth_path.parent.name
        found_path = results / "motions" / motion / "contacts.parquet"
        if not found_path.exists():
            continue
        truth = pq.read_table(truth_path).to_pandas()
        found = pq.read_table(found_path).to_pandas()
        merged = truth.rename(columns={"subject": "subject_id"}).merge(
            found, on=["subject_id", "frame", "segment"], suffixes=("_true", "_found")
        )
        t, f = merged.in_contact_true.to_numpy(bool), merged.in_contact_found.to_numpy(bool)
        rows.append((motion, int(t.sum()), int(f.sum()), int((t & ~f).sum()), int((~t & f).sum())))
    return rows


def standing_margins(results: Path) -> list[tuple[str, int, float, float]]:
    """Quiet standing: frames, share of frames with the CoM inside, smallest margin (m)."""
    out = []
    for motion, until in _STANDING.items():
        path = results / "motions" / motion / "com.parquet"
        if not path.exists():
            continue
        com = pq.read_table(path).to_pandas()
        if until is not None:
            com = com[com.time_s < until]
        margin = com.support_margin_m.to_numpy()
        out.append((motion, len(margin), float((margin > 0).mean()), float(np.nanmin(margin))))
    return out


def mmmtools_figures() -> list[str]:
    """CoM and angular momentum against MMMTools' stored values (lines of the report)."""
    from motiondb.analysis import mechanics
    from motiondb.analysis.analyse import mmm_configurations
    from motiondb.body.kinematics import build
    from motiondb.body.model import load_model, scale
    from motiondb.formats.mmm import read_mmm

    path = SHARED_DATA / "mmm/motions/legacy_with_com_angmom_mmm.xml"
    if not path.exists():
        return ["MMMTools reference: ../shared/data not found"]
    motion = read_mmm(path)[0]
    kin = build(scale(load_model(), motion.height_m, motion.mass_kg))
    q = mmm_configurations(motion, kin)
    rate = 1.0 / np.diff(motion.pose_times_s).mean()
    dyn = mechanics.dynamics(kin, q, mechanics.joint_velocities(q, rate))
    d = 1e3 * (dyn.com_m - motion.com_m)
    inner = slice(5, -5)
    ours, stored = dyn.angular_momentum[inner], motion.angular_momentum[inner]
    gain = [float(ours[:, i] @ stored[:, i] / (ours[:, i] @ ours[:, i])) for i in range(3)]
    ratio = np.sqrt((stored**2).mean(axis=0) / (ours**2).mean(axis=0))
    r = [float(np.corrcoef(ours[:, i], stored[:, i])[0, 1]) for i in range(3)]
    fmt = ", ".join
    return [
        f"MMMTools reference ({path.name}, {len(q)} frames, {motion.height_m} m, "
        f"{motion.mass_kg} kg):",
        f"- CoM ours − stored, mean (mm): {fmt(f'{v:.1f}' for v in d.mean(axis=0))}; "
        f"std (mm): {fmt(f'{v:.1f}' for v in d.std(axis=0))}",
        f"- angular momentum RMS stored / ours (x, y, z): {fmt(f'{v:.0f}' for v in ratio)}; "
        f"least-squares gain: {fmt(f'{v:.0f}' for v in gain)}; "
        f"correlation: {fmt(f'{v:.2f}' for v in r)}",
        f"- our |L| RMS: {np.sqrt((ours**2).sum(axis=1).mean()):.2f} kg·m²/s",
    ]


def main(argv: list[str], pinning: str = "") -> int:
    """Print and write the validation figures."""
    parser = argparse.ArgumentParser(prog="python -m bench analysis")
    parser.add_argument("--results", type=Path, default=Path("results"))
    args, _ = parser.parse_known_args(argv)
    lines = ["| motion | true contact frames | detected | missed | wrong |",
             "|---|--:|--:|--:|--:|"]
    totals = np.zeros(4, dtype=int)
    for motion, true, found, missed, wrong in contact_rows(args.results):
        totals += (true, found, missed, wrong)
        lines.append(f"| {motion} | {true} | {found} | {100 * missed / max(true, 1):.2f} % "
                     f"| {100 * wrong / max(found, 1):.2f} % |")
    true, found, missed, wrong = totals
    lines.append(f"| all | {true} | {found} | {100 * missed / max(true, 1):.2f} % "
                 f"| {100 * wrong / max(found, 1):.2f} % |")
    lines += ["", "| quiet standing | frames | CoM inside | smallest margin (mm) |",
              "|---|--:|--:|--:|"]
    for motion, frames, inside, margin in standing_margins(args.results):
        lines.append(f"| {motion} | {frames} | {100 * inside:.1f} % | {1e3 * margin:.1f} |")
    lines += ["", *mmmtools_figures()]
    text = "\n".join(lines) + "\n"
    print(text)
    write_atomic(args.results / "bench" / "mechanics.md", text)
    return 0
