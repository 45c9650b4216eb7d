"""Video probing on real recordings, sync checks, and deterministic stick-figure rendering."""

from __future__ import annotations

from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pytest
from PIL import Image

from motiondb.errors import InputError
from motiondb.media.video import (
    Camera,
    PointGroup,
    VideoInfo,
    as_rate,
    check_sync,
    encode_h264,
    fit_camera,
    probe,
    project,
    render_stick_figure,
    video_samples,
    view_axes,
)

CAPTURE_HZ = 100
VIDEO_FPS = 25
PIVOT = (0.0, 0.0, 1.5)
FOOT = (-0.4, 0.0, 0.0)
BALL = (0.3, 0.6, 0.1)
RED = (255, 0, 0)


def _video(shared_data: Path, cam: str) -> Path:
    return shared_data / "video" / f"pose2sim_single_{cam}.mp4"


def _info(duration_s: float = 10.0, fps: int = 25) -> VideoInfo:
    return VideoInfo(
        duration_s=duration_s,
        fps=float(fps),
        fps_fraction=Fraction(fps),
        n_frames=round(duration_s * fps),
        width=320,
        height=240,
        codec="h264",
        pix_fmt="yuv420p",
        rotation_deg=None,
        size_bytes=1,
    )


def _pendulum(seconds: float = 2.0) -> np.ndarray:
    """(n, 3, 3): bob, pivot, foot of the stand; the 1 m pendulum swings ±0.6 rad in x-z."""
    t = np.arange(round(seconds * CAPTURE_HZ)) / CAPTURE_HZ
    angle = 0.6 * np.sin(np.pi * t)
    points = np.zeros((len(t), 3, 3))
    points[:, 0] = np.stack([np.sin(angle), np.zeros_like(t), PIVOT[2] - np.cos(angle)], axis=1)
    points[:, 1] = PIVOT
    points[:, 2] = FOOT
    return points


def _decoded_rgb(path: Path) -> list[np.ndarray]:
    with av.open(str(path)) as container:
        return [f.to_ndarray(format="rgb24") for f in container.decode(container.streams.video[0])]


def _patch(rgb: np.ndarray, pixel: np.ndarray) -> np.ndarray:
    """Mean colour of the 3×3 pixels around a (column, row) point."""
    col, row = np.rint(pixel).astype(int)
    return rgb[row - 1 : row + 2, col - 1 : col + 2].reshape(-1, 3).mean(axis=0)


# --- probe ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cam", "codec", "size_bytes"),
    [
        ("cam01", "h264", 387_775),
        ("cam02", "vp9", 540_548),  # the data README says H.264; the file's stream is VP9 (+ AAC)
    ],
)
def test_probe_real_videos(shared_data: Path, cam: str, codec: str, size_bytes: int) -> None:
    info = probe(_video(shared_data, cam))
    assert (info.width, info.height) == (1080, 1920)
    assert info.fps_fraction == Fraction(60) and info.fps == 60.0
    assert info.n_frames == 100
    assert info.duration_s == pytest.approx(100 / 60)
    assert info.codec == codec and info.pix_fmt == "yuv420p"
    assert info.rotation_deg is None
    assert info.size_bytes == size_bytes


def test_probe_reads_rotation(tmp_path: Path) -> None:
    path = tmp_path / "rotated.mp4"
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=10)
        stream.width, stream.height, stream.pix_fmt = 64, 48, "yuv420p"
        stream.set_display_rotation(90)
        for i in range(3):
            frame = av.VideoFrame.from_image(Image.new("RGB", (64, 48), (i * 80, 0, 0)))
            frame.pts = i
            container.mux(stream.encode(frame))
        container.mux(stream.encode(None))
    info = probe(path)
    assert info.rotation_deg == 90 and info.n_frames == 3


def _rejected(path: Path) -> str:
    with pytest.raises(InputError) as caught:
        probe(path)
    message = str(caught.value)
    assert message.startswith(str(path))
    return message


def test_probe_rejects_missing_empty_and_non_video(tmp_path: Path) -> None:
    assert "not found" in _rejected(tmp_path / "missing.mp4")
    empty = tmp_path / "empty.mp4"
    empty.write_bytes(b"")
    assert "empty" in _rejected(empty)
    text = tmp_path / "notes.mp4"
    text.write_text("this is not a video\n" * 50)
    assert "not a readable video" in _rejected(text)
    assert "not a regular file" in _rejected(tmp_path)


def test_probe_rejects_truncated_copies(shared_data: Path, tmp_path: Path) -> None:
    for cam in ("cam01", "cam02"):
        data = _video(shared_data, cam).read_bytes()
        cut = tmp_path / f"{cam}_cut.mp4"
        cut.write_bytes(data[: len(data) * 9 // 10])
        message = _rejected(cut)
        # cam01 keeps its index at the end (lost), cam02 at the start (packets missing)
        assert "truncated" in message


def test_probe_rejects_copy_cut_at_a_packet_boundary(shared_data: Path, tmp_path: Path) -> None:
    source = _video(shared_data, "cam02")
    with av.open(str(source)) as container:
        boundary = container.streams.video[0].index_entries[60].pos
    cut = tmp_path / "cam02_60.mp4"
    cut.write_bytes(source.read_bytes()[:boundary])
    assert "truncated: 60 of 100 video frames present" in _rejected(cut)


# --- check_sync ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("offset_s", "capture_s"),
    [
        (1.0, 8.0),  # inside
        (0.0, 10.0),  # exactly the video
        (-0.03, 10.0),  # early start within one frame (0.04 s)
        (0.0, 10.03),  # late end within one frame
    ],
)
def test_check_sync_accepts_covered_capture(offset_s: float, capture_s: float) -> None:
    assert check_sync(_info(), offset_s, capture_s) == []


def test_check_sync_reports_shortfalls() -> None:
    info = _info()
    assert check_sync(info, 3.0, 8.0) == [
        "the video is 1.000 s too short: it ends at 10.000 s, the capture at video time 11.000 s"
    ]
    assert check_sync(info, -0.5, 5.0) == [
        "the capture starts 0.500 s before the video (sync offset -0.500 s)"
    ]
    assert len(check_sync(info, -1.0, 12.0)) == 2
    assert check_sync(info, 0.0, 10.01, tolerance_s=0.0) == [
        "the video is 0.010 s too short: it ends at 10.000 s, the capture at video time 10.010 s"
    ]


def test_check_sync_reports_offset_out_of_range() -> None:
    info = _info()
    assert check_sync(info, 12.0, 5.0) == [
        "sync offset +12.000 s out of range: the capture spans video time 12.000 to 17.000 s, "
        "the video 0 to 10.000 s"
    ]
    assert "out of range" in check_sync(info, -6.0, 5.0)[0]
    assert "not a finite number" in check_sync(info, float("nan"), 5.0)[0]
    assert "not a positive number" in check_sync(info, 0.0, 0.0)[0]
    with pytest.raises(ValueError, match="tolerance_s"):
        check_sync(info, 0.0, 1.0, tolerance_s=-1.0)


def test_check_sync_on_real_video(shared_data: Path) -> None:
    info = probe(_video(shared_data, "cam01"))  # 1.667 s
    assert check_sync(info, 0.1, 1.5) == []
    assert check_sync(info, 0.0, 2.0) == [
        "the video is 0.333 s too short: it ends at 1.667 s, the capture at video time 2.000 s"
    ]


# --- camera, timing ------------------------------------------------------------------------------


def test_view_axes_front_view() -> None:
    right, up = view_axes(90.0, 0.0)  # camera on +y looking back at the origin
    np.testing.assert_allclose(right, [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)


def test_fit_camera_frames_all_points_within_margin() -> None:
    points = np.array([[[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 2.0], [np.nan, 0, 0]]])
    camera = fit_camera([points], (202, 202), azimuth_deg=90.0, elevation_deg=0.0, margin_px=10)
    pixels = project(camera, points[0])
    # 2 m tall fills 181 px; +x is on the image left seen from +y; z up is image up
    np.testing.assert_allclose(pixels[:3], [[191, 191], [10, 191], [100.5, 10]])
    assert np.isnan(pixels[3]).all()


def test_video_samples_and_rates() -> None:
    np.testing.assert_array_equal(video_samples(200, Fraction(100), Fraction(25)), range(0, 200, 4))
    np.testing.assert_array_equal(video_samples(10, Fraction(100), Fraction(30)), [0, 3, 7])
    np.testing.assert_array_equal(video_samples(3, Fraction(100), Fraction(100)), [0, 1, 2])
    assert as_rate(30000 / 1001) == Fraction(30000, 1001)
    with pytest.raises(ValueError, match="positive"):
        as_rate(0)


# --- rendering -----------------------------------------------------------------------------------


def _render(path: Path, points: np.ndarray) -> Camera:
    ball = PointGroup(np.tile(BALL, (len(points), 1, 1)), RED)
    return render_stick_figure(
        points, [(0, 1), (1, 2)], CAPTURE_HZ, path, video_fps=VIDEO_FPS, groups=[ball]
    )


def test_render_is_byte_identical_and_probes_back(tmp_path: Path) -> None:
    points = _pendulum()
    _render(tmp_path / "a.mp4", points)
    _render(tmp_path / "b.mp4", points)
    assert (tmp_path / "a.mp4").read_bytes() == (tmp_path / "b.mp4").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mp4", "b.mp4"]  # no temp files left
    info = probe(tmp_path / "a.mp4")
    assert (info.width, info.height, info.codec, info.pix_fmt) == (320, 240, "h264", "yuv420p")
    assert info.fps_fraction == VIDEO_FPS and info.n_frames == 50
    assert info.duration_s == pytest.approx(2.0)
    assert check_sync(info, 0.0, len(points) / CAPTURE_HZ) == []


def test_render_draws_figure_where_projected(tmp_path: Path) -> None:
    points = _pendulum()
    points[100:110, 0] = np.nan  # bob missing for 0.1 s: video frames 25, 26, 27
    camera = _render(tmp_path / "p.mp4", points)
    frames = _decoded_rgb(tmp_path / "p.mp4")
    pivot = project(camera, np.array(PIVOT))
    for k in (12, 37):  # swung to +x, swung to −x
        bob = points[4 * k, 0]
        assert abs(bob[0]) > 0.5
        assert _patch(frames[k], project(camera, bob)).min() > 200  # white bob
        assert _patch(frames[k], project(camera, bob * [-1, 1, 1])).max() < 60  # background
        assert _patch(frames[k], pivot).min() > 200
        assert project(camera, bob)[1] > pivot[1] + 40  # the bob hangs below the pivot
    assert _patch(frames[0], project(camera, np.array(BALL))) @ [1, -1, -1] > 150  # red ball
    hidden = project(camera, _pendulum()[104, 0])
    assert _patch(frames[26], hidden).max() < 60  # NaN point (and its bone) not drawn


def test_failed_render_leaves_existing_file(tmp_path: Path) -> None:
    target = tmp_path / "out.mp4"
    target.write_bytes(b"old")

    def images() -> Iterator[Image.Image]:
        yield Image.new("RGB", (32, 32))
        raise RuntimeError("drawing failed")

    with pytest.raises(RuntimeError, match="drawing failed"):
        encode_h264(images(), (32, 32), Fraction(25), target)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.mp4"]
    with pytest.raises(ValueError, match="even"):
        encode_h264([], (33, 32), Fraction(25), target)


def test_render_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\(n_frames > 0, n_points, 3\)"):
        render_stick_figure(np.zeros((5, 2)), [], 100, tmp_path / "x.mp4")
    with pytest.raises(ValueError, match=r"outside 0\.\.1"):
        render_stick_figure(np.zeros((5, 2, 3)), [(0, 2)], 100, tmp_path / "x.mp4")
    with pytest.raises(ValueError, match="no finite point"):
        render_stick_figure(np.full((5, 2, 3), np.nan), [], 100, tmp_path / "x.mp4")
    assert not (tmp_path / "x.mp4").exists()
