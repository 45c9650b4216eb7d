"""Web versions of a motion's videos: anonymised H.264 MP4 (faststart), poster, thumbnail strip.

Per video ``<name>`` (the raw file's path in the motion folder, '/' → '_', without suffix):

    video/<name>.mp4, .poster.jpg, .thumbs.jpg   faces blurred; published (visibility public)
    video/internal/<name>.mp4                    the same transcode without blurring; never
                                                 published
    video/internal/<name>.anonymised.mp4, ...    for videos that are not public: all outputs
                                                 stay internal

Transcodes are deterministic (the settings of :mod:`motiondb.media.video`: libx264 on one thread, no
B-frames, fixed GOP, bitexact muxer, frame k at pts k), yuv420p, with the moov atom first.
"""

from __future__ import annotations

import itertools
import math
import os
import uuid
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
from PIL import Image

from motiondb.errors import InputError
from motiondb.files import sha256
from motiondb.layout import video_name
from motiondb.manifest import FileEntry, Manifest
from motiondb.media import anonymise, video
from motiondb.resources import default_config
from motiondb.stage import StageStatus

POSTER_QUALITY = 90
THUMBS_QUALITY = 85


@dataclass(frozen=True)
class WebSettings:
    """Output sizes: longest side of the transcode, thumbnail count and height (pixels);
    defaults of the configurable ones: ``video`` in config/config.yaml."""

    max_size_px: int = default_config()["video"]["max_size_px"]
    thumbnails: int = default_config()["video"]["thumbnails"]
    thumb_height_px: int = 90


def output_size(width: int, height: int, max_size_px: int) -> tuple[int, int]:
    """Even (width, height) no larger than max_size_px on the longest side, aspect kept."""
    scale = min(1.0, max_size_px / max(width, height))
    return (max(2, 2 * round(width * scale / 2)), max(2, 2 * round(height * scale / 2)))


def frames_rgb(path: Path, rotation_deg: int | None) -> Iterator[np.ndarray]:
    """Decoded frames as RGB arrays, turned upright by the display rotation (multiples of 90°)."""
    turns = round((rotation_deg or 0) / 90) % 4
    try:
        with av.open(str(path)) as container:
            stream = container.streams.video[0]
            stream.thread_type = "NONE"
            for frame in container.decode(stream):
                rgb = frame.to_ndarray(format="rgb24")
                yield np.ascontiguousarray(np.rot90(rgb, turns)) if turns else rgb
    except av.FFmpegError as exc:
        raise InputError(path, f"cannot decode the video ({exc})") from exc


class H264Writer:
    """Deterministic H.264 MP4 writer (faststart) for RGB frames of one even size; the file
    appears at its path only when closed without error."""

    def __init__(self, path: Path, size: tuple[int, int], fps: Fraction) -> None:
        self.path = path
        self.tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
        path.parent.mkdir(parents=True, exist_ok=True)
        options = {"fflags": "+bitexact", "movflags": "+faststart"}
        self.container = av.open(str(self.tmp), "w", format="mp4", container_options=options)
        self.stream = self.container.add_stream(
            "libx264",
            rate=fps,
            options={
                "preset": video.X264_PRESET,
                "crf": video.X264_CRF,
                "x264-params": f"keyint={math.ceil(fps)}:scenecut=0:bframes=0",
            },
        )
        self.stream.width, self.stream.height = size
        self.stream.pix_fmt = "yuv420p"
        self.stream.codec_context.thread_count = 1
        self.count = 0

    def write(self, rgb: np.ndarray) -> None:
        """Append one frame."""
        frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format="yuv420p")
        frame.pts = self.count
        self.count += 1
        self.container.mux(self.stream.encode(frame))

    def close(self, ok: bool) -> None:
        """Flush and move into place (ok) or discard."""
        try:
            if ok:
                self.container.mux(self.stream.encode(None))
            self.container.close()
            if ok:
                os.replace(self.tmp, self.path)
        finally:
            self.tmp.unlink(missing_ok=True)


def _save_jpeg(image: Image.Image, path: Path, quality: int) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        image.save(tmp, format="JPEG", quality=quality, optimize=False, progressive=False)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def thumbnail_strip(frames: Sequence[np.ndarray], height_px: int) -> Image.Image:
    """Frames side by side, each scaled to height_px (width by aspect, even)."""
    images = []
    for rgb in frames:
        rows, cols = rgb.shape[:2]
        width = max(2, 2 * round(cols * height_px / rows / 2))
        images.append(Image.fromarray(cv2.resize(rgb, (width, height_px),
                                                 interpolation=cv2.INTER_AREA)))
    strip = Image.new("RGB", (sum(i.width for i in images), height_px))
    x = 0
    for image in images:
        strip.paste(image, (x, 0))
        x += image.width
    return strip


def sample_indices(n_frames: int, count: int) -> list[int]:
    """count frame indices spread evenly over n_frames (centres of equal parts)."""
    count = max(1, min(count, n_frames))
    return [math.floor((k + 0.5) * n_frames / count) for k in range(count)]


@dataclass(frozen=True)
class WebVideo:
    """What processing one video produced (paths relative to the motion's video folder)."""

    name: str
    published: bool
    anonymised: str
    internal: str
    poster: str
    thumbs: str
    fps: float
    frames: int
    width: int
    height: int
    frames_analysed: int
    frames_with_faces: int
    frames_blurred: int
    boxes_tracked: int
    boxes_added: int
    boxes_removed: int
    detector: str


def process_video(
    source: Path,
    out_dir: Path,
    name: str,
    published: bool,
    detector: anonymise.FaceDetector,
    settings: WebSettings,
    max_frames: int | None = None,
    override_file: Path | None = None,
) -> WebVideo:
    """Anonymise and transcode one video into out_dir (see the module docstring).

    Two decoding passes: face detection and following (:func:`anonymise.find_faces`), then
    blurring and encoding. max_frames limits both passes to the first frames (tests, benchmarks).
    ``override_file`` is the video's manual override file (None: there is none).
    """
    info = video.probe(source)
    frame_size = (info.width, info.height)
    if (info.rotation_deg or 0) % 180:
        frame_size = (info.height, info.width)
    n_frames = info.n_frames if max_frames is None else min(max_frames, info.n_frames)
    overrides = (anonymise.load_overrides(override_file, n_frames, frame_size)
                 if override_file else anonymise.Overrides())
    frames = itertools.islice(frames_rgb(source, info.rotation_deg), n_frames)
    faces = anonymise.find_faces(frames, detector)
    detections, tracked = faces.detections, faces.boxes
    n_frames = len(detections)
    boxes = anonymise.apply_overrides(tracked, overrides, frame_size)
    size = output_size(*frame_size, settings.max_size_px)
    factor = size[0] / frame_size[0]
    prefix = "" if published else "internal/"
    suffix = "" if published else ".anonymised"
    paths = {
        "anonymised": f"{prefix}{name}{suffix}.mp4",
        "internal": f"internal/{name}.mp4",
        "poster": f"{prefix}{name}{suffix}.poster.jpg",
        "thumbs": f"{prefix}{name}{suffix}.thumbs.jpg",
    }
    fps = video.as_rate(info.fps_fraction)
    writers = [H264Writer(out_dir / paths[k], size, fps) for k in ("internal", "anonymised")]
    wanted = set(sample_indices(n_frames, settings.thumbnails))
    poster_index = n_frames // 2
    kept: dict[int, np.ndarray] = {}
    ok = False
    try:
        for index, rgb in enumerate(frames_rgb(source, info.rotation_deg)):
            if index >= n_frames:
                break
            small = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
            blurred = anonymise.blur_boxes(
                small, anonymise.scale_boxes(boxes[index], factor, size),
                detector.settings.pixel_blocks,
            )
            writers[0].write(small)
            writers[1].write(blurred)
            if index in wanted or index == poster_index:
                kept[index] = blurred
        ok = True
    finally:
        for writer in writers:
            writer.close(ok)
    _save_jpeg(Image.fromarray(kept[poster_index]), out_dir / paths["poster"], POSTER_QUALITY)
    strip = thumbnail_strip([kept[i] for i in sorted(wanted)], settings.thumb_height_px)
    _save_jpeg(strip, out_dir / paths["thumbs"], THUMBS_QUALITY)
    after_removal = anonymise.apply_overrides(
        tracked, anonymise.Overrides(remove=overrides.remove), frame_size
    )
    return WebVideo(
        name=name,
        published=published,
        **paths,
        fps=float(fps),
        frames=n_frames,
        width=size[0],
        height=size[1],
        frames_analysed=sum(d is not None for d in detections),
        frames_with_faces=sum(bool(d) for d in detections),
        frames_blurred=sum(bool(b) for b in boxes),
        boxes_tracked=_count(tracked),
        boxes_added=_count(boxes) - _count(after_removal),
        boxes_removed=_count(tracked) - _count(after_removal),
        detector=detector.name,
    )


def _count(boxes: Sequence[Sequence[anonymise.Box]]) -> int:
    return sum(len(b) for b in boxes)


def _row(motion_id: str, file: FileEntry) -> dict:
    return {
        "motion_id": motion_id,
        "video": video_name(file.path),
        "source": file.public_path(motion_id),
        "camera": file.camera,
        "visibility": file.visibility,
        "sync_offset_s": file.sync_offset_s,
        "status": "failed",
    }


def motion_videos(
    manifest: Manifest,
    out_dir: str | Path,
    detector: anonymise.FaceDetector | anonymise.DetectorUnavailable,
    settings: WebSettings,
) -> list[dict]:
    """Process every video of one ingested motion (its manifest's video files, where their
    links lead) into out_dir (``<results>/motions/<id>/video``); rows of the videos table, in
    path order. A video that fails gets a row with its error and no outputs; the others are
    unaffected. Without a detector nothing is written."""
    out_dir = Path(out_dir)
    motion_id = manifest.motion_id
    files = sorted((f for f in manifest.files if f.kind == "video"), key=lambda f: f.path)
    names = [video_name(f.path) for f in files]
    rows = []
    for file, name in zip(files, names, strict=True):
        row = _row(motion_id, file)
        if not manifest.ok:
            row["error"] = f"motion not ingested: {manifest.error}"
        elif names.count(name) > 1:
            row["error"] = (f"{file.public_path(motion_id)}: another video of the motion has "
                            f"the output name {name}")
        elif isinstance(detector, anonymise.DetectorUnavailable):
            row["status"], row["error"] = "skipped", str(detector)
        else:
            try:
                overrides = Path(file.blur_overrides) if file.blur_overrides else None
                made = process_video(Path(file.source), out_dir, name,
                                     file.visibility == "public", detector, settings,
                                     override_file=overrides)
            except (InputError, av.FFmpegError) as exc:
                row["error"] = str(exc)
            else:
                row.update(_published(made, out_dir, motion_id))
        rows.append(row)
    return rows


def video_status(motion_id: str, rows: Sequence[dict]) -> StageStatus:
    """The video stage's outcome from its rows: failed when a video failed (the first one's
    error), skipped when videos were not made for want of a face detector, else ok."""
    for outcome in ("failed", "skipped"):
        row = next((r for r in rows if r["status"] == outcome), None)
        if row is not None:
            return StageStatus(motion_id, "video", outcome, f"video {row['video']}: {row['error']}")
    return StageStatus(motion_id, "video", "ok")


def _published(made: WebVideo, out_dir: Path, motion_id: str) -> dict:
    mp4 = out_dir / made.anonymised
    where = f"motions/{motion_id}/video/"
    return {
        "status": "ok",
        "path": where + made.anonymised if made.published else None,
        "poster": where + made.poster if made.published else None,
        "thumbs": where + made.thumbs if made.published else None,
        "codec": "h264",
        "fps": made.fps,
        "frames": made.frames,
        "width_px": made.width,
        "height_px": made.height,
        "duration_s": made.frames / made.fps,
        "bytes": mp4.stat().st_size,
        "sha256": sha256(mp4),
        "detector": made.detector,
        "frames_analysed": made.frames_analysed,
        "frames_with_faces": made.frames_with_faces,
        "frames_blurred": made.frames_blurred,
        "fraction_blurred": made.frames_blurred / made.frames if made.frames else None,
        "boxes_added": made.boxes_added,
        "boxes_removed": made.boxes_removed,
    }
