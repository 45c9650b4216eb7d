"""What C3D ingestion reads from one file: a JSON-ready summary and its plain text
(``motiondb inspect``).

The summary is strict JSON (numbers that are not finite are ``None``); the text escapes control
characters of labels, units and warnings (:func:`motiondb.formats.c3d.printable`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from motiondb.body.model import load_marker_sets
from motiondb.formats.c3d import C3DRecording, ForcePlate, detect_marker_set, printable
from motiondb.resources import MARKERSET_DIR


def marker_set_labels(directory: Path = MARKERSET_DIR) -> dict[str, tuple[str, ...]]:
    """Labels of each marker set in ``directory`` (by default the project's)."""
    return {name: marker_set.labels for name, marker_set in load_marker_sets(directory).items()}


def _number(value: float, digits: int | None = None) -> float | None:
    """A float for the JSON summary: None when not finite, rounded to ``digits`` if given."""
    value = float(value)
    if not math.isfinite(value):
        return None
    return value if digits is None else round(value, digits)


def _finite_max(values: np.ndarray, digits: int) -> float | None:
    """Largest finite value, rounded (0 without values); None when no value is finite."""
    finite = values[np.isfinite(values)]
    if values.size and not finite.size:
        return None
    return round(float(finite.max(initial=0.0)), digits)


def _plate_summary(plate: ForcePlate, channel_labels: tuple[str, ...]) -> dict:
    normal = np.cross(plate.corners[0] - plate.corners[1], plate.corners[0] - plate.corners[3])
    normal_force = np.abs(plate.forces @ (normal / np.linalg.norm(normal)))
    return {
        "number": plate.number,
        "type": plate.plate_type,
        "channels": [channel_labels[i] for i in plate.channels],
        "centre_m": [_number(v, 6) for v in plate.centre],
        "max_normal_force_n": _finite_max(normal_force, 3),
        "cop_samples": int(np.isfinite(plate.cop[:, 0]).sum()),
    }


def prefix_summary(
    recording: C3DRecording, marker_sets: dict[str, tuple[str, ...]]
) -> list[dict]:
    """Per label prefix (``""`` for none), in order of appearance: how many markers carry it and
    the marker set its labels match best (``marker_set`` None when none)."""
    summary = []
    for prefix in dict.fromkeys(recording.prefixes):
        labels = [la for la, p in zip(recording.labels, recording.prefixes, strict=True)
                  if p == prefix]
        match = detect_marker_set(labels, marker_sets)
        summary.append({"prefix": prefix, "markers": len(labels), "marker_set": match.name,
                        "matched": len(match.matched)})
    return summary


def inspect_summary(recording: C3DRecording, marker_sets: dict[str, tuple[str, ...]]) -> dict:
    """JSON-ready summary of a recording, with the best-matching marker set overall and per
    label prefix; numbers that are not finite are None."""
    valid = np.isfinite(recording.markers[..., 0]).sum(axis=0)
    match = detect_marker_set(recording.labels, marker_sets)
    analog = recording.analog
    return {
        "file": recording.path,
        "frames": recording.n_frames,
        "first_frame": recording.first_frame,
        "rate_hz": _number(recording.rate_hz),
        "duration_s": _number(recording.duration_s, 6),
        "point_units": recording.point_units,
        "markers": [
            {"label": label, "prefix": prefix, "valid_frames": int(count)}
            for label, prefix, count in zip(
                recording.labels, recording.prefixes, valid, strict=True
            )
        ],
        "prefixes": prefix_summary(recording, marker_sets),
        "model_outputs": list(recording.model_outputs),
        "analog": {
            "rate_hz": _number(analog.rate_hz),
            "samples": analog.n_samples,
            "channels": [
                {"label": label, "unit": unit}
                for label, unit in zip(analog.labels, analog.units, strict=True)
            ],
        },
        "force_plates": [_plate_summary(p, analog.labels) for p in recording.force_plates],
        "events": [
            {"label": e.label, "context": e.context, "time_s": _number(e.time_s, 6)}
            for e in recording.events
        ],
        "marker_set": {
            "name": match.name,
            "matched": list(match.matched),
            "unknown": list(match.unknown),
            "missing": list(match.missing),
        },
        "warnings": list(recording.warnings),
    }


def _label_list(labels: list[str]) -> str:
    return ", ".join(printable(label) for label in labels) if labels else "none"


def _g(value: float | None, spec: str = "g") -> str:
    """A summary number for text: ``?`` when it was not finite."""
    return "?" if value is None else format(value, spec)


def _prefix_lines(prefixes: list[dict]) -> list[str]:
    """The prefix section: none, or each prefix with its markers and best marker set, and the
    ``prefix:`` line a motion.yaml subject needs."""
    named = [p for p in prefixes if p["prefix"]]
    if not named:
        return ["prefixes      none (labels carry no subject prefix)"]
    most = max(named, key=lambda p: p["markers"])["prefix"]
    lines = [
        f"prefixes      {len(named)}: labels are prefixed; a subject in motion.yaml needs its "
        f"prefix, e.g. prefix: {json.dumps(most)}"
    ]
    for p in prefixes:
        best = (f"best marker set {p['marker_set']} ({p['matched']} matched)"
                if p["marker_set"] else "no known marker set")
        name = f"{printable(p['prefix'])}:" if p["prefix"] else "(no prefix)"
        lines.append(f"  {name:<24} {p['markers']} markers, {best}")
    return lines


def format_summary(summary: dict) -> str:
    """Plain-text rendering of :func:`inspect_summary`; texts of the file are escaped."""
    analog = summary["analog"]
    match = summary["marker_set"]
    lines = [
        f"file          {printable(summary['file'])}",
        f"frames        {summary['frames']} from frame {summary['first_frame']} at "
        f"{_g(summary['rate_hz'])} Hz ({_g(summary['duration_s'])} s); stored in "
        f"{printable(summary['point_units'])}, read in m",
        f"markers       {len(summary['markers'])}",
    ]
    names = [
        printable(f"{m['prefix']}:{m['label']}" if m["prefix"] else m["label"])
        for m in summary["markers"]
    ]
    lines += [
        f"  {name:<24} {m['valid_frames']}/{summary['frames']} valid frames"
        for name, m in zip(names, summary["markers"], strict=True)
    ]
    lines += _prefix_lines(summary["prefixes"])
    lines.append(f"model outputs {len(summary['model_outputs'])} (not markers)")
    lines.append(
        f"analog        {len(analog['channels'])} channels at {_g(analog['rate_hz'])} Hz, "
        f"{analog['samples']} samples"
    )
    lines += [
        f"  {printable(c['label'])} [{printable(c['unit']) or '?'}]" for c in analog["channels"]
    ]
    lines.append(f"force plates  {len(summary['force_plates'])}")
    lines += [
        f"  {p['number']}: type {p['type']}, channels {_label_list(p['channels'])}; max normal "
        f"force {_g(p['max_normal_force_n'])} N, CoP in {p['cop_samples']} samples"
        for p in summary["force_plates"]
    ]
    lines.append(f"events        {len(summary['events'])}")
    lines += [
        f"  {_g(e['time_s'], '10.4f')} s  {printable(e['context']) or '-'} {printable(e['label'])}"
        for e in summary["events"]
    ]
    lines.append(
        f"marker set    {match['name'] or 'none'}: {len(match['matched'])} matched, "
        f"{len(match['unknown'])} unknown, {len(match['missing'])} missing"
    )
    lines.append(f"  unknown: {_label_list(match['unknown'])}")
    lines.append(f"  missing: {_label_list(match['missing'])}")
    lines.append(f"warnings      {len(summary['warnings'])}")
    lines += [f"  {printable(w)}" for w in summary["warnings"]]
    return "\n".join(lines)
