"""Video benchmark: face anonymisation on the real reference videos, against hand-marked faces.

For each video in ../shared/data/video/ (first ``--frames`` frames) it runs the workflow's
detector settings and reports, per person marked in tests/data/reference_video_faces.yaml
(every 10th frame), the share of analysed frames in which the detector finds the face and the
share of marked frames in which the blur boxes cover at least 80 % of it — with following
(the workflow) and, as the baseline in the same run, without it (detections only, gaps up to
``max_gap_frames`` interpolated). It also counts blur boxes on marked frames that cover no
marked face, and times the detector (CPU s per analysed frame, one core) and the whole web
transcode (:func:`motiondb.media.publish.process_video`: detection, following, blurring, two H.264
encodes, poster, thumbnails).
"""

from __future__ import annotations

import argparse
import itertools
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import yaml

from motiondb.media import anonymise, publish
from motiondb.resources import PROJECT_ROOT, SHARED_DATA

MARKED = PROJECT_ROOT / "tests" / "data" / "reference_video_faces.yaml"
COVERED = 0.8  # a face counts as blurred when this share of its marked box is covered


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the video benchmark; print and write the table."""
    parser = argparse.ArgumentParser(prog="python -m bench video",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=100, help="frames per video")
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "video.md")
    args = parser.parse_args(list(argv))
    marked = yaml.safe_load(MARKED.read_text(encoding="utf-8"))
    videos = [SHARED_DATA / "video" / name for name in marked]
    if not all(v.is_file() for v in videos):
        print(f"video benchmark skipped: reference videos missing in {SHARED_DATA / 'video'}")
        return 0
    cv2.setNumThreads(1)
    settings = anonymise.Settings()
    detector = anonymise.FaceDetector(anonymise.find_model(), settings)
    lines = [f"Detector {detector.name} on one frame in {settings.detect_every}, following "
             f"{settings.follow_frames} frames; a face is blurred when ≥ {COVERED:.0%} of its "
             "marked box is covered.", "",
             "| video | person | face detected | blurred (following) | blurred (baseline: "
             "detections only) | stray blur boxes per marked frame |",
             "|---|---|--:|--:|--:|--:|"]
    timing = ["| video | frames | detector CPU s / analysed frame | pipeline frames/s |",
              "|---|--:|--:|--:|"]
    for path in videos:
        frames = list(itertools.islice(publish.frames_rgb(path, None), args.frames))
        faces = anonymise.find_faces(frames, detector)
        analysed = sum(d is not None for d in faces.detections)
        observed = [d or [] for d in faces.detections]
        baseline = anonymise.track_boxes(observed, (frames[0].shape[1], frames[0].shape[0]),
                                         settings)
        people = {who: {f: b for f, b in boxes.items() if f < len(frames)}
                  for who, boxes in marked[path.name].items()}
        stray = _stray(faces.boxes, people)
        for who, boxes in people.items():
            found = [any(_near(d, boxes[min(boxes, key=lambda k: abs(k - f))]) for d in dets)
                     for f, dets in enumerate(faces.detections) if dets is not None]
            lines.append(f"| {path.name} | {who} | {np.mean(found):.0%} | "
                         f"{_blurred(faces.boxes, boxes):.0%} | {_blurred(baseline, boxes):.0%} "
                         f"| {stray:.2f} |")
        detect_cpu = _detector_cpu(detector, frames[:: settings.detect_every][:20])
        with tempfile.TemporaryDirectory(prefix="bench-video-") as tmp:
            began = time.process_time()
            made = publish.process_video(path, Path(tmp), path.stem, True, detector,
                                          publish.WebSettings(), max_frames=args.frames)
            pipeline = time.process_time() - began
        timing.append(f"| {path.name} | {made.frames} ({analysed} analysed) | {detect_cpu:.3f} "
                      f"| {made.frames / pipeline:.1f} |")
    text = "\n".join([*lines, "", *timing]) + f"\n\nCPU time, {pinning}.\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    return 0


def _near(found: Sequence[float], box: Sequence[float]) -> bool:
    """found's centre within box grown by a quarter of its size on every side."""
    cx, cy = found[0] + found[2] / 2, found[1] + found[3] / 2
    return (box[0] - box[2] / 4 <= cx <= box[0] + 1.25 * box[2]
            and box[1] - box[3] / 4 <= cy <= box[1] + 1.25 * box[3])


def _blurred(boxes: list[list[anonymise.Box]], marked: dict[int, list[int]]) -> float:
    return float(np.mean([anonymise.covered_fraction(b, boxes[f]) >= COVERED
                          for f, b in marked.items()]))


def _stray(boxes: list[list[anonymise.Box]], people: dict[str, dict[int, list[int]]]) -> float:
    """Blur boxes per marked frame whose centre is near no marked face."""
    frames = sorted(set.intersection(*(set(p) for p in people.values())))
    count = sum(not any(_near(box, p[f]) for p in people.values())
                for f in frames for box in boxes[f])
    return count / len(frames)


def _detector_cpu(detector: anonymise.FaceDetector, frames: list[np.ndarray]) -> float:
    began = time.process_time()
    for rgb in frames:
        detector(rgb)
    return (time.process_time() - began) / len(frames)
