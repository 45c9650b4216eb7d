"""Video files: probe real recordings, check their sync against a capture, render stick figures.

Sync convention, used throughout: ``video time = capture time + offset_s``. Video time 0 is the
first frame of the video, capture time 0 the first sample of the capture; a positive offset means
the capture started ``offset_s`` seconds after the video did.

Rendered videos are H.264 (libx264, yuv420p) in MP4 and byte-identical across runs and machines
with the same PyAV wheel: one encoder thread (x264's output depends on its thread count, whose
default follows the CPU count), no B-frames, a fixed GOP without scene-cut keyframes, and the
muxer's bitexact flag (no "encoder: Lavf..." tag; MP4 creation times stay 0).
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
from av.container import InputContainer
from av.sidedata.sidedata import Type as SideDataType
from av.video.frame import VideoFrame
from av.video.stream import VideoStream
from PIL import Image, ImageDraw

from motiondb.errors import InputError

Colour = tuple[int, int, int]
Edge = tuple[int, int]

BACKGROUND: Colour = (24, 24, 32)
GRID_COLOUR: Colour = (80, 80, 96)
FIGURE_COLOUR: Colour = (255, 255, 255)
LINE_WIDTH_PX = 2
POINT_RADIUS_PX = 3
GRID_SPACING_M = 0.5
MIN_SPAN_M = 0.1
X264_PRESET = "medium"
X264_CRF = "18"


# --- probing -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class VideoInfo:
    """What a video file holds (first video stream)."""

    duration_s: float
    fps: float
    fps_fraction: Fraction
    n_frames: int
    width: int
    height: int
    codec: str
    pix_fmt: str
    rotation_deg: int | None  # counter-clockwise display rotation; None: no display matrix
    size_bytes: int


def probe(path: str | Path) -> VideoInfo:
    """Read a video's stream properties, checking every packet is present and complete.

    Packets are demuxed (not decoded) except the first frame, so this is fast on long videos.
    Raises InputError for a missing, empty, non-video, truncated or undecodable file.
    """
    path = Path(path)
    size = _file_size(path)
    try:
        with av.open(str(path)) as container:
            return _inspect(path, container, size)
    except av.FFmpegError as exc:
        problem = exc.strerror or str(exc)
        raise InputError(
            path, f"not a readable video ({problem}); truncated or not a video?"
        ) from exc


def _file_size(path: Path) -> int:
    if not path.exists():
        raise InputError(path, "file not found")
    if not path.is_file():
        raise InputError(path, "not a regular file")
    size = path.stat().st_size
    if size == 0:
        raise InputError(path, "empty file (0 bytes)")
    return size


def _inspect(path: Path, container: InputContainer, size: int) -> VideoInfo:
    if not container.streams.video:
        raise InputError(path, "no video stream")
    stream = container.streams.video[0]
    rate = stream.average_rate or stream.guessed_rate
    if not rate:
        raise InputError(path, "video stream has no frame rate")
    n_frames, first = _scan_packets(path, container, stream)
    if stream.frames and n_frames < stream.frames:
        raise InputError(path, f"truncated: {n_frames} of {stream.frames} video frames present")
    if stream.duration and stream.time_base:
        duration_s = float(stream.duration * stream.time_base)
    else:
        duration_s = float(n_frames / rate)
    rotation = first.rotation if SideDataType.DISPLAYMATRIX in first.side_data else None
    return VideoInfo(
        duration_s=duration_s,
        fps=float(rate),
        fps_fraction=Fraction(rate),
        n_frames=n_frames,
        width=stream.codec_context.width,
        height=stream.codec_context.height,
        codec=stream.codec_context.name,
        pix_fmt=first.format.name,
        rotation_deg=rotation,
        size_bytes=size,
    )


def _scan_packets(
    path: Path, container: InputContainer, stream: VideoStream
) -> tuple[int, VideoFrame]:
    """Count the video packets (rejecting incomplete ones) and decode the first frame."""
    n_packets = 0
    first: VideoFrame | None = None
    for packet in container.demux(stream):
        if packet.size:  # size 0: the end-of-stream packet that flushes the decoder
            n_packets += 1
            if packet.is_corrupt:
                raise InputError(path, f"truncated or corrupt: video packet {n_packets} incomplete")
        if first is None:
            first = next(iter(packet.decode()), None)
    if first is None:
        raise InputError(path, "no decodable video frame")
    return n_packets, first


# --- sync ----------------------------------------------------------------------------------------


def check_sync(
    info: VideoInfo,
    offset_s: float,
    capture_duration_s: float,
    *,
    tolerance_s: float | None = None,
) -> list[str]:
    """Problems with the video covering the capture (empty list: it does).

    With video time = capture time + offset_s, the capture occupies video times
    [offset_s, offset_s + capture_duration_s], which must lie within [0, info.duration_s] up to
    tolerance_s (default: one video frame).
    """
    tolerance = 1.0 / info.fps if tolerance_s is None else tolerance_s
    if not tolerance >= 0:
        raise ValueError(f"tolerance_s must be >= 0, got {tolerance_s}")
    if not math.isfinite(offset_s):
        return [f"sync offset {offset_s} s is not a finite number"]
    if not (math.isfinite(capture_duration_s) and capture_duration_s > 0):
        return [f"capture duration {capture_duration_s} s is not a positive number"]
    video_s = info.duration_s
    start, end = offset_s, offset_s + capture_duration_s
    if start >= video_s or end <= 0:
        return [
            f"sync offset {offset_s:+.3f} s out of range: the capture spans video time "
            f"{start:.3f} to {end:.3f} s, the video 0 to {video_s:.3f} s"
        ]
    problems = []
    if start < -tolerance:
        problems.append(
            f"the capture starts {-start:.3f} s before the video (sync offset {offset_s:+.3f} s)"
        )
    if end > video_s + tolerance:
        problems.append(
            f"the video is {end - video_s:.3f} s too short: it ends at {video_s:.3f} s, "
            f"the capture at video time {end:.3f} s"
        )
    return problems


# --- camera and projection -----------------------------------------------------------------------


@dataclass(frozen=True)
class Camera:
    """Orthographic camera: world point p goes to pixel
    (cx + scale·(p·right − a0), cy − scale·(p·up − b0)), (cx, cy) the image centre."""

    right: tuple[float, float, float]
    up: tuple[float, float, float]
    centre: tuple[float, float]  # (a0, b0): view-plane point shown at the image centre
    scale_px_per_m: float
    size: tuple[int, int]


def view_axes(azimuth_deg: float, elevation_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """Image right and up axes (world, z up) of a camera looking from the given direction.

    The camera sits in direction (cos e·cos a, cos e·sin a, sin e) from the figure, a the
    azimuth about +z from +x and e the elevation above the floor.
    """
    a, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    towards_camera = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    right = np.array([-math.sin(a), math.cos(a), 0.0])
    return right, np.cross(towards_camera, right)


def fit_camera(
    point_sets: Sequence[np.ndarray],
    size: tuple[int, int],
    *,
    azimuth_deg: float,
    elevation_deg: float,
    margin_px: int = 8,
    floor_z: float = 0.0,
) -> Camera:
    """The camera that fits the bounding box of all finite points (and the floor) in the image."""
    xyz = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in point_sets])
    xyz = xyz[np.isfinite(xyz).all(axis=1)]
    if len(xyz) == 0:
        raise ValueError("no finite point to frame")
    low, high = xyz.min(axis=0), xyz.max(axis=0)
    low[2], high[2] = min(low[2], floor_z), max(high[2], floor_z)
    corners = np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])]
    )
    right, up = view_axes(azimuth_deg, elevation_deg)
    a, b = corners @ right, corners @ up
    width, height = size
    span_a = max(float(a.max() - a.min()), MIN_SPAN_M)
    span_b = max(float(b.max() - b.min()), MIN_SPAN_M)
    scale = min((width - 1 - 2 * margin_px) / span_a, (height - 1 - 2 * margin_px) / span_b)
    return Camera(
        right=tuple(right.tolist()),
        up=tuple(up.tolist()),
        centre=(float(a.max() + a.min()) / 2, float(b.max() + b.min()) / 2),
        scale_px_per_m=scale,
        size=size,
    )


def project(camera: Camera, xyz: np.ndarray) -> np.ndarray:
    """Pixel coordinates (..., 2) as (column, row) of world points (..., 3); NaN stays NaN."""
    xyz = np.asarray(xyz, dtype=float)
    a = xyz @ np.asarray(camera.right) - camera.centre[0]
    b = xyz @ np.asarray(camera.up) - camera.centre[1]
    cx, cy = (camera.size[0] - 1) / 2, (camera.size[1] - 1) / 2
    return np.stack([cx + camera.scale_px_per_m * a, cy - camera.scale_px_per_m * b], axis=-1)


def floor_grid(
    point_sets: Sequence[np.ndarray], *, spacing_m: float = GRID_SPACING_M, floor_z: float = 0.0
) -> np.ndarray:
    """Floor lines (k, 2, 3) on a square grid covering the points' xy extent plus one cell."""
    xyz = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in point_sets])
    xy = xyz[np.isfinite(xyz).all(axis=1), :2]
    low = (np.floor(xy.min(axis=0) / spacing_m) - 1) * spacing_m
    high = (np.ceil(xy.max(axis=0) / spacing_m) + 1) * spacing_m
    xs = np.arange(low[0], high[0] + spacing_m / 2, spacing_m)
    ys = np.arange(low[1], high[1] + spacing_m / 2, spacing_m)
    along_y = [[[x, low[1], floor_z], [x, high[1], floor_z]] for x in xs]
    along_x = [[[low[0], y, floor_z], [high[0], y, floor_z]] for y in ys]
    return np.array(along_y + along_x, dtype=float)


# --- drawing -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PointGroup:
    """Points drawn in one colour, with optional edges: (n_frames, n_points, 3) in metres."""

    points: np.ndarray
    colour: Colour
    edges: Sequence[Edge] = ()


@dataclass(frozen=True, eq=False)
class Layer:
    """One group's pixel coordinates (n_points, 2) in one frame, ready to draw."""

    pixels: np.ndarray
    colour: Colour
    edges: Sequence[Edge]


def draw_frame(size: tuple[int, int], grid_px: np.ndarray, layers: Sequence[Layer]) -> Image.Image:
    """An RGB image of floor lines (k, 2, 2) and layers; non-finite points are not drawn."""
    image = Image.new("RGB", size, BACKGROUND)
    draw = ImageDraw.Draw(image)
    for start, end in grid_px:
        draw.line([tuple(start), tuple(end)], fill=GRID_COLOUR, width=1)
    for layer in layers:
        finite = np.isfinite(layer.pixels).all(axis=1)
        for i, j in layer.edges:
            if finite[i] and finite[j]:
                draw.line(
                    [tuple(layer.pixels[i]), tuple(layer.pixels[j])],
                    fill=layer.colour,
                    width=LINE_WIDTH_PX,
                )
        for x, y in layer.pixels[finite]:
            r = POINT_RADIUS_PX
            draw.ellipse([x - r, y - r, x + r, y + r], fill=layer.colour)
    return image


# --- timing and encoding -------------------------------------------------------------------------


def as_rate(value: float | Fraction) -> Fraction:
    """A frame rate as an exact fraction (floats to the nearest ratio with denominator ≤ 1001)."""
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"frame rate must be a positive number, got {value}")
    return Fraction(value).limit_denominator(1001)


def video_samples(n_samples: int, fps: Fraction, video_fps: Fraction) -> np.ndarray:
    """Capture sample shown by each video frame: frame k at time k/video_fps shows the nearest
    sample. The video lasts at least as long as the capture (n_samples/fps)."""
    n_video = math.ceil(n_samples * video_fps / fps)
    nearest = [math.floor(k * fps / video_fps + Fraction(1, 2)) for k in range(n_video)]
    return np.minimum(np.array(nearest, dtype=int), n_samples - 1)


def encode_h264(
    images: Iterable[Image.Image], size: tuple[int, int], fps: Fraction, path: str | Path
) -> None:
    """Write RGB images of one even size as deterministic H.264 (yuv420p) MP4, atomically."""
    if size[0] % 2 or size[1] % 2:
        raise ValueError(f"yuv420p needs an even width and height, got {size}")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        _encode(images, size, fps, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _encode(
    images: Iterable[Image.Image], size: tuple[int, int], fps: Fraction, path: Path
) -> None:
    keyint = math.ceil(fps)  # one keyframe a second
    options = {"fflags": "+bitexact", "movflags": "+faststart"}
    with av.open(str(path), "w", format="mp4", container_options=options) as container:
        stream = container.add_stream(
            "libx264",
            rate=fps,
            options={
                "preset": X264_PRESET,
                "crf": X264_CRF,
                "x264-params": f"keyint={keyint}:scenecut=0:bframes=0",
            },
        )
        stream.width, stream.height = size
        stream.pix_fmt = "yuv420p"
        stream.codec_context.thread_count = 1
        for index, image in enumerate(images):
            frame = VideoFrame.from_image(image).reformat(format="yuv420p")
            frame.pts = index
            container.mux(stream.encode(frame))
        container.mux(stream.encode(None))


# --- rendering -----------------------------------------------------------------------------------


def render_stick_figure(
    points: np.ndarray,
    bones: Sequence[Edge],
    fps: float | Fraction,
    path: str | Path,
    *,
    size: tuple[int, int] = (320, 240),
    video_fps: float | Fraction | None = None,
    groups: Sequence[PointGroup] = (),
    colour: Colour = FIGURE_COLOUR,
    azimuth_deg: float = 60.0,
    elevation_deg: float = 15.0,
) -> Camera:
    """Render a stick figure (and extra point groups) to an H.264 MP4; returns the camera used.

    points: (n_frames, n_points, 3) metres, z up, sampled at fps; NaN points are not drawn.
    bones: (i, j) point index pairs. The fixed orthographic camera fits the whole motion; the
    default view is from the front-right of a subject facing +y (MMM model frame). The video runs
    at video_fps (default: fps), frame k showing the sample nearest capture time k/video_fps, so
    video time = capture time (sync offset 0) whatever the rate. Groups are drawn under the figure.
    """
    figure = PointGroup(np.asarray(points, dtype=float), colour, tuple(bones))
    layers_3d = [*groups, figure]
    _check_groups(layers_3d)
    rate = as_rate(fps)
    frame_rate = rate if video_fps is None else as_rate(video_fps)
    all_points = [g.points for g in layers_3d]
    camera = fit_camera(all_points, size, azimuth_deg=azimuth_deg, elevation_deg=elevation_deg)
    grid_px = project(camera, floor_grid(all_points))
    pixels = [project(camera, g.points) for g in layers_3d]
    samples = video_samples(len(figure.points), rate, frame_rate)
    images = (
        draw_frame(
            size,
            grid_px,
            [Layer(p[s], g.colour, g.edges) for p, g in zip(pixels, layers_3d, strict=True)],
        )
        for s in samples
    )
    encode_h264(images, size, frame_rate, path)
    return camera


def _check_groups(groups: Sequence[PointGroup]) -> None:
    n_frames = len(groups[-1].points)
    for group in groups:
        shape = np.shape(group.points)
        if len(shape) != 3 or shape[2] != 3 or shape[0] == 0:
            raise ValueError(f"points must be (n_frames > 0, n_points, 3), got {shape}")
        if shape[0] != n_frames:
            raise ValueError(f"all groups need {n_frames} frames, got {shape[0]}")
        bad = [e for e in group.edges if not all(0 <= i < shape[1] for i in e)]
        if bad:
            raise ValueError(f"edges {bad} refer to points outside 0..{shape[1] - 1}")
