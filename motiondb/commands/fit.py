"""`motiondb fit`: reconstruct one recording (C3D or MMM XML markers) outside the workflow."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING

from motiondb.errors import InputError

if TYPE_CHECKING:
    import numpy as np

SOLVERS = ("lm", "subplex")  # motiondb.recon.ik.SOLVERS, without importing it for --help


def register(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `fit`."""
    parser.add_argument("file", type=Path, help="C3D file, or MMM XML with MoCapMarker data")
    parser.add_argument("--height", type=float, required=True, help="subject height, m")
    parser.add_argument("--mass", type=float, required=True, help="subject mass, kg")
    parser.add_argument("--marker-set", help="marker set (default: detected from the labels)")
    parser.add_argument("--prefix", default=None, help="C3D label prefix of the subject")
    parser.add_argument("--solver", choices=SOLVERS, default="lm")
    parser.add_argument("--joint-set", default="markers", help="joints fitted besides the root")
    parser.add_argument("--out", type=Path, help="write the reconstruction as MMM 2.0 XML")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(run=_run)


def _observed(path: Path, prefix: str | None) -> tuple[list[str], np.ndarray, float]:
    """Marker labels, positions (n, m, 3) in metres and the frame rate of a recording."""
    import numpy as np

    from motiondb.formats import c3d
    from motiondb.formats.mmm import read_mmm

    if path.suffix.lower() == ".c3d":
        recording = c3d.read_c3d(path)
        prefixes = list(recording.prefixes)
        chosen = prefix if prefix is not None else max(set(prefixes), key=prefixes.count)
        keep = [i for i, p in enumerate(prefixes) if p == chosen]
        if not keep:
            raise InputError(path, f"no markers with prefix {chosen!r}; prefixes: "
                             + ", ".join(sorted(set(prefixes))))
        return ([recording.labels[i] for i in keep], recording.markers[:, keep],
                recording.rate_hz)
    motions = [m for m in read_mmm(path) if m.marker_names and len(m.marker_names) > 10]
    if not motions:
        raise InputError(path, "no motion with MoCapMarker data of a whole body")
    motion = motions[0]
    times = motion.marker_times_s
    rate = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else 1.0
    return list(motion.marker_names), motion.markers_m, rate


def _run(args: argparse.Namespace) -> int:
    import numpy as np

    from motiondb.body.kinematics import build
    from motiondb.body.model import ROOT_JOINTS, ROOT_RPY, load_marker_sets, load_model, scale
    from motiondb.formats import c3d
    from motiondb.formats.mmm import MMMMotion, write_mmm
    from motiondb.recon.ik import IKOptions, Solver

    labels, observed, rate = _observed(args.file, args.prefix)
    sets = load_marker_sets()
    name = args.marker_set or c3d.detect_marker_set(labels, {k: s.labels for k, s in
                                                             sets.items()}).name
    if name not in sets:
        raise InputError(args.file, f"unknown marker set {name!r}; known: {', '.join(sets)}")
    markers = sets[name]
    index = {label: i for i, label in enumerate(labels)}
    columns = np.full((len(observed), len(markers.labels), 3), np.nan)
    for j, label in enumerate(markers.labels):
        if label in index:
            columns[:, j] = observed[:, index[label]]
    kin = build(scale(load_model(), args.height, args.mass), markers)
    solver = Solver(kin, IKOptions(solver=args.solver, joint_set=args.joint_set))
    start = time.perf_counter()
    fit = solver.fit(columns, rate)
    seconds = time.perf_counter() - start
    fitted = fit.fitted
    report = {
        "file": str(args.file), "marker_set": name, "solver": args.solver,
        "frames": len(fit.q), "frames_fitted": int(fitted.sum()),
        "markers_found": int(sum(label in index for label in markers.labels)),
        "mean_error_mm": float(np.nanmean(fit.mean_error_m) * 1e3) if fitted.any() else None,
        "worst_frame_error_mm": float(np.nanmax(fit.mean_error_m) * 1e3) if fitted.any()
        else None,
        "frames_per_second": len(fit.q) / seconds if seconds > 0 else None,
    }
    if args.out:
        joints = [i for i, n in enumerate(kin.coordinate_names) if n not in ROOT_JOINTS]
        times = np.arange(len(fit.q)) / rate
        write_mmm(args.out, [MMMMotion.create(
            args.file.stem, times_s=times, root_position_m=fit.q[:, :3],
            root_rpy_rad=fit.q[:, ROOT_RPY],
            joint_names=tuple(kin.coordinate_names[i] for i in joints),
            joint_angles_rad=fit.q[:, joints], marker_names=markers.labels, markers_m=columns,
            model_path="mmm.xml", height_m=args.height, mass_kg=args.mass)])
        report["out"] = str(args.out)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(f"{args.file}: {report['frames_fitted']}/{report['frames']} frames fitted with "
              f"{args.solver} on marker set {name} ({report['markers_found']} markers found)")
        if fitted.any():
            print(f"mean marker error {report['mean_error_mm']:.1f} mm, worst frame "
                  f"{report['worst_frame_error_mm']:.1f} mm, "
                  f"{report['frames_per_second']:.0f} frames/s")
    return 0 if fitted.any() else 1
