"""C3D writer: round trips through ezc3d (and the project's reader when it is available), the
force-plate convention checked against real files, validation, atomicity and determinism."""

from __future__ import annotations

import os
import pickle
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from motiondb.errors import InputError
from motiondb.formats.c3d_writer import (
    AnalogChannel,
    ForcePlate,
    c3d_bytes,
    plate_axes,
    plate_channels,
    write_c3d,
)

RATE_HZ = 100.0
ANALOG_RATE_HZ = 1000.0
RATIO = 10
N_FRAMES = 60
N_ANALOG = N_FRAMES * RATIO
LOADED_N = 50.0
"""CoP is compared where the vertical force exceeds this (the reader's NaN threshold or more)."""


@dataclass(frozen=True)
class _Event:
    label: str
    context: str
    time_s: float


def _read_c3d():
    """The project's reader, or skip while it is not importable."""
    try:
        from motiondb.formats.c3d import read_c3d
    except ImportError as exc:
        pytest.skip(f"motiondb.formats.c3d.read_c3d not available yet: {exc}")
    return read_c3d


def _ezc3d(path: Path, plates: bool = False) -> ezc3d.c3d:
    return ezc3d.c3d(str(path), extract_forceplat_data=plates)


def _param(c3d: ezc3d.c3d, group: str, name: str):
    return c3d["parameters"][group][name]["value"]


def _raw_frames(content: bytes) -> np.ndarray:
    """The data section as (n_frames, words) float32, decoded independently of any reader."""
    n_points, analog_words, first, last = struct.unpack_from("<HHHH", content, 2)
    data_start = struct.unpack_from("<H", content, 16)[0]
    words = 4 * n_points + analog_words
    n_frames = last - first + 1
    start = (data_start - 1) * 512
    return np.frombuffer(content, "<f4", n_frames * words, start).reshape(n_frames, words)


# --------------------------------------------------------------------------- synthetic inputs


def _markers(n_frames: int = N_FRAMES, n_markers: int = 5, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    base = rng.uniform([-1.0, -1.0, 0.05], [2.0, 1.0, 1.8], (n_markers, 3))
    t = np.arange(n_frames)[:, None, None] / RATE_HZ
    points = base[None] + 0.3 * np.sin(2 * np.pi * 0.7 * t + np.arange(n_markers)[None, :, None])
    if n_markers >= 4 and n_frames >= 14:
        points[10:14, 1] = np.nan  # a gap
        points[0, 3, 2] = np.nan  # one NaN coordinate: the whole marker is missing
    return points


def _corners(centre, x_axis, y_axis, size=(0.6, 0.4)) -> np.ndarray:
    """C3D corners of a plate with the given lab directions of its x and y axes."""
    centre, x, y = (np.asarray(v, dtype=float) for v in (centre, x_axis, y_axis))
    hx, hy = size[0] / 2 * x, size[1] / 2 * y
    return np.array([centre + hx + hy, centre - hx + hy, centre - hx - hy, centre + hx - hy])


PLATE_LAYOUTS = {
    # Plate axes rotated 180° about z relative to the lab: x = −X, y = −Y, z = +Z (up).
    "rotated_180_about_z": (_corners((1.2, 0.45, 0.0), (-1, 0, 0), (0, -1, 0)), (0, 0, -0.04)),
    # Vicon/AMTI layout: x = −X, y = +Y, z = −Z (into the floor); ORIGIN stored with z > 0.
    "vicon_z_down": (
        _corners((-0.25, 0.25, 0.0), (-1, 0, 0), (0, 1, 0), (0.5, 0.5)),
        (0.0012, -0.0008, 0.0405),
    ),
    # AMTI turned 90° like OpenSim's walking2.c3d: x = −Y, y = −X, z = −Z.
    "walking2_z_down": (
        _corners((0.9, 0.6, 0.0), (0, -1, 0), (-1, 0, 0), (0.46, 0.51)),
        (0, 0, 0.038),
    ),
}


def _stance(corners: np.ndarray, origin, n: int = N_ANALOG) -> ForcePlate:
    """A stance on the plate: vertical GRF 0 → 800 N → 0, shear, CoP moving heel to toe."""
    s = np.linspace(0.0, 1.0, n)
    fz = 800.0 * np.sin(np.pi * s)
    force = np.column_stack([0.15 * fz * np.cos(np.pi * s), -0.05 * fz, fz])
    centre = corners.mean(axis=0)
    cop = np.column_stack(
        [centre[0] - 0.10 + 0.20 * s, centre[1] - 0.03 + 0.05 * s, np.full(n, centre[2])]
    )
    tz = 2.0 * np.sin(2 * np.pi * s)
    return ForcePlate(corners, np.asarray(origin), force_n=force, cop_m=cop, tz_nm=tz)


def _emg() -> list[AnalogChannel]:
    t = np.arange(N_ANALOG) / ANALOG_RATE_HZ
    return [
        AnalogChannel("EMG.TA", "V", 1e-3 * np.sin(2 * np.pi * 40 * t), "tibialis anterior"),
        AnalogChannel("Trigger", "V", np.where(t > 0.3, 5.0, 0.0)),
    ]


def _full_kwargs() -> dict:
    points = _markers()
    return {
        "rate_hz": RATE_HZ,
        "labels": ["s01:LASI", "s01:RASI", "s02:LASI", "s02:RASI", "cup1"],
        "points_m": points,
        "analog_rate_hz": ANALOG_RATE_HZ,
        "analogs": _emg(),
        "force_plates": [_stance(*PLATE_LAYOUTS["vicon_z_down"])],
        "events": [_Event("Foot Strike", "Left", 0.12), ("Foot Off", "Right", 0.31)],
        "subject_names": ["s01", "s02"],
        "first_frame": 1,
    }


# --------------------------------------------------------------------------- markers


def test_points_are_stored_in_mm_with_missing_as_zero_and_residual_minus_one(tmp_path: Path):
    points = _markers()
    labels = [f"M{i}" for i in range(points.shape[1])]
    path = write_c3d(tmp_path / "points.c3d", rate_hz=RATE_HZ, labels=labels, points_m=points)
    c3d = _ezc3d(path)
    missing = np.isnan(points).any(axis=-1)

    assert _param(c3d, "POINT", "UNITS") == ["mm"]
    assert _param(c3d, "POINT", "LABELS") == labels
    assert float(_param(c3d, "POINT", "RATE")[0]) == RATE_HZ
    xyz = c3d["data"]["points"][:3].transpose(2, 1, 0)  # (frames, markers, 3) in mm
    np.testing.assert_allclose(xyz[~missing], 1000.0 * points[~missing], atol=1e-3)
    assert np.isnan(xyz[missing]).all()
    residuals = c3d["data"]["meta_points"]["residuals"][0].T
    assert (residuals[missing] == -1).all() and (residuals[~missing] == 0).all()

    raw = _raw_frames(path.read_bytes()).reshape(N_FRAMES, -1, 4)
    assert (raw[missing] == [0.0, 0.0, 0.0, -1.0]).all()
    np.testing.assert_array_equal(raw[~missing][:, :3], (1000.0 * points[~missing]).astype("<f4"))


@pytest.mark.parametrize("units", ["m", "cm", "mm"])
def test_point_units(tmp_path: Path, units: str):
    points = _markers(n_markers=2)
    path = write_c3d(
        tmp_path / "u.c3d", rate_hz=RATE_HZ, labels=["A", "B"], points_m=points, units=units
    )
    c3d = _ezc3d(path)
    factor = {"m": 1.0, "cm": 100.0, "mm": 1000.0}[units]
    assert _param(c3d, "POINT", "UNITS") == [units]
    xyz = c3d["data"]["points"][:3].transpose(2, 1, 0)
    np.testing.assert_allclose(xyz / factor, points, atol=1e-6, equal_nan=True)


def test_first_frame_and_more_than_255_markers(tmp_path: Path):
    points = _markers(n_frames=4, n_markers=300)
    labels = [f"M{i:03d}" for i in range(300)]
    path = write_c3d(
        tmp_path / "many.c3d", rate_hz=RATE_HZ, labels=labels, points_m=points, first_frame=25
    )
    c3d = _ezc3d(path)
    assert c3d["header"]["points"]["first_frame"] == 24  # ezc3d counts from 0
    assert c3d["header"]["points"]["last_frame"] == 27
    assert _param(c3d, "POINT", "LABELS") + _param(c3d, "POINT", "LABELS2") == labels
    xyz = c3d["data"]["points"][:3].transpose(2, 1, 0)
    np.testing.assert_allclose(xyz / 1000.0, points, atol=1e-6, equal_nan=True)


# --------------------------------------------------------------------------- analog, events


def test_analog_channels_round_trip(tmp_path: Path):
    channels = _emg()
    path = write_c3d(
        tmp_path / "analog.c3d",
        rate_hz=RATE_HZ,
        labels=["A"],
        points_m=_markers(n_markers=1),
        analog_rate_hz=ANALOG_RATE_HZ,
        analogs=channels,
    )
    c3d = _ezc3d(path)
    assert c3d["header"]["analogs"]["frame_rate"] == ANALOG_RATE_HZ
    assert float(_param(c3d, "ANALOG", "RATE")[0]) == ANALOG_RATE_HZ
    assert _param(c3d, "ANALOG", "LABELS") == ["EMG.TA", "Trigger"]
    assert _param(c3d, "ANALOG", "UNITS") == ["V", "V"]
    assert _param(c3d, "ANALOG", "DESCRIPTIONS") == ["tibialis anterior", ""]
    assert list(_param(c3d, "ANALOG", "SCALE")) == [1.0, 1.0]
    assert list(_param(c3d, "ANALOG", "OFFSET")) == [0, 0]
    assert list(_param(c3d, "ANALOG", "GEN_SCALE")) == [1.0]
    analogs = c3d["data"]["analogs"][0]
    assert analogs.shape == (2, N_ANALOG)
    for row, channel in zip(analogs, channels, strict=True):
        np.testing.assert_allclose(row, channel.data, rtol=1e-7, atol=1e-12)


def test_analog_rate_defaults_to_the_point_rate(tmp_path: Path):
    channel = AnalogChannel("Sync", "V", np.arange(N_FRAMES, dtype=float))
    path = write_c3d(
        tmp_path / "a.c3d", rate_hz=RATE_HZ, labels=["A"], points_m=_markers(n_markers=1),
        analogs=[channel],
    )
    c3d = _ezc3d(path)
    assert c3d["header"]["analogs"]["frame_rate"] == RATE_HZ
    np.testing.assert_array_equal(c3d["data"]["analogs"][0, 0], channel.data)


def test_events_and_subject_prefixes(tmp_path: Path):
    path = write_c3d(tmp_path / "full.c3d", **_full_kwargs())
    c3d = _ezc3d(path)
    assert _param(c3d, "EVENT", "USED")[0] == 2
    assert _param(c3d, "EVENT", "LABELS") == ["Foot Strike", "Foot Off"]
    assert _param(c3d, "EVENT", "CONTEXTS") == ["Left", "Right"]
    times = _param(c3d, "EVENT", "TIMES")  # (2, n): minutes, seconds
    np.testing.assert_allclose(60 * times[0] + times[1], [0.12, 0.31], atol=1e-6)
    assert list(_param(c3d, "EVENT", "ICON_IDS")) == [1, 2]

    assert _param(c3d, "SUBJECTS", "NAMES") == ["s01", "s02"]
    assert _param(c3d, "SUBJECTS", "LABEL_PREFIXES") == ["s01:", "s02:"]
    assert _param(c3d, "SUBJECTS", "USES_PREFIXES")[0] == 1
    assert _param(c3d, "SUBJECTS", "USED")[0] == 2
    assert _param(c3d, "POINT", "LABELS") == _full_kwargs()["labels"]


def test_no_subjects_group_without_subject_names(tmp_path: Path):
    path = write_c3d(tmp_path / "p.c3d", rate_hz=RATE_HZ, labels=["A"], points_m=_markers(3, 1))
    assert "SUBJECTS" not in _ezc3d(path)["parameters"]
    assert "EVENT" not in _ezc3d(path)["parameters"]


# --------------------------------------------------------------------------- force plates


@pytest.mark.parametrize("layout", sorted(PLATE_LAYOUTS))
def test_force_plate_ground_reaction_round_trips_through_ezc3d(tmp_path: Path, layout: str):
    corners, origin = PLATE_LAYOUTS[layout]
    plate = _stance(corners, origin)
    path = write_c3d(
        tmp_path / "plate.c3d",
        rate_hz=RATE_HZ,
        labels=["A"],
        points_m=_markers(n_markers=1),
        analog_rate_hz=ANALOG_RATE_HZ,
        force_plates=[plate],
    )
    c3d = _ezc3d(path, plates=True)
    assert list(_param(c3d, "FORCE_PLATFORM", "TYPE")) == [2]
    assert _param(c3d, "FORCE_PLATFORM", "CHANNEL")[:, 0].tolist() == [1, 2, 3, 4, 5, 6]
    assert _param(c3d, "ANALOG", "LABELS") == ["Fx1", "Fy1", "Fz1", "Mx1", "My1", "Mz1"]
    assert _param(c3d, "ANALOG", "UNITS") == ["N", "N", "N", "Nmm", "Nmm", "Nmm"]
    stored_corners = _param(c3d, "FORCE_PLATFORM", "CORNERS")[:, :, 0].T
    np.testing.assert_allclose(stored_corners, 1000 * corners, atol=1e-3)
    stored_origin = _param(c3d, "FORCE_PLATFORM", "ORIGIN")[:, 0]
    np.testing.assert_allclose(stored_origin, 1000 * np.array(origin), atol=1e-4)

    platform = c3d["data"]["platform"][0]
    assert (platform["unit_force"], platform["unit_moment"], platform["unit_position"]) == (
        "N", "Nmm", "mm"
    )
    # ezc3d returns the ground reaction on the subject in the lab: +z up while standing.
    force = platform["force"].T
    np.testing.assert_allclose(force, plate.force_n, atol=2e-3)
    assert force[:, 2].max() == pytest.approx(800.0, abs=0.1)
    loaded = plate.force_n[:, 2] > LOADED_N
    cop = platform["center_of_pressure"].T / 1000.0
    np.testing.assert_allclose(cop[loaded], plate.cop_m[loaded], atol=1e-6)
    vertical_tz = np.zeros((N_ANALOG, 3))
    vertical_tz[:, 2] = plate.tz_nm
    free = platform["Tz"].T / 1000.0  # N·mm → N·m, a lab vector along the plate normal
    np.testing.assert_allclose(free[loaded], vertical_tz[loaded], atol=1e-4)
    # Its moment is about the centre of the working surface (lab axes, N·mm).
    arm = plate.cop_m - corners.mean(axis=0)
    expected = np.cross(arm, plate.force_n) + vertical_tz
    np.testing.assert_allclose(platform["moment"].T / 1000.0, expected, atol=1e-3)

    # The stored channels are the GRF in plate axes: Fz < 0 under load on a z-down plate.
    fz_channel = c3d["data"]["analogs"][0, 2]
    z_down = plate_axes(corners)[2, 2] < 0
    assert (fz_channel.min() if z_down else fz_channel.max()) == pytest.approx(
        -800.0 if z_down else 800.0, abs=0.1
    )


def test_force_plates_follow_the_convention_of_real_files(shared_data: Path):
    """On real files (OpenSim's walking2, a Vicon Plug-in Gait trial), ezc3d's platform output
    is OpenSim's expected GRF, and plate_channels turns it back into the stored channels."""
    folder = shared_data / "c3d" / "forceplates"
    for name in ("walking2.c3d", "PiG_Motion-FlatFoot-Full.c3d"):
        c3d = _ezc3d(folder / name, plates=True)
        analogs = c3d["data"]["analogs"][0]
        for i, platform in enumerate(c3d["data"]["platform"]):
            load = np.abs(platform["force"][2]) > 1.0  # ezc3d's CoP is 0/0 without load
            plate = ForcePlate(
                corners=platform["corners"].T / 1000.0,
                origin=_param(c3d, "FORCE_PLATFORM", "ORIGIN")[:, i] / 1000.0,
                force_n=platform["force"].T[load],
                cop_m=platform["center_of_pressure"].T[load] / 1000.0,
                tz_nm=platform["Tz"][2, load] / 1000.0,
            )
            stored = analogs[_param(c3d, "FORCE_PLATFORM", "CHANNEL")[:, i] - 1].T[load]
            scale = np.abs(stored).max(axis=0)
            np.testing.assert_allclose(plate_channels(plate, units="mm") / scale, stored / scale,
                                       atol=1e-9, err_msg=f"{name} plate {i + 1}")

    expected = _sto(folder / "std_cop_walking2_grfs.sto")
    c3d = _ezc3d(folder / "walking2.c3d", plates=True)
    index = np.round(expected["time"] * c3d["header"]["analogs"]["frame_rate"]).astype(int)
    for k, platform in enumerate(c3d["data"]["platform"], start=1):
        force = np.column_stack([expected[f"f{k}_{j}"] for j in (1, 2, 3)])
        cop = np.column_stack([expected[f"p{k}_{j}"] for j in (1, 2, 3)])
        np.testing.assert_allclose(platform["force"][:, index].T, force, atol=1e-4)
        assert force[:, 2].max() > 500.0  # OpenSim's GRF: +z up under load
        loaded = force[:, 2] > LOADED_N
        np.testing.assert_allclose(platform["center_of_pressure"][:, index].T[loaded], cop[loaded],
                                   atol=1e-4)


def _sto(path: Path) -> dict[str, np.ndarray]:
    lines = path.read_text().splitlines()
    start = lines.index("endheader") + 1
    columns = lines[start].split()
    values = np.array([[float(v) for v in line.split()] for line in lines[start + 1 :]])
    return {name: values[:, i] for i, name in enumerate(columns)}


def test_nan_cop_is_allowed_without_load(tmp_path: Path):
    corners, origin = PLATE_LAYOUTS["vicon_z_down"]
    plate = _stance(corners, origin)
    cop = plate.cop_m.copy()
    unloaded = np.abs(plate.force_n[:, 2]) < 20.0
    cop[unloaded] = np.nan
    plate = ForcePlate(corners, origin, plate.force_n, cop, plate.tz_nm)
    path = write_c3d(
        tmp_path / "nan.c3d", rate_hz=RATE_HZ, labels=["A"], points_m=_markers(n_markers=1),
        analog_rate_hz=ANALOG_RATE_HZ, force_plates=[plate],
    )
    platform = _ezc3d(path, plates=True)["data"]["platform"][0]
    np.testing.assert_allclose(platform["force"].T, plate.force_n, atol=2e-3)
    loaded = plate.force_n[:, 2] > LOADED_N
    read_cop = platform["center_of_pressure"].T / 1000
    np.testing.assert_allclose(read_cop[loaded], cop[loaded], atol=1e-6)


# --------------------------------------------------------------------------- the project's reader


def test_round_trip_through_the_project_reader(tmp_path: Path):
    read_c3d = _read_c3d()
    kwargs = _full_kwargs()
    kwargs["first_frame"] = 11
    path = write_c3d(tmp_path / "full.c3d", **kwargs)
    recording = read_c3d(path)

    assert recording.rate_hz == RATE_HZ and recording.first_frame == 11
    assert recording.point_units == "mm"
    assert recording.labels == ("LASI", "RASI", "LASI", "RASI", "cup1")
    assert recording.prefixes == ("s01", "s01", "s02", "s02", "")
    expected = kwargs["points_m"].copy()
    expected[np.isnan(expected).any(axis=-1)] = np.nan  # a NaN coordinate: the marker is missing
    np.testing.assert_allclose(recording.markers, expected, atol=1e-6, equal_nan=True)

    analog = recording.analog
    assert analog.rate_hz == ANALOG_RATE_HZ
    assert analog.labels == ("Fx1", "Fy1", "Fz1", "Mx1", "My1", "Mz1", "EMG.TA", "Trigger")
    assert analog.units[-2:] == ("V", "V")
    for k, channel in enumerate(kwargs["analogs"], start=6):
        np.testing.assert_allclose(analog.data[:, k], channel.data, rtol=1e-7, atol=1e-12)

    assert [(e.label, e.context) for e in recording.events] == [
        ("Foot Strike", "Left"), ("Foot Off", "Right"),
    ]
    np.testing.assert_allclose([e.time_s for e in recording.events], [0.12, 0.31], atol=1e-6)

    (plate,) = kwargs["force_plates"]
    (read,) = recording.force_plates
    np.testing.assert_allclose(read.forces, plate.force_n, atol=2e-3)
    loaded = plate.force_n[:, 2] > 100.0
    np.testing.assert_allclose(read.cop[loaded], plate.cop_m[loaded], atol=1e-6)
    np.testing.assert_allclose(read.free_moment[loaded, 2], plate.tz_nm[loaded], atol=1e-4)
    np.testing.assert_allclose(read.free_moment[loaded, :2], 0.0, atol=1e-4)


@pytest.mark.parametrize("layout", sorted(PLATE_LAYOUTS))
def test_plate_layouts_through_the_project_reader(tmp_path: Path, layout: str):
    read_c3d = _read_c3d()
    plate = _stance(*PLATE_LAYOUTS[layout])
    path = write_c3d(
        tmp_path / "plate.c3d", rate_hz=RATE_HZ, labels=["A"], points_m=_markers(n_markers=1),
        analog_rate_hz=ANALOG_RATE_HZ, force_plates=[plate],
    )
    (read,) = read_c3d(path).force_plates
    np.testing.assert_allclose(read.forces, plate.force_n, atol=2e-3)
    loaded = plate.force_n[:, 2] > 100.0
    np.testing.assert_allclose(read.cop[loaded], plate.cop_m[loaded], atol=1e-6)


# --------------------------------------------------------------------------- determinism, I/O


def test_identical_inputs_give_identical_bytes(tmp_path: Path):
    first = write_c3d(tmp_path / "one" / "a.c3d", **_full_kwargs())
    second = write_c3d(tmp_path / "two" / "another_name.c3d", **_full_kwargs())
    content = first.read_bytes()
    assert content == second.read_bytes() == c3d_bytes(**_full_kwargs())
    assert len(content) % 512 == 0
    assert b"another_name" not in content and str(tmp_path).encode() not in content
    # ezc3d's own group: its version (pinned in requirements.lock) is all it adds of itself.
    assert _param(_ezc3d(first), "EZC3D", "VERSION") == [ezc3d.__version__]


def _polynomial_kwargs() -> dict:
    """Inputs made with + − × ÷ only (no random generator, no libm), the same on every machine."""
    n = 20
    s = np.arange(n * RATIO) / (n * RATIO - 1)
    t = np.arange(n)[:, None] / n
    points = np.stack([t + 0.5, 0.25 - t * t, 1.0 + 0.125 * t], axis=-1)[:, [0, 0, 0], :]
    points = points + np.array([[0.0, 0.0, 0.0], [0.1, 0.2, -0.3], [-0.7, 0.05, 0.4]])
    points[3:6, 1] = np.nan
    corners, origin = PLATE_LAYOUTS["vicon_z_down"]
    centre = corners.mean(axis=0)
    fz = 3200.0 * s * (1.0 - s)
    plate = ForcePlate(
        corners=corners,
        origin=np.asarray(origin),
        force_n=np.column_stack([0.15 * fz * (1.0 - 2.0 * s), -0.05 * fz, fz]),
        cop_m=np.column_stack([centre[0] - 0.1 + 0.2 * s, centre[1] + 0.03 * s, 0.0 * s]),
        tz_nm=8.0 * s * (1.0 - s) * (2.0 * s - 1.0),
    )
    return {
        "rate_hz": RATE_HZ,
        "labels": ["s01:LASI", "s01:RASI", "box1"],
        "points_m": points,
        "analog_rate_hz": ANALOG_RATE_HZ,
        "analogs": [AnalogChannel("Ramp", "V", s / 3.0)],
        "force_plates": [plate],
        "events": [("Foot Strike", "Left", 0.05)],
        "subject_names": ["s01"],
        "first_frame": 3,
    }


def test_bytes_are_the_same_in_a_fresh_process(tmp_path: Path):
    """Nothing of the process (memory contents, time, random state) enters the file."""
    inputs = tmp_path / "inputs.pickle"
    inputs.write_bytes(pickle.dumps(_polynomial_kwargs()))
    script = (
        "import pickle, sys; from pathlib import Path; "
        "from motiondb.formats.c3d_writer import write_c3d; "
        "write_c3d(sys.argv[2], **pickle.loads(Path(sys.argv[1]).read_bytes()))"
    )
    child = tmp_path / "child.c3d"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    subprocess.run([sys.executable, "-c", script, inputs, child], check=True, env=env)
    here = write_c3d(tmp_path / "here.c3d", **_polynomial_kwargs())
    assert child.read_bytes() == here.read_bytes() == c3d_bytes(**_polynomial_kwargs())


def test_stored_values_read_back_exactly_as_float32(tmp_path: Path):
    """What the file holds is the inputs rounded once to float32, read alike by both readers."""
    kwargs = _polynomial_kwargs()
    path = write_c3d(tmp_path / "p.c3d", **kwargs)
    c3d = _ezc3d(path)
    points_mm = (1000.0 * kwargs["points_m"]).astype(np.float32).astype(np.float64)
    missing = np.isnan(points_mm).any(axis=-1)
    xyz = c3d["data"]["points"][:3].transpose(2, 1, 0)
    np.testing.assert_array_equal(xyz[~missing], points_mm[~missing])
    assert np.isnan(xyz[missing]).all() and missing[3:6, 1].all() and missing.sum() == 3
    (plate,) = kwargs["force_plates"]
    channels = np.hstack([plate_channels(plate), kwargs["analogs"][0].data[:, None]])
    np.testing.assert_array_equal(c3d["data"]["analogs"][0].T, channels.astype(np.float32))
    assert c3d["header"]["points"]["first_frame"] == 2  # ezc3d counts from 0
    assert _param(c3d, "EVENT", "TIMES")[1, 0] == np.float32(0.05)

    read_c3d = _read_c3d()
    recording = read_c3d(path)
    assert recording.first_frame == 3
    np.testing.assert_allclose(recording.markers, points_mm / 1000.0, rtol=1e-15, equal_nan=True)
    np.testing.assert_array_equal(recording.analog.data, c3d["data"]["analogs"][0].T)


def test_write_is_atomic(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    path = tmp_path / "t.c3d"
    path.write_bytes(b"old")
    kwargs = {"rate_hz": RATE_HZ, "labels": ["A"], "points_m": _markers(3, 1)}

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        write_c3d(path, **kwargs)
    monkeypatch.undo()
    assert path.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.c3d"]

    with pytest.raises(InputError):
        write_c3d(path, **{**kwargs, "rate_hz": -1.0})
    assert path.read_bytes() == b"old"

    write_c3d(path, **kwargs)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.c3d"]
    assert path.read_bytes() == c3d_bytes(**kwargs)
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600


# --------------------------------------------------------------------------- validation


def _plate_with(**changes) -> ForcePlate:
    corners, origin = PLATE_LAYOUTS["vicon_z_down"]
    plate = _stance(corners, origin)
    names = ("corners", "origin", "force_n", "cop_m", "tz_nm")
    fields = {name: getattr(plate, name) for name in names}
    return ForcePlate(**{**fields, **changes})


def _bad_cop() -> np.ndarray:
    cop = _plate_with().cop_m.copy()
    cop[N_ANALOG // 2] = np.nan
    return cop


_SKEW = np.array([[0.0, 0.0, 0.0]] * 3 + [[0.1, 0.0, 0.0]])

BAD_INPUTS = {
    "analog rate not a multiple": (
        {"analog_rate_hz": 1050.0},
        "analog_rate_hz",
        "integer multiple",
    ),
    "label count": ({"labels": ["s01:LASI"]}, "labels", "1 labels for 5 markers"),
    "duplicate label": (
        {"labels": ["s01:LASI", "s01:LASI", "s02:LASI", "s02:RASI", "cup1"]},
        "labels",
        "more than once",
    ),
    "unknown prefix": (
        {"labels": ["s01:LASI", "s01:RASI", "s03:LASI", "s02:RASI", "cup1"]},
        "labels[2]",
        "not in subject_names",
    ),
    "event context": ({"events": [("Foot Strike", "left", 0.1)]}, "events[0].context", "'left'"),
    "event time": (
        {"events": [("Foot Strike", "Left", float("nan"))]},
        "events[0].time_s",
        "finite",
    ),
    "analog length": (
        {"analogs": [AnalogChannel("X", "V", np.zeros(N_FRAMES))]},
        "analogs[0].data",
        f"expected ({N_ANALOG},)",
    ),
    "analog label clash": (
        {"analogs": [AnalogChannel("Fz1", "N", np.zeros(N_ANALOG))]},
        "analogs",
        "'Fz1' occurs more than once",
    ),
    "non-ascii label": ({"analogs": [AnalogChannel("Kraft°", "N", np.zeros(N_ANALOG))]},
                        "analogs[0].label", "ASCII"),
    "force on the plate instead of the GRF": (
        {"force_plates": [_plate_with(force_n=-_plate_with().force_n)]},
        "force_plates[0].force_n",
        "not the force on the plate",
    ),
    "NaN CoP under load": (
        {"force_plates": [_plate_with(cop_m=_bad_cop())]},
        "force_plates[0].cop_m",
        "NaN",
    ),
    "CoP off the plate": (
        {"force_plates": [_plate_with(cop_m=_plate_with().cop_m + np.array([0.5, 0.0, 0.0]))]},
        "force_plates[0].cop_m",
        "outside the plate",
    ),
    "CoP in mm": (
        {"force_plates": [_plate_with(cop_m=_plate_with().cop_m * 1000.0)]},
        "force_plates[0].cop_m",
        "outside the plate",
    ),
    "CoP above the plate": (
        {"force_plates": [_plate_with(cop_m=_plate_with().cop_m + np.array([0.0, 0.0, 0.2]))]},
        "force_plates[0].cop_m",
        "off the working surface",
    ),
    "corners not a parallelogram": (
        {"force_plates": [_plate_with(corners=_plate_with().corners + _SKEW)]},
        "force_plates[0].corners",
        "parallelogram",
    ),
    "ambiguous origin": (
        {"force_plates": [_plate_with(origin=np.array([0.01, 0.0, 0.0]))]},
        "force_plates[0].origin",
        "disagree",
    ),
    "plate sample count": (
        {"force_plates": [_plate_with(tz_nm=np.zeros(3))]},
        "force_plates[0].tz_nm",
        "shape (3,)",
    ),
    "infinite point": ({"points_m": np.full((N_FRAMES, 5, 3), np.inf)}, "points_m", "infinite"),
    "flat points": ({"points_m": np.zeros((N_FRAMES, 5))}, "points_m", "expected (n_frames"),
    "units": ({"units": "inch"}, "units", "'inch'"),
    "first frame": ({"first_frame": 0}, "first_frame", "≥ 1"),
    "subject with colon": ({"subject_names": ["s01", "s:02"]}, "subject_names[1]", "':'"),
}


@pytest.mark.parametrize("case", sorted(BAD_INPUTS))
def test_bad_inputs_raise_input_errors_naming_file_and_field(tmp_path: Path, case: str):
    changes, field, fragment = BAD_INPUTS[case]
    path = tmp_path / "bad.c3d"
    with pytest.raises(InputError) as info:
        write_c3d(path, **{**_full_kwargs(), **changes})
    assert info.value.path == str(path) and info.value.field == field
    assert fragment in info.value.problem
    assert str(info.value).startswith(f"{path}: {field}: ")
    assert not path.exists()


def test_too_many_frames_for_a_c3d_header():
    with pytest.raises(InputError, match="65535"):
        c3d_bytes(rate_hz=RATE_HZ, labels=[], points_m=np.zeros((65535, 0, 3)), first_frame=2)


def test_parameters_beyond_the_c3d_size_limits(tmp_path: Path):
    long_labels = [f"{i:03d}{'x' * 197}" for i in range(200)]  # 200 × 200 bytes in one record
    with pytest.raises(InputError) as info:
        c3d_bytes(rate_hz=RATE_HZ, labels=long_labels, points_m=np.zeros((1, 200, 3)))
    assert info.value.field == "POINT:LABELS" and "parameter record" in info.value.problem

    path = tmp_path / "huge.c3d"
    n = 1300  # 1300 labels of 120 characters: more than 255 parameter blocks
    with pytest.raises(InputError) as info:
        write_c3d(
            path,
            rate_hz=RATE_HZ,
            labels=[f"{i:05d}{'x' * 115}" for i in range(n)],
            points_m=np.zeros((1, n, 3)),
        )
    assert info.value.field == "parameters" and "C3D allows 255" in info.value.problem
    assert list(tmp_path.iterdir()) == []
