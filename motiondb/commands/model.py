"""`motiondb model`: report on the MMM reference model and export it for a subject."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from motiondb.body.model import BodyModel

FORMATS = ("mmm", "osim", "urdf")
"""Export formats: MMM (Simox robot XML, the MMMTools model format), OpenSim, URDF."""


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `model info` and `model export`."""
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = actions.add_parser("info", help="DoF, segments, markers, mass and segment table")
    export = actions.add_parser(
        "export", help="write the scaled model as MMM (Simox XML), OpenSim .osim or URDF")
    for p in (info, export):
        p.add_argument("--height", type=float, default=1.0, help="body height in m (default 1)")
        p.add_argument("--mass", type=float, default=1.0, help="body mass in kg (default 1)")
    info.add_argument("--json", action="store_true", help="machine-readable output")
    info.set_defaults(run=_info)
    export.add_argument("--format", choices=FORMATS, required=True)
    export.add_argument("--marker-set", default="kit", help="virtual markers to include")
    export.add_argument("--out", type=Path, required=True, help="output file")
    export.set_defaults(run=_export)


def model_report(body: BodyModel) -> dict:
    """Summary of a scaled model: sizes, DoF, joint sets, markers and per-segment figures."""
    from motiondb.body.kinematics import build, center_of_mass
    from motiondb.body.model import load_marker_sets

    kin = build(body)
    return {
        "model": body.name,
        "height_m": body.height,
        "mass_kg": body.mass,
        "dof": body.dof,
        "joints": len(body.joints),
        "segments": len(body.segments),
        "joint_sets": {name: len(joints) for name, joints in body.joint_sets.items()},
        "marker_sets": {name: len(s.markers) for name, s in load_marker_sets().items()},
        "total_mass_kg": sum(s.mass for s in body.segments),
        "com_neutral_m": [round(float(v), 6) for v in center_of_mass(kin, kin.neutral())],
        "segments_table": [
            {
                "segment": s.name,
                "parent": s.parent,
                "joints": [j.name for j in s.joints],
                "length_m": round(s.length, 6),
                "mass_kg": round(s.mass, 6),
                "com_m": [round(v, 6) for v in s.com],
                "inertia_kg_m2": [round(v, 9) for v in s.principal_inertia()],
            }
            for s in body.segments
        ],
    }


def _format(report: dict) -> str:
    lines = [
        f"model {report['model']}: height {report['height_m']:.3f} m, "
        f"mass {report['mass_kg']:.2f} kg",
        f"DoF {report['dof']} (root 6 + {report['joints']} joints), "
        f"segments {report['segments']}, total mass {report['total_mass_kg']:.3f} kg",
        "joint sets: " + ", ".join(f"{k} {v}" for k, v in report["joint_sets"].items()),
        "marker sets: " + ", ".join(f"{k} {v}" for k, v in report["marker_sets"].items()),
        "neutral CoM (m): " + " ".join(f"{v:.4f}" for v in report["com_neutral_m"]),
        "",
        f"{'segment':<22}{'parent':<22}{'DoF':>4}{'length m':>10}{'mass kg':>10}"
        f"{'Ixx':>11}{'Iyy':>11}{'Izz':>11}",
    ]
    for row in report["segments_table"]:
        ixx, iyy, izz = row["inertia_kg_m2"]
        lines.append(
            f"{row['segment']:<22}{row['parent'] or '-':<22}{len(row['joints']):>4}"
            f"{row['length_m']:>10.4f}{row['mass_kg']:>10.4f}{ixx:>11.2e}{iyy:>11.2e}{izz:>11.2e}"
        )
    return "\n".join(lines)


def _info(args: argparse.Namespace) -> int:
    from motiondb.body.model import load_model, scale

    report = model_report(scale(load_model(), args.height, args.mass))
    print(json.dumps(report, indent=2) if args.json else _format(report))
    return 0


def _export(args: argparse.Namespace) -> int:
    from motiondb.body.model import load_marker_sets, load_model, scale
    from motiondb.errors import ModelError
    from motiondb.files import write_atomic
    from motiondb.formats.osim import to_osim
    from motiondb.formats.simox import to_simox
    from motiondb.formats.urdf import to_urdf

    body = scale(load_model(), args.height, args.mass)
    sets = load_marker_sets()
    if args.marker_set not in sets:
        raise ModelError(
            f"unknown marker set {args.marker_set!r}; known: {', '.join(sorted(sets))}"
        )
    markers = sets[args.marker_set]
    exporter = {"mmm": to_simox, "osim": to_osim, "urdf": to_urdf}[args.format]
    write_atomic(args.out, exporter(body, markers))
    print(
        f"wrote {args.out} ({args.format}, {body.dof} DoF, {len(markers.markers)} markers, "
        f"height {args.height} m, mass {args.mass} kg)"
    )
    return 0
