"""Support-contact thresholds, tuned and reported out of sample: ``python -m bench contacts
[--results DIR]``.

Reads a workflow results folder made from the bundled sample (default ``results``) and its
ground truth. For every motion and subject it computes the feet's contact points from the
reconstruction once, then runs the contact detector (:func:`motiondb.analysis.mechanics.
detect_contacts`) over a grid of thresholds (distance to a surface, speed and speed gain) and
counts missed and wrong frames against the true contacts (the seed paper's 4.53 % / 2.13 %).
Two-fold cross-validation over the motions (sorted by id, alternating): the thresholds are
chosen on one fold (the lowest missed + wrong rate) and counted on the other, so the reported
rates are of motions the choice did not see; the default thresholds are counted on all
motions in the same run as the baseline.
"""

from __future__ import annotations

import argparse
import itertools
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from motiondb.analysis import mechanics
from motiondb.analysis.analyse import configurations, environment_boxes
from motiondb.body.kinematics import build
from motiondb.layout import Layout
from motiondb.manifest import read_manifest
from motiondb.recon.calibration import subject_model

DISTANCES_M = (0.015, 0.02, 0.03)
SPEEDS_MPS = (0.05, 0.08, 0.1, 0.12, 0.15, 0.2)
GAINS = (0.0, 0.1, 0.2, 0.25)
FEET = ("l_foot", "r_foot")
FAST = ("run_forward", "walk_fast")


def _cases(results: Path) -> list[tuple[str, dict, list, float, dict[str, np.ndarray]]]:
    """Per motion and subject: (motion, contact points, boxes, rate, true foot contacts)."""
    layout = Layout(results)
    cases = []
    for truth_path in sorted((layout.sample / "ground_truth").glob("*/contacts.parquet")):
        motion = truth_path.parent.name
        manifest = read_manifest(layout.manifest(motion))
        tables = {n: pq.read_table(layout.motion_table(motion, n))
                  for n in ("root_poses", "joint_angles", "object_poses", "subject_calibration")}
        meshes = {o.id: o.mesh_parts_m for o in manifest.objects if o.mesh_parts_m}
        boxes = environment_boxes(tables["object_poses"], meshes, int(manifest.n_frames))
        truth = pq.read_table(truth_path).to_pandas()
        for s in manifest.subjects:
            kin = build(subject_model(s.height_m, s.mass_kg, tables["subject_calibration"],
                                      s.id))
            _, q = configurations(tables["root_poses"], tables["joint_angles"], s.id, kin)
            points = mechanics.contact_points(kin, q)
            mine = truth[truth.subject == s.id]
            true = {f: mine[mine.segment == f].sort_values("frame").in_contact.to_numpy(bool)
                    for f in FEET}
            cases.append((motion, points, boxes, float(manifest.rate_hz), true))
    return cases


def _counts(cases: Sequence, options: mechanics.ContactOptions) -> np.ndarray:
    """[true, detected, missed, wrong] frames of the feet over ``cases``."""
    total = np.zeros(4, dtype=np.int64)
    for _, points, boxes, rate, true in cases:
        found = mechanics.detect_contacts(points, boxes, rate, options)
        for foot in FEET:
            t = true[foot]
            f = found.in_contact[found.names.index(foot)][: len(t)]
            total += [t.sum(), f.sum(), (t & ~f).sum(), (~t & f).sum()]
    return total


def _rates(counts: np.ndarray) -> tuple[float, float]:
    return counts[2] / counts[0], counts[3] / counts[1]


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the cross-validated threshold sweep; print the table."""
    parser = argparse.ArgumentParser(prog="python -m bench contacts",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args(list(argv))
    cases = _cases(args.results)
    grid = [replace(mechanics.DEFAULT_OPTIONS, distance_m=d, speed_mps=v, speed_gain=g)
            for d, v, g in itertools.product(DISTANCES_M, SPEEDS_MPS, GAINS)]
    motions = sorted({c[0] for c in cases})
    folds = [{m for k, m in enumerate(motions) if k % 2 == f} for f in (0, 1)]
    held_out = np.zeros(4, dtype=np.int64)
    lines = ["| fold (motions) | chosen on the other fold: distance m, speed m/s, speed gain "
             "| missed | wrong |", "|---|---|--:|--:|"]
    for f, fold in enumerate(folds):
        tune = [c for c in cases if c[0] not in fold]
        test = [c for c in cases if c[0] in fold]
        best = min(grid, key=lambda o: sum(_rates(_counts(tune, o))))
        counts = _counts(test, best)
        held_out += counts
        missed, wrong = _rates(counts)
        lines.append(f"| {f + 1} ({', '.join(sorted(fold))}) | {best.distance_m}, "
                     f"{best.speed_mps}, {best.speed_gain} | {missed:.2%} | {wrong:.2%} |")
    missed, wrong = _rates(held_out)
    lines.append(f"| both folds, held out | | **{missed:.2%}** | **{wrong:.2%}** |")
    o = mechanics.DEFAULT_OPTIONS
    for label, options in (("defaults", o), ("without the gain (issue 17's figures)",
                                             replace(o, speed_mps=0.2, speed_gain=0.0))):
        d_missed, d_wrong = _rates(_counts(cases, options))
        fast = _rates(_counts([c for c in cases if c[0] in FAST], options))
        lines.append(f"| {label} ({options.distance_m}, {options.speed_mps}, "
                     f"{options.speed_gain}), all motions (in sample) | fast motions "
                     f"({', '.join(FAST)}): {fast[0]:.2%} missed, {fast[1]:.2%} wrong | "
                     f"{d_missed:.2%} | {d_wrong:.2%} |")
    print(f"Support contacts of the feet on {args.results} ({len(cases)} subject fits, "
          f"{pinning}); the seed paper: 4.53 % missed, 2.13 % wrong", "", *lines, sep="\n")
    return 0
