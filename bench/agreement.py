"""Joint angles against MMMTools' own fits: ``python -m bench agreement``.

On the real KIT recordings in ``../shared/data/mmm/kit-bimanual/`` (53 KIT markers, MMMTools'
fit of the same frames in the file): MotionDB's reconstruction as the workflow runs it (the
height-scaled model, ``ik`` defaults, the KIT marker set with its weights) and, in the same
run, the baseline with every marker at weight 1. Per joint: RMS and mean of our angle minus
MMMTools' over the frames both fitted (degrees). Joints MMMTools keeps at zero (the
sternoclavicular joints, fingers) are listed apart; the trunk joints BP and BT and the neck
joints BLN and BUN turn about parallel axes in series, so their sums are listed too. Writes
``results/bench/agreement.md``.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from bench.ik import JOINT_SET, KIT_WHOLE, Case, _kit_case
from motiondb.body.kinematics import build
from motiondb.body.model import MarkerSet
from motiondb.files import write_atomic
from motiondb.recon.ik import IKOptions, Solver
from motiondb.resources import PROJECT_ROOT

SERIES = (("BPx", "BTx"), ("BPy", "BTy"), ("BPz", "BTz"),
          ("BLNx", "BUNx"), ("BLNy", "BUNy"), ("BLNz", "BUNz"))
"""Trunk (BP, BT) and neck (BLN, BUN) joints about parallel axes in series, with no marker on
the segment between them: markers see their sums."""


@dataclass
class Agreement:
    """One recording fitted one way: per joint RMS and mean difference (deg), marker error."""

    recording: str
    mean_error_mm: float
    rms_deg: dict[str, float]
    bias_deg: dict[str, float]
    fixed: tuple[str, ...]  # joints MMMTools keeps at 0 in this file


def uniform(markers: MarkerSet) -> MarkerSet:
    """The marker set with every weight 1 (the baseline)."""
    return replace(markers, markers=tuple(replace(m, weight=1.0) for m in markers.markers))


def agreement(case: Case, markers: MarkerSet) -> Agreement:
    """Fit ``case`` with ``markers`` on its height-scaled model and compare with MMMTools."""
    kin = build(case.kin.body, markers)
    fit = Solver(kin, IKOptions(joint_set=JOINT_SET)).fit(case.markers, case.rate_hz)
    ok = fit.fitted
    names = list(kin.coordinate_names)
    reference = case.reference[ok]
    ours = fit.q[ok]
    rms, bias, fixed = {}, {}, []
    columns = {n: j for j, n in enumerate(names) if j >= 6}
    differences = {n: np.degrees(ours[:, j] - reference[:, j]) for n, j in columns.items()}
    for a, b in SERIES:
        differences[f"{a}+{b}"] = differences[a] + differences[b]
    for name, d in differences.items():
        rms[name] = float(np.sqrt(np.mean(d ** 2)))
        bias[name] = float(np.mean(d))
        if name in columns and not np.any(reference[:, columns[name]]):
            fixed.append(name)
    return Agreement(case.name, float(np.mean(fit.mean_error_m[ok])) * 1e3, rms, bias,
                     tuple(fixed))


def report(rows: Sequence[tuple[Agreement, Agreement]]) -> list[str]:
    """Markdown: marker errors, then per joint RMS (baseline → MotionDB) per recording."""
    lines = ["| recording | mean marker error, all weights 1 (mm) | MotionDB (mm) |",
             "|---|--:|--:|"]
    lines += [f"| {base.recording} | {base.mean_error_mm:.1f} | {ours.mean_error_mm:.1f} |"
              for base, ours in rows]
    fixed = set.intersection(*(set(ours.fixed) for _, ours in rows))
    joints = [n for n in rows[0][1].rms_deg if n not in fixed and "Finger" not in n]
    head = " | ".join(f"{ours.recording}: RMS weights 1 → MotionDB (mean)" for _, ours in rows)
    lines += ["", f"| joint | {head} |", f"|---|{'--:|' * len(rows)}"]
    order = sorted(joints, key=lambda n: -max(ours.rms_deg[n] for _, ours in rows))
    for name in order:
        cells = [f"{base.rms_deg[name]:.1f} → {ours.rms_deg[name]:.1f} ({ours.bias_deg[name]:+.1f})"
                 for base, ours in rows]
        lines.append(f"| {name} | {' | '.join(cells)} |")
    lines += ["", "Kept at 0 by MMMTools in these files (not compared): "
              + ", ".join(sorted(n for n in fixed if "Finger" not in n))
              + f" and the {sum('Finger' in n for n in fixed)} finger joints.", ""]
    return lines


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Print and write the agreement tables (0 also when the reference data is missing)."""
    parser = argparse.ArgumentParser(prog="python -m bench agreement",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "agreement.md")
    args = parser.parse_args(list(argv))
    rows = []
    for file, name in KIT_WHOLE:
        case = _kit_case(10 ** 9, file, name)
        if isinstance(case, str):
            print(f"agreement: {case}")
            return 0
        rows.append((agreement(case, uniform(case.marker_set)),
                     agreement(case, case.marker_set)))
    text = "\n".join(["## Joint angles against MMMTools (KIT recordings)", "",
                      f"Process {pinning}.", "", *report(rows)])
    print(text)
    write_atomic(args.out, text + "\n")
    return 0
