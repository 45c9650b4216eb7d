"""Face anonymisation of videos: detect faces per frame, track and smooth the boxes, blur them.

Detection runs OpenCV's trained Haar cascades (frontal face, profile face and the mirrored
profile) through :mod:`motiondb.haar` on frames scaled down to ``detect_short_side_px``.
Detections are linked into tracks (nearest centre), short gaps are filled by linear
interpolation, each track is held a few frames beyond its ends, positions and sizes are
smoothed by a centred moving average and the boxes are dilated before a strong blur
(pixelation followed by a Gaussian). A manual override file next to the raw video
(``<video stem>.blur.yaml``, format in config/schemas/README.md) adds or removes boxes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from motiondb import haar
from motiondb.errors import InputError, MotionDBError

Box = haar.Box
CASCADE_FILES = ("haarcascade_frontalface_alt2.xml", "haarcascade_profileface.xml")
CASCADE_DIRS = (
    Path(cv2.data.haarcascades),  # opencv-python wheels before 5.0 ship the cascades here
    Path("/usr/share/opencv4/haarcascades"),  # Debian / Ubuntu package opencv-data
    Path("/usr/share/opencv/haarcascades"),
)


class DetectorUnavailable(MotionDBError):
    """No face detector model could be found (videos must then not be published)."""


@dataclass(frozen=True)
class Settings:
    """Anonymisation parameters (frames are video frames, sizes are pixels)."""

    detect_short_side_px: int = 360  # frames are scaled so that their short side is this long
    detect_every: int = 4  # run the detector on every n-th frame (tracking fills the others)
    scale_factor: float = 1.1  # image pyramid step of the detector
    min_neighbours: int = 3  # detector windows needed to accept a face
    max_face_fraction: float = 0.5  # largest face width, fraction of the detection image width
    max_gap_frames: int = 15  # detection gaps up to this long are interpolated within a track
    hold_frames: int = 6  # a track's box is kept this many frames before / after its ends
    smooth_frames: int = 5  # moving-average window of box centres and sizes
    padding: float = 0.35  # boxes grow by this fraction of their size on every side
    pixel_blocks: int = 6  # the blurred box is first pixelated to this many blocks across


# --- detection -----------------------------------------------------------------------------------


def find_cascades(directory: str | Path | None = None) -> tuple[Path, ...]:
    """The frontal and profile face cascade files, from ``directory`` or the known places."""
    candidates = (Path(directory),) if directory else CASCADE_DIRS
    for folder in candidates:
        paths = tuple(folder / name for name in CASCADE_FILES)
        if all(p.is_file() for p in paths):
            return paths
    where = ", ".join(str(c) for c in candidates)
    raise DetectorUnavailable(
        f"face detector unavailable: {' and '.join(CASCADE_FILES)} not found in {where} "
        "(install Debian's opencv-data package or set video.cascade_dir)"
    )


class FaceDetector:
    """Frontal and profile Haar cascades run on one downscaled, equalised grayscale frame."""

    def __init__(self, cascade_paths: Sequence[str | Path], settings: Settings) -> None:
        self.frontal, self.profile = (haar.load_cascade(p) for p in cascade_paths)
        self.settings = settings
        self.name = f"haar:{self.frontal.name}+{self.profile.name}(+mirrored)"

    def __call__(self, rgb: np.ndarray) -> list[Box]:
        """Face boxes (x, y, w, h) in the frame's pixels, sorted."""
        rows, cols = rgb.shape[:2]
        scale = min(1.0, self.settings.detect_short_side_px / min(rows, cols))
        size = (max(1, round(cols * scale)), max(1, round(rows * scale)))
        small = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA) if scale < 1 else rgb
        gray = cv2.equalizeHist(cv2.cvtColor(small, cv2.COLOR_RGB2GRAY))
        options = {
            "scale_factor": self.settings.scale_factor,
            "min_neighbours": self.settings.min_neighbours,
            "max_size": round(self.settings.max_face_fraction * size[0]),
        }
        boxes = haar.detect(self.frontal, gray, **options)
        boxes += haar.detect(self.profile, gray, **options)
        mirrored = haar.detect(self.profile, np.ascontiguousarray(gray[:, ::-1]), **options)
        boxes += [(size[0] - x - w, y, w, h) for x, y, w, h in mirrored]
        merged = haar.group_boxes(boxes, 0, eps=0.5)
        return sorted(tuple(round(v / scale) for v in box) for box in merged)


# --- tracking and smoothing ----------------------------------------------------------------------


def _centre(box: Sequence[float]) -> np.ndarray:
    x, y, w, h = box
    return np.array([x + w / 2, y + h / 2, w, h], dtype=float)


def link_tracks(
    detections: Sequence[Sequence[Box] | None], max_gap_frames: int
) -> list[dict[int, np.ndarray]]:
    """Detections per frame (None: frame not analysed) linked into tracks by nearest centre.

    A detection joins the track last seen at most max_gap_frames + 1 frames before whose centre
    is within one box width (larger of the two); each track takes at most one box per frame.
    Tracks map frame → (centre x, centre y, width, height).
    """
    tracks: list[dict[int, np.ndarray]] = []
    for frame, boxes in enumerate(detections):
        if not boxes:
            continue
        active = [t for t in tracks if frame - max(t) <= max_gap_frames + 1]
        pairs = []
        for i, box in enumerate(boxes):
            c = _centre(box)
            for j, track in enumerate(active):
                last = track[max(track)]
                distance = float(np.hypot(*(c[:2] - last[:2])))
                if distance <= max(c[2], last[2]):
                    pairs.append((distance, i, j))
        used_boxes, used_tracks = set(), set()
        for _, i, j in sorted(pairs):
            if i not in used_boxes and j not in used_tracks:
                active[j][frame] = _centre(boxes[i])
                used_boxes.add(i)
                used_tracks.add(j)
        tracks += [{frame: _centre(b)} for i, b in enumerate(boxes) if i not in used_boxes]
    return tracks


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(values) < 2:
        return values
    half = min(window // 2, len(values) - 1)
    padded = np.pad(values, ((half, half), (0, 0)), mode="edge")
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.stack([np.convolve(padded[:, k], kernel, "valid") for k in range(4)], axis=1)


def track_boxes(
    detections: Sequence[Sequence[Box] | None],
    frame_size: tuple[int, int],
    settings: Settings,
) -> list[list[Box]]:
    """Blur boxes per frame from raw detections: linked, gap-filled, held, smoothed, dilated
    and clipped to the frame (width, height)."""
    n = len(detections)
    out: list[list[Box]] = [[] for _ in range(n)]
    for track in link_tracks(detections, settings.max_gap_frames):
        frames = sorted(track)
        segments, start = [], 0
        for k in range(1, len(frames) + 1):
            if k == len(frames) or frames[k] - frames[k - 1] > settings.max_gap_frames + 1:
                segments.append(frames[start:k])
                start = k
        for seen in segments:
            first = max(0, seen[0] - settings.hold_frames)
            last = min(n - 1, seen[-1] + settings.hold_frames)
            span = np.arange(first, last + 1)
            known = np.array([track[f] for f in seen])
            values = np.stack(
                [np.interp(span, seen, known[:, k]) for k in range(4)], axis=1
            )
            for frame, (cx, cy, w, h) in zip(
                span, _moving_average(values, settings.smooth_frames), strict=True
            ):
                box = _clip(_dilate((cx, cy, w, h), settings.padding), frame_size)
                if box is not None:
                    out[frame].append(box)
    return [sorted(boxes) for boxes in out]


def _dilate(centre: Sequence[float], padding: float) -> tuple[float, float, float, float]:
    cx, cy, w, h = centre
    w, h = w * (1 + 2 * padding), h * (1 + 2 * padding)
    return cx - w / 2, cy - h / 2, w, h


def _clip(box: Sequence[float], frame_size: tuple[int, int]) -> Box | None:
    x0, y0 = max(0, int(np.floor(box[0]))), max(0, int(np.floor(box[1])))
    x1 = min(frame_size[0], int(np.ceil(box[0] + box[2])))
    y1 = min(frame_size[1], int(np.ceil(box[1] + box[3])))
    return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else None


# --- manual overrides ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Override:
    """A box (x, y, w, h in video pixels) over the frames first..last (inclusive); for a
    removal, box None means every box of those frames."""

    first: int
    last: int
    box: Box | None


@dataclass(frozen=True)
class Overrides:
    """The contents of a ``<video stem>.blur.yaml`` file."""

    add: tuple[Override, ...] = ()
    remove: tuple[Override, ...] = ()


def override_path(video: str | Path) -> Path:
    """Where the manual override file of a raw video lives: ``<stem>.blur.yaml`` beside it."""
    video = Path(video)
    return video.with_name(f"{video.stem}.blur.yaml")


def load_overrides(path: str | Path, n_frames: int, frame_size: tuple[int, int]) -> Overrides:
    """Read and check an override file (absent: no overrides); errors name the file and field."""
    path = Path(path)
    if not path.exists():
        return Overrides()
    try:
        content = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise InputError(path, f"not a readable YAML file ({exc})") from exc
    content = {} if content is None else content
    if not isinstance(content, dict):
        raise InputError(path, "expected a mapping with the keys add and/or remove")
    unknown = sorted(set(content) - {"add", "remove"})
    if unknown:
        raise InputError(path, f"unknown keys {unknown}; expected add and/or remove")
    parsed = {}
    for key in ("add", "remove"):
        entries = content.get(key) or []
        if not isinstance(entries, list):
            raise InputError(path, "expected a list of entries", field=key)
        parsed[key] = tuple(
            _override(path, f"{key}[{i}]", entry, key == "add", n_frames, frame_size)
            for i, entry in enumerate(entries)
        )
    return Overrides(**parsed)


def _override(
    path: Path, where: str, entry: object, box_required: bool, n_frames: int,
    frame_size: tuple[int, int],
) -> Override:
    if not isinstance(entry, dict) or set(entry) - {"frames", "box"}:
        raise InputError(path, "expected a mapping with frames and box", field=where)
    frames = entry.get("frames")
    if (
        not isinstance(frames, list)
        or len(frames) != 2
        or not all(isinstance(f, int) and not isinstance(f, bool) for f in frames)
        or not 0 <= frames[0] <= frames[1]
    ):
        raise InputError(path, f"frames must be [first, last] with 0 <= first <= last, got "
                         f"{frames!r}", field=f"{where}.frames")
    if frames[1] >= n_frames:
        raise InputError(path, f"frame {frames[1]} is beyond the video's last frame "
                         f"{n_frames - 1}", field=f"{where}.frames")
    box = entry.get("box")
    if box is None and not box_required:
        return Override(frames[0], frames[1], None)
    if (
        not isinstance(box, list)
        or len(box) != 4
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in box)
        or box[2] <= 0
        or box[3] <= 0
    ):
        raise InputError(path, f"box must be [x, y, width, height] in whole pixels with a "
                         f"positive size, got {box!r}", field=f"{where}.box")
    if _clip(box, frame_size) is None:
        raise InputError(path, f"box {box} lies outside the {frame_size[0]}×{frame_size[1]} "
                         "video", field=f"{where}.box")
    return Override(frames[0], frames[1], tuple(box))


def apply_overrides(
    boxes: Sequence[Sequence[Box]], overrides: Overrides, frame_size: tuple[int, int]
) -> list[list[Box]]:
    """Boxes per frame after the removals (boxes whose centre lies in a removal box, or all
    boxes of the frame) and then the additions (clipped to the frame)."""
    out = [list(b) for b in boxes]
    for rule in overrides.remove:
        for frame in range(rule.first, min(rule.last, len(out) - 1) + 1):
            out[frame] = [b for b in out[frame] if rule.box is not None
                          and not _contains(rule.box, _centre(b)[:2])]
    for rule in overrides.add:
        box = _clip(rule.box, frame_size)
        for frame in range(rule.first, min(rule.last, len(out) - 1) + 1):
            out[frame].append(box)
    return [sorted(b) for b in out]


def _contains(box: Box, point: np.ndarray) -> bool:
    return box[0] <= point[0] < box[0] + box[2] and box[1] <= point[1] < box[1] + box[3]


# --- blurring ------------------------------------------------------------------------------------


def scale_boxes(boxes: Sequence[Box], factor: float, frame_size: tuple[int, int]) -> list[Box]:
    """Boxes of one frame scaled by factor (outward-rounded, clipped to the scaled frame)."""
    scaled = [_clip([v * factor for v in b], frame_size) for b in boxes]
    return [b for b in scaled if b is not None]


def blur_boxes(rgb: np.ndarray, boxes: Sequence[Box], pixel_blocks: int) -> np.ndarray:
    """A copy of the frame with every box pixelated to pixel_blocks blocks across and then
    Gaussian-blurred (σ = half a block): no facial detail survives."""
    out = rgb.copy()
    for x, y, w, h in boxes:
        region = out[y : y + h, x : x + w]
        blocks = (max(1, pixel_blocks), max(1, round(pixel_blocks * h / w)))
        coarse = cv2.resize(region, blocks, interpolation=cv2.INTER_AREA)
        mosaic = cv2.resize(coarse, (w, h), interpolation=cv2.INTER_NEAREST)
        sigma = max(1.0, w / pixel_blocks / 2)
        out[y : y + h, x : x + w] = cv2.GaussianBlur(mosaic, (0, 0), sigma)
    return out
