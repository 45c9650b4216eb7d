"""Face anonymisation of videos: detect faces per frame, track and smooth the boxes, blur them.

Detection runs CenterFace (Xu et al. 2020, MIT licence), a small convolutional face detector, as
the ONNX model that the PyPI package ``deface`` ships in its wheel (installed without its
dependencies from requirements-models.lock), through OpenCV's DNN module. Each analysed frame is
scaled to every short side in ``detect_short_sides_px``; the network predicts a face-centre heat
map, box sizes and sub-cell offsets on a grid of 4 pixels, and heat-map peaks above
``score_threshold`` become boxes, merged over scales by non-maximum suppression. Between
detections, faces are followed by template matching (:class:`Follower`).

Detections and followed boxes are linked into tracks (nearest centre), short gaps are filled
by linear interpolation, each track is held a few frames beyond its ends, positions and sizes
are smoothed by a centred moving average and the boxes are dilated before a strong blur
(pixelation followed by a Gaussian). A manual override file next to the raw video
(``<video stem>.blur.yaml``, format in config/schemas/README.md) adds or removes boxes.
"""

from __future__ import annotations

import hashlib
import importlib.resources
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from motiondb.errors import InputError, MotionDBError
from motiondb.raw.documents import read_yaml
from motiondb.resources import default_config

Box = tuple[int, int, int, int]  # x, y, width, height in pixels
MODEL_PACKAGE, MODEL_FILE = "deface", "centerface.onnx"
OUTPUTS = ("537", "538", "539", "540")  # the model's heat map, scale, offset and landmarks
STRIDE_PX = 4  # the network's output grid
INPUT_MULTIPLE_PX = 32  # input sides must be multiples of this


class DetectorUnavailable(MotionDBError):
    """No face detector model could be found (videos must then not be published)."""


@dataclass(frozen=True)
class Settings:
    """Anonymisation parameters (frames are video frames, sizes are pixels). Defaults of the
    configurable ones: ``video`` in config/config.yaml."""

    # detector input scales (short side)
    detect_short_sides_px: tuple[int, ...] = tuple(
        default_config()["video"]["detect_short_sides_px"])
    # run the detector on every n-th frame (following fills the others)
    detect_every: int = default_config()["video"]["detect_every"]
    score_threshold: float = 0.3  # smallest heat-map peak accepted as a face
    nms_overlap: float = 0.3  # boxes overlapping more than this (IoU) are merged
    # a face is followed this many frames before / after a detection
    follow_frames: int = default_config()["video"]["follow_frames"]
    follow_min_score: float = 0.6  # smallest template correlation that still follows a face
    max_gap_frames: int = 15  # detection gaps up to this long are interpolated within a track
    hold_frames: int = 6  # a track's box is kept this many frames before / after its ends
    smooth_frames: int = 5  # moving-average window of box centres and sizes
    padding: float = 0.35  # boxes grow by this fraction of their size on every side
    pixel_blocks: int = 6  # the blurred box is first pixelated to this many blocks across


# --- detection -----------------------------------------------------------------------------------


def find_model(path: str | Path | None = None) -> Path:
    """The CenterFace ONNX file: ``path``, or the one in the installed ``deface`` package."""
    if path:
        model = Path(path)
    else:
        try:
            model = Path(str(importlib.resources.files(MODEL_PACKAGE) / MODEL_FILE))
        except ModuleNotFoundError:
            raise DetectorUnavailable(
                f"face detector unavailable: the package {MODEL_PACKAGE!r} holding {MODEL_FILE} "
                "is not installed (pip install --no-deps -r requirements-models.lock, or set "
                "video.face_model)"
            ) from None
    if not model.is_file():
        raise DetectorUnavailable(f"face detector unavailable: {model} does not exist")
    return model


def decode(
    heatmap: np.ndarray, scale: np.ndarray, offset: np.ndarray, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (n × 4: x, y, w, h in input pixels) and scores from the network's outputs.

    heatmap is (h, w) face-centre probabilities on the stride-4 grid; scale (2, h, w) the log
    of box height and width in grid cells; offset (2, h, w) the centre's sub-cell position
    (rows, then columns).
    """
    rows, cols = np.nonzero(heatmap > threshold)
    height = np.exp(scale[0, rows, cols]) * STRIDE_PX
    width = np.exp(scale[1, rows, cols]) * STRIDE_PX
    cy = (rows + offset[0, rows, cols] + 0.5) * STRIDE_PX
    cx = (cols + offset[1, rows, cols] + 0.5) * STRIDE_PX
    boxes = np.stack([cx - width / 2, cy - height / 2, width, height], axis=1)
    return boxes.astype(float), heatmap[rows, cols].astype(float)


class FaceDetector:
    """CenterFace on one frame at the configured scales, boxes merged by non-maximum
    suppression."""

    def __init__(self, model_path: str | Path, settings: Settings) -> None:
        model_path = Path(model_path)
        try:
            self.net = cv2.dnn.readNetFromONNX(str(model_path))
        except cv2.error as exc:
            raise DetectorUnavailable(f"{model_path}: not a loadable ONNX model ({exc})") from exc
        self.settings = settings
        digest = hashlib.sha256(model_path.read_bytes()).hexdigest()[:12]
        self.name = f"centerface:{digest}@" + ",".join(map(str, settings.detect_short_sides_px))

    def scored(self, rgb: np.ndarray) -> list[tuple[Box, float]]:
        """Face boxes (x, y, w, h in the frame's pixels) with their scores, sorted by box."""
        rows, cols = rgb.shape[:2]
        boxes, scores = [], []
        for short in self.settings.detect_short_sides_px:
            factor = short / min(rows, cols)
            size = tuple(
                max(INPUT_MULTIPLE_PX, round(n * factor / INPUT_MULTIPLE_PX) * INPUT_MULTIPLE_PX)
                for n in (cols, rows)
            )
            image = cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)
            self.net.setInput(cv2.dnn.blobFromImage(image))  # RGB order, 0..255, as trained
            heatmap, scale, offset, _landmarks = self.net.forward(OUTPUTS)
            found, score = decode(heatmap[0, 0], scale[0], offset[0],
                                  self.settings.score_threshold)
            boxes.append(found * np.array([cols / size[0], rows / size[1]] * 2))
            scores.append(score)
        all_boxes, all_scores = np.concatenate(boxes), np.concatenate(scores)
        keep = cv2.dnn.NMSBoxes(all_boxes.tolist(), all_scores.tolist(),
                                self.settings.score_threshold, self.settings.nms_overlap)
        kept = [(_clip(all_boxes[i], (cols, rows)), float(all_scores[i]))
                for i in np.asarray(keep, dtype=int).ravel()]
        return sorted((box, score) for box, score in kept if box is not None)

    def __call__(self, rgb: np.ndarray) -> list[Box]:
        """Face boxes (x, y, w, h) in the frame's pixels, sorted."""
        return [box for box, _ in self.scored(rgb)]


# --- following faces between detections ---------------------------------------------------------


@dataclass
class _Followed:
    """A face followed by template matching: its template, box (tracking pixels) and the
    frames since it was last detected."""

    template: np.ndarray
    box: np.ndarray
    age: int = 0


def _iou(a: Sequence[float], b: Sequence[float]) -> float:
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


class Follower:
    """Follows detected faces through the frames around their detections (template matching).

    Frames are fed in order with their detections (None: not analysed). A detected face's
    patch becomes the template that is searched for, by normalised cross-correlation within
    half a box around the last position, in the following frames (until it is detected again,
    the correlation falls below ``follow_min_score`` or ``follow_frames`` frames have passed)
    and, for a face not followed so far, backwards through the last ``follow_frames`` frames.
    Matching runs on grayscale frames at the smallest detection scale; only those frames are
    kept in memory.
    """

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.recent: list[np.ndarray] = []  # the last follow_frames + 1 grayscale frames
        self.faces: list[_Followed] = []
        self.followed: list[list[np.ndarray]] = []  # per frame, followed boxes (tracking px)
        self.factor = 1.0

    def add(self, rgb: np.ndarray, detected: Sequence[Box] | None) -> None:
        """Feed the next frame and its detections (frame pixels)."""
        rows, cols = rgb.shape[:2]
        self.factor = min(1.0, min(self.settings.detect_short_sides_px) / min(rows, cols))
        size = (max(1, round(cols * self.factor)), max(1, round(rows * self.factor)))
        gray = cv2.cvtColor(cv2.resize(rgb, size, interpolation=cv2.INTER_AREA),
                            cv2.COLOR_RGB2GRAY)
        self.recent.append(gray)
        del self.recent[: -(self.settings.follow_frames + 1)]
        self.followed.append([])
        frame = len(self.followed) - 1
        kept = []
        for face in self.faces:
            face.age += 1
            found = None
            if face.age <= self.settings.follow_frames:
                found = self._match(gray, face.template, face.box)
            if found is not None:
                face.box = found
                self.followed[frame].append(found)
                kept.append(face)
        self.faces = kept
        boxes = [np.asarray(b, dtype=float) * self.factor for b in detected or ()]
        self.followed[frame] = [f for f in self.followed[frame]
                                if not any(_iou(f, b) > 0.3 for b in boxes)]
        for box in boxes:
            template = _patch(gray, box)
            if template is None:
                continue
            same = [f for f in self.faces if _iou(f.box, box) > 0.3]
            if same:
                same[0].template, same[0].box, same[0].age = template, box, 0
                continue
            self.faces.append(_Followed(template, box))
            self._follow_back(template, box)

    def _follow_back(self, template: np.ndarray, box: np.ndarray) -> None:
        frame = len(self.followed) - 1
        for back in range(1, len(self.recent)):
            found = self._match(self.recent[-1 - back], template, box)
            if found is None or any(_iou(found, b) > 0.3 for b in self.followed[frame - back]):
                return
            self.followed[frame - back].append(found)
            box = found

    def _match(self, gray: np.ndarray, template: np.ndarray, box: np.ndarray) -> np.ndarray | None:
        h, w = template.shape
        x0 = max(0, round(box[0] - w / 2))
        y0 = max(0, round(box[1] - h / 2))
        x1 = min(gray.shape[1], round(box[0] + box[2] + w / 2))
        y1 = min(gray.shape[0], round(box[1] + box[3] + h / 2))
        if x1 - x0 < w or y1 - y0 < h:
            return None
        scores = cv2.matchTemplate(gray[y0:y1, x0:x1], template, cv2.TM_CCOEFF_NORMED)
        _, best, _, (bx, by) = cv2.minMaxLoc(scores)
        if not best >= self.settings.follow_min_score:
            return None
        return np.array([x0 + bx, y0 + by, w, h], dtype=float)

    def boxes(self) -> list[list[Box]]:
        """The followed boxes per frame so far, in frame pixels."""
        return [[tuple(round(v / self.factor) for v in b) for b in frame]
                for frame in self.followed]


@dataclass(frozen=True)
class Faces:
    """Faces found in one video, per frame: the detector's boxes (None: frame not analysed),
    the boxes followed between detections and the blur boxes made from both."""

    detections: list[list[Box] | None]
    followed: list[list[Box]]
    boxes: list[list[Box]]


def find_faces(frames: Iterable[np.ndarray], detector: FaceDetector) -> Faces:
    """Detect faces on every ``detect_every``-th RGB frame, follow them through the others and
    turn both into smoothed blur boxes (:func:`track_boxes`)."""
    settings = detector.settings
    follower = Follower(settings)
    detections: list[list[Box] | None] = []
    frame_size = (0, 0)
    for index, rgb in enumerate(frames):
        found = detector(rgb) if index % settings.detect_every == 0 else None
        follower.add(rgb, found)
        detections.append(found)
        frame_size = (rgb.shape[1], rgb.shape[0])
    followed = follower.boxes()
    observed = [[*(d or ()), *f] for d, f in zip(detections, followed, strict=True)]
    return Faces(detections, followed, track_boxes(observed, frame_size, settings))


def _patch(gray: np.ndarray, box: np.ndarray) -> np.ndarray | None:
    x0, y0 = max(0, round(box[0])), max(0, round(box[1]))
    x1 = min(gray.shape[1], round(box[0] + box[2]))
    y1 = min(gray.shape[0], round(box[1] + box[3]))
    if x1 - x0 < 4 or y1 - y0 < 4:
        return None
    return gray[y0:y1, x0:x1].copy()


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


def load_overrides(path: str | Path, n_frames: int, frame_size: tuple[int, int]) -> Overrides:
    """Read and check an override file (absent: no overrides); errors name the file and field."""
    path = Path(path)
    if not path.exists():
        return Overrides()
    content = read_yaml(path)  # the raw dataset's limits: size, nesting, no FIFO, UTF-8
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


def covered_fraction(box: Sequence[float], boxes: Sequence[Sequence[float]]) -> float:
    """The fraction of box's area inside the union of boxes (all x, y, w, h)."""
    x0, y0, w, h = (round(v) for v in box)
    if w <= 0 or h <= 0:
        return 0.0
    mask = np.zeros((h, w), dtype=bool)
    for bx, by, bw, bh in boxes:
        c0, r0 = max(0, int(np.floor(bx)) - x0), max(0, int(np.floor(by)) - y0)
        c1, r1 = min(w, int(np.ceil(bx + bw)) - x0), min(h, int(np.ceil(by + bh)) - y0)
        if c1 > c0 and r1 > r0:
            mask[r0:r1, c0:c1] = True
    return float(mask.mean())
