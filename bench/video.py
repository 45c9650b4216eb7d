"""Video benchmark: face anonymisation speed and detection fraction on the real reference videos.

For each video in ../shared/data/video/ (first ``--frames`` frames) it times the detector alone
on every frame (CPU seconds per frame, one core) and the whole web transcode
(:func:`motiondb.webvideo.process_video` with the workflow's settings: detection on every
``detect_every``-th frame, tracking, blurring, two H.264 encodes, poster, thumbnails), and
reports the fraction of frames with a detected face and of frames blurred.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import av
import cv2

from motiondb import anonymise, webvideo
from motiondb.paths import PROJECT_ROOT, SHARED_DATA


def main(argv: Sequence[str] = (), pinning: str = "not pinned") -> int:
    """Run the video benchmark; print and write the table."""
    parser = argparse.ArgumentParser(prog="python -m bench video",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("--frames", type=int, default=100, help="frames per video")
    parser.add_argument("--out", type=Path,
                        default=PROJECT_ROOT / "results" / "bench" / "video.md")
    args = parser.parse_args(list(argv))
    videos = sorted((SHARED_DATA / "video").glob("*.mp4"))
    if not videos:
        print(f"video benchmark skipped: no videos in {SHARED_DATA / 'video'}")
        return 0
    try:
        cascades = anonymise.find_cascades()
    except anonymise.DetectorUnavailable as exc:
        print(f"video benchmark skipped: {exc}")
        return 0
    cv2.setNumThreads(1)
    detector = anonymise.FaceDetector(cascades, anonymise.Settings(detect_every=1))
    workflow = anonymise.FaceDetector(cascades, anonymise.Settings())
    detector(next(webvideo.frames_rgb(videos[0], None)))  # numba compiles (or loads its cache)
    lines = ["| video | frames | detector frames/s | frames with a face | pipeline frames/s "
             f"(detect every {workflow.settings.detect_every}) | frames blurred |",
             "|---|--:|--:|--:|--:|--:|"]
    for path in videos:
        with av.open(str(path)) as container:
            codec = container.streams.video[0].codec_context.name
        found, cpu, n = 0, 0.0, 0
        for rgb in webvideo.frames_rgb(path, None):
            if n == args.frames:
                break
            began = time.process_time()
            found += bool(detector(rgb))
            cpu += time.process_time() - began
            n += 1
        with tempfile.TemporaryDirectory(prefix="bench-video-") as tmp:
            began = time.process_time()
            made = webvideo.process_video(path, Path(tmp), path.stem, True, workflow,
                                          webvideo.WebSettings(), max_frames=args.frames)
            pipeline = time.process_time() - began
        lines.append(f"| {path.name} ({codec}) | {n} | {n / cpu:.2f} | {found / n:.0%} | "
                     f"{made.frames / pipeline:.2f} | {made.frames_blurred / made.frames:.0%} |")
    text = "\n".join(lines) + f"\n\nCPU time, {pinning}.\n"
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text, encoding="utf-8")
    return 0
