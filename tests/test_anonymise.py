"""Face anonymisation and web transcodes: tracking, overrides, blurring, MP4 layout, workflow."""

from __future__ import annotations

import itertools
import struct
from pathlib import Path, PurePosixPath

import av
import cv2
import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml
from PIL import Image

from motiondb.errors import InputError
from motiondb.files import sha256
from motiondb.layout import Layout
from motiondb.media import anonymise, publish
from motiondb.raw.planning import blur_overrides_of

FRAMES = 12  # first 0.2 s of the 60 fps reference videos: keeps the test fast
FACES = Path(__file__).parent / "data" / "reference_video_faces.yaml"


@pytest.fixture(scope="module")
def detector() -> anonymise.FaceDetector:
    """The workflow's face detector (CenterFace from the pinned deface wheel)."""
    return anonymise.FaceDetector(anonymise.find_model(), anonymise.Settings())


@pytest.fixture(scope="module")
def processed(shared_data, detector, tmp_path_factory) -> dict[str, tuple[Path, publish.WebVideo]]:
    """The first FRAMES frames of both reference videos, anonymised and transcoded."""
    out = {}
    for path in sorted((shared_data / "video").glob("*.mp4")):
        folder = tmp_path_factory.mktemp(path.stem)
        out[path.stem] = (folder, publish.process_video(
            path, folder, path.stem, True, detector, publish.WebSettings(), max_frames=FRAMES))
    return out


def _laplacian_variance(rgb: np.ndarray) -> float:
    return float(cv2.Laplacian(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), cv2.CV_64F).var())


def _decode(path: Path) -> list[np.ndarray]:
    with av.open(str(path)) as container:
        return [f.to_ndarray(format="rgb24") for f in container.decode(video=0)]


def _top_level_boxes(path: Path) -> list[str]:
    data, boxes, offset = path.read_bytes(), [], 0
    while offset + 8 <= len(data):
        size, kind = struct.unpack(">I4s", data[offset : offset + 8])
        if size == 1:
            size = struct.unpack(">Q", data[offset + 8 : offset + 16])[0]
        boxes.append(kind.decode("latin-1"))
        offset += size if size else len(data)
    return boxes


def test_tracking_fills_gaps_holds_and_dilates():
    settings = anonymise.Settings(max_gap_frames=3, hold_frames=2, smooth_frames=1, padding=0.5)
    face = (100, 100, 40, 40)
    moved = (110, 100, 40, 40)
    detections = [None] * 20
    detections[5], detections[8] = [face], [moved]  # a gap of 2 frames: filled
    detections[15] = [(300, 300, 20, 20)]  # another face far away: its own track
    boxes = anonymise.track_boxes(detections, (640, 480), settings)
    expected = [False] * 3 + [True] * 8 + [False] * 2 + [True] * 5 + [False] * 2
    assert [bool(b) for b in boxes] == expected
    assert boxes[5] == [(80, 80, 80, 80)]  # 40 px box grown by half its size on every side
    assert boxes[8] == [(90, 80, 80, 80)]
    x_mid = boxes[6][0][0] + boxes[6][0][2] / 2
    assert 120 < x_mid < 130  # interpolated between the two detections' centres (120, 130)
    assert boxes[15] == [(290, 290, 40, 40)]


def test_tracking_splits_long_gaps_and_clips():
    settings = anonymise.Settings(max_gap_frames=2, hold_frames=0, smooth_frames=1, padding=0.0)
    detections = [[(0, 0, 10, 10)]] + [None] * 9 + [[(630, 470, 20, 20)]]
    boxes = anonymise.track_boxes(detections, (640, 480), settings)
    assert boxes[0] == [(0, 0, 10, 10)] and not any(boxes[1:10])
    assert boxes[10] == [(630, 470, 10, 10)]


def test_overrides_add_and_remove(tmp_path):
    video = tmp_path / "cam1.mp4"
    path = video.with_name(blur_overrides_of(PurePosixPath(video.name)).name)
    assert path.name == "cam1.blur.yaml"
    path.write_text(
        "add:\n  - {frames: [2, 3], box: [10, 20, 30, 40]}\n"
        "remove:\n  - {frames: [0, 0], box: [0, 0, 50, 50]}\n  - {frames: [4, 4]}\n"
    )
    overrides = anonymise.load_overrides(path, 5, (640, 480))
    tracked = [[(0, 0, 20, 20), (100, 100, 20, 20)]] + [[(100, 100, 20, 20)]] * 4
    boxes = anonymise.apply_overrides(tracked, overrides, (640, 480))
    assert boxes[0] == [(100, 100, 20, 20)]  # the box centred in the removal box is gone
    assert boxes[1] == [(100, 100, 20, 20)]
    assert boxes[2] == boxes[3] == [(10, 20, 30, 40), (100, 100, 20, 20)]
    assert boxes[4] == []
    assert anonymise.load_overrides(tmp_path / "none.blur.yaml", 5, (640, 480)) == (
        anonymise.Overrides())


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("add: [{frames: [0, 9], box: [0, 0, 5, 5]}]\n", "add[0].frames: frame 9 is beyond"),
        ("add: [{frames: [0, 1]}]\n", "add[0].box: box must be"),
        ("remove: [{frames: [3, 1]}]\n", "remove[0].frames"),
        ("add: [{frames: [0, 1], box: [900, 0, 5, 5]}]\n", "lies outside"),
        ("blur: []\n", "unknown keys ['blur']"),
        ("add: [unclosed\n", "expected valid YAML, found a syntax error at line 2"),
        ("[" * 50_000 + "]" * 50_000, "exceeded maximum nesting depth"),
    ],
)
def test_override_errors_name_the_file_and_entry(tmp_path, text, message):
    path = tmp_path / "cam1.blur.yaml"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        anonymise.load_overrides(path, 5, (640, 480))
    assert str(path) in str(error.value) and message in str(error.value)


def test_reference_videos_are_blurred_wherever_a_face_is(processed):
    for folder, made in processed.values():
        assert made.frames == FRAMES and made.frames_analysed == FRAMES // 2
        assert made.frames_with_faces == made.frames_analysed  # the bystander, in every frame
        assert made.frames_blurred == FRAMES
        blurred, original = _decode(folder / made.anonymised), _decode(folder / made.internal)
        assert len(blurred) == len(original) == FRAMES
        assert all(not np.array_equal(b, o) for b, o in zip(blurred, original, strict=True))


def test_faces_found_and_blurred_against_hand_marked_boxes(shared_data, detector):
    """Every 10th frame of the reference videos, faces marked by hand (tests/data): the blur
    boxes must cover at least 80 % of a face's box."""
    truth = yaml.safe_load(FACES.read_text())
    covered: dict[str, list[float]] = {"subject": [], "bystander": []}
    detected: dict[str, list[bool]] = {"subject": [], "bystander": []}
    for name, people in truth.items():
        frames = publish.frames_rgb(shared_data / "video" / name, None)
        faces = anonymise.find_faces(itertools.islice(frames, 100), detector)
        for who, boxes in people.items():
            for frame, box in boxes.items():
                covered[who].append(anonymise.covered_fraction(box, faces.boxes[frame]))
            for frame, found in enumerate(faces.detections):
                if found is not None:
                    box = boxes[min(boxes, key=lambda k: abs(k - frame))]  # nearest marked one
                    detected[who].append(any(_centre_near(f, box) for f in found))
    blurred = {who: np.mean(np.array(c) >= 0.8) for who, c in covered.items()}
    found = {who: np.mean(d) for who, d in detected.items()}
    print(f"blurred {blurred}, detected {found}")
    assert blurred["bystander"] == 1.0 and found["bystander"] >= 0.95  # measured 1.0, 0.99
    # the subject's face is already pixelated in the source; found in 34 % / 44 % of the
    # analysed frames, followed through most of the others: 19 of the 20 marked frames
    assert blurred["subject"] >= 0.85 and found["subject"] >= 0.25


def _centre_near(found: tuple, box: list) -> bool:
    """found's centre lies within box grown by a quarter of its size on every side."""
    cx, cy = found[0] + found[2] / 2, found[1] + found[3] / 2
    x, y, w, h = box
    return x - w / 4 <= cx <= x + w * 1.25 and y - h / 4 <= cy <= y + h * 1.25


def test_covered_fraction():
    assert anonymise.covered_fraction((0, 0, 10, 10), [(5, 0, 20, 20)]) == 0.5
    assert anonymise.covered_fraction((0, 0, 10, 10), [(5, 0, 20, 20), (0, 0, 5, 5)]) == 0.75
    assert anonymise.covered_fraction((0, 0, 10, 10), [(20, 20, 5, 5)]) == 0.0


def test_decode_recovers_a_box_from_the_network_outputs():
    heatmap = np.zeros((24, 32))
    heatmap[10, 7] = 0.9  # centre in grid cell (row 10, column 7)
    heatmap[3, 3] = 0.2  # below the threshold
    scale = np.zeros((2, 24, 32))
    scale[:, 10, 7] = np.log([48 / 4, 36 / 4])  # height 48, width 36 pixels
    offset = np.zeros((2, 24, 32))
    offset[:, 10, 7] = [0.25, 0.5]
    boxes, scores = anonymise.decode(heatmap, scale, offset, 0.5)
    cx, cy = (7 + 0.5 + 0.5) * 4, (10 + 0.25 + 0.5) * 4
    np.testing.assert_allclose(boxes, [[cx - 18, cy - 24, 36, 48]])
    np.testing.assert_allclose(scores, [0.9])


def _textured_frames(path: list[tuple[int, int]], size=(320, 240), patch=40) -> list[np.ndarray]:
    """Grey noise frames with one high-contrast textured square at each (x, y) of path."""
    rng = np.random.default_rng(7)
    texture = rng.integers(0, 256, (patch, patch), dtype=np.uint8)
    frames = []
    for x, y in path:
        gray = rng.integers(100, 140, (size[1], size[0]), dtype=np.uint8)
        if x >= 0:
            gray[y : y + patch, x : x + patch] = texture
        frames.append(np.repeat(gray[:, :, None], 3, axis=2))
    return frames


def test_follower_follows_a_face_forwards_and_backwards():
    settings = anonymise.Settings(detect_short_sides_px=(240,), follow_frames=5)
    path = [(50 + 3 * k, 60 + 2 * k) for k in range(12)] + [(-1, -1)] * 2
    frames = _textured_frames(path)
    follower = anonymise.Follower(settings)
    for k, rgb in enumerate(frames):
        detected = [(*path[k], 40, 40)] if k == 4 else None  # one detection, in frame 4
        follower.add(rgb, detected)
    boxes = follower.boxes()
    assert boxes[4] == []  # the detection itself is not repeated
    for k in [*range(0, 4), *range(5, 10)]:  # 4 frames back, 5 forward (follow_frames)
        assert boxes[k] == [(*path[k], 40, 40)], k
    assert boxes[10:] == [[], [], [], []]  # beyond follow_frames, and gone from the picture


def test_follower_stops_when_the_face_disappears():
    settings = anonymise.Settings(detect_short_sides_px=(240,), follow_frames=30)
    path = [(100, 100)] * 3 + [(-1, -1)] * 3 + [(100, 100)] * 2
    follower = anonymise.Follower(settings)
    for k, rgb in enumerate(_textured_frames(path)):
        follower.add(rgb, [(100, 100, 40, 40)] if k == 0 else None)
    assert [len(b) for b in follower.boxes()] == [0, 1, 1, 0, 0, 0, 0, 0]


def _first_frame_with_a_face(shared_data, detector) -> tuple[np.ndarray, list]:
    """The first of every 3rd frame (of the first 36, both reference videos) with a face."""
    for name in ("pose2sim_single_cam02.mp4", "pose2sim_single_cam01.mp4"):
        with av.open(str(shared_data / "video" / name)) as container:
            for index, frame in enumerate(container.decode(video=0)):
                if index >= 36:
                    break
                if index % 3 == 0:
                    rgb = frame.to_ndarray(format="rgb24")
                    faces = detector(rgb)
                    if faces:
                        return rgb, faces
    raise AssertionError("no face found in the first 36 frames of either reference video")


def test_blur_removes_detail_and_the_face(shared_data, detector):
    frame, faces = _first_frame_with_a_face(shared_data, detector)
    boxes = anonymise.track_boxes([faces], (frame.shape[1], frame.shape[0]), detector.settings)[0]
    blurred = anonymise.blur_boxes(frame, boxes, detector.settings.pixel_blocks)
    for x, y, w, h in boxes:
        region = (slice(y, y + h), slice(x, x + w))
        ratio = _laplacian_variance(blurred[region]) / _laplacian_variance(frame[region])
        assert ratio < 0.05, ratio  # more than 95 % of the detail (Laplacian variance) is gone
    outside = np.ones(frame.shape[:2], bool)
    for x, y, w, h in boxes:
        outside[y : y + h, x : x + w] = False
    assert np.array_equal(blurred[outside], frame[outside])
    assert not any(
        any(bx <= fx + fw / 2 < bx + bw and by <= fy + fh / 2 < by + bh for bx, by, bw, bh in boxes)
        for fx, fy, fw, fh in detector(blurred)
    )


def test_web_transcode_is_faststart_h264_with_poster_and_thumbs(processed):
    folder, made = processed["pose2sim_single_cam02"]  # VP9 in, H.264 out
    for name in (made.anonymised, made.internal):
        boxes = _top_level_boxes(folder / name)
        assert boxes.index("moov") < boxes.index("mdat"), boxes
        with av.open(str(folder / name)) as container:
            stream = container.streams.video[0]
            assert stream.codec_context.name == "h264"
            assert (stream.codec_context.width, stream.codec_context.height) == (720, 1280)
            assert stream.average_rate == 60
            first = next(container.decode(stream))
            assert first.format.name == "yuv420p"
    with Image.open(folder / made.poster) as poster:
        assert poster.format == "JPEG" and poster.size == (720, 1280)
    with Image.open(folder / made.thumbs) as thumbs:
        assert thumbs.format == "JPEG" and thumbs.size == (8 * 50, 90)  # 90 px high, 9:16


def test_transcode_is_deterministic(shared_data, detector, tmp_path):
    source = shared_data / "video" / "pose2sim_single_cam01.mp4"
    runs = []
    for run in ("a", "b"):
        publish.process_video(source, tmp_path / run, "cam01", True, detector,
                               publish.WebSettings(max_size_px=640), max_frames=8)
        runs.append({p.relative_to(tmp_path / run): p.read_bytes()
                     for p in sorted((tmp_path / run).rglob("*")) if p.is_file()})
    assert len(runs[0]) == 4 and runs[0] == runs[1]


def test_workflow_publishes_sample_videos(workflow_results):
    table = pq.read_table(Layout(workflow_results).table("videos")).to_pylist()
    assert table and all(r["status"] == "ok" for r in table), table
    for row in table:
        assert row["visibility"] == "public" and row["path"].endswith(".mp4")
        mp4 = workflow_results / row["path"]
        assert sha256(mp4) == row["sha256"] and mp4.stat().st_size == row["bytes"]
        assert (workflow_results / row["poster"]).is_file()
        assert (workflow_results / row["thumbs"]).is_file()
        internal = mp4.parent / "internal" / mp4.name
        assert internal.is_file() and internal != mp4
        assert len(_decode(mp4)) == row["frames"]
    analysed = sum(r["frames_analysed"] for r in table)
    false_alarms = sum(r["frames_with_faces"] for r in table)  # stick figures have no faces
    # measured: 66 of 903 analysed frames (7.3 %), all on a figure's head markers
    assert analysed > 0 and false_alarms <= 0.1 * analysed
