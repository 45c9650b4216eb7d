"""Force plates, force sensors and IMUs: resampling onto frame times, tables, MMM XML streams."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from motiondb.body.model import load_marker_sets
from motiondb.errors import InputError
from motiondb.formats.mmm import MMMMotion, SensorStream, mmm_to_string, parse_mmm
from motiondb.layout import Layout
from motiondb.raw.ingest import ingest_motion, resample_to_frames
from motiondb.raw.loader import load_object, load_subject
from motiondb.recon.reconstruct import sensor_streams


def _ingest(root: Path, motion: str):
    return ingest_motion(
        root, motion,
        marker_sets={n: s.labels for n, s in load_marker_sets().items()},
        object_model=lambda o: load_object(root, o),
        subject=lambda s: load_subject(root, s),
    )


def test_resampling_keeps_slow_signals_and_averages_fast_ones() -> None:
    analog_t = np.arange(10000) / 1000.0
    frames_t = np.arange(1000) / 100.0
    slow = np.sin(2 * np.pi * 1.5 * analog_t)
    out = resample_to_frames(slow[:, None], analog_t, frames_t, 10)
    expected = np.sin(2 * np.pi * 1.5 * frames_t)
    np.testing.assert_allclose(out[1:, 0], expected[1:], atol=1e-3)  # frame 0: one-sided
    # a 100 Hz hum (one period per frame) averages out instead of aliasing into the frames
    hum = np.sin(2 * np.pi * 100.0 * analog_t + 0.3)
    assert np.abs(resample_to_frames(hum, analog_t, frames_t, 10)[5:-5]).max() < 1e-9
    constant = resample_to_frames(np.full(10000, 7.0), analog_t, frames_t, 10)
    np.testing.assert_allclose(constant, 7.0)  # the ends too
    gap = slow.copy()
    gap[5000] = np.nan
    out = resample_to_frames(gap, analog_t, frames_t, 10)
    assert np.isnan(out[500, 0]) and np.isnan(out[:, 0]).sum() <= 2
    beyond = resample_to_frames(slow, analog_t, np.array([-0.5, 5.0, 10.5]), 10)
    assert np.isnan(beyond[[0, 2], 0]).all() and np.isfinite(beyond[1, 0])


def test_push_sensor_and_imu_of_the_sample(sample_dataset: Path) -> None:
    result = _ingest(sample_dataset, "push_recovery")
    assert result.manifest.ok
    analog = result.tables["analog"].to_pandas()
    forces = result.tables["force_sensors"].to_pandas()
    assert set(forces.sensor) == {"Push"}
    push_y = analog[analog.channel == "Push.Fy"].sort_values("sample").value.to_numpy()
    np.testing.assert_array_equal(forces.fy_n.to_numpy(), push_y)
    assert 50.0 < forces.fy_n.max() < 500.0  # a hand push, in N

    frames = result.tables["sensor_frames"].to_pandas()
    assert set(zip(frames.kind, frames.source, strict=True)) == {
        ("force_sensor", "Push"), ("imu", "IMU")}
    fy = frames[(frames.source == "Push") & (frames.quantity == "fy_n")].sort_values("frame")
    assert len(fy) == result.manifest.n_frames
    # independent check: the mean of the analog samples around each frame time
    times = analog[analog.channel == "Push.Fy"].sort_values("sample").time_s.to_numpy()
    half = 0.5 / result.manifest.rate_hz
    for frame in (50, 150, 250):
        t = fy.time_s.iloc[frame]
        window = push_y[(times >= t - half - 1e-9) & (times < t + half - 1e-9)]
        assert fy.value.iloc[frame] == pytest.approx(window.mean(), rel=0.05, abs=0.5)
    gravity = frames[(frames.source == "IMU") & (frames.quantity == "acc_z_mps2")].value
    assert gravity.median() == pytest.approx(9.81, abs=0.3)  # a chest IMU at rest: +g


def test_force_plates_resampled_per_plate(sample_dataset: Path) -> None:
    result = _ingest(sample_dataset, "walk_medium_forceplates")
    frames = result.tables["sensor_frames"].to_pandas()
    plates = result.tables["force_plates"].to_pandas()
    assert set(frames[frames.kind == "force_plate"].source) == {"plate1", "plate2"}
    fz = frames[(frames.source == "plate1") & (frames.quantity == "fz_n")].value
    raw = plates[plates.plate == 1].fz_n
    # the per-frame series keeps the plate's impulse (∫ Fz dt) within 1 %
    impulse_frames = fz.sum() / result.manifest.rate_hz
    impulse_raw = raw.sum() * (plates.time_s.iloc[1] - plates.time_s.iloc[0])
    assert impulse_frames == pytest.approx(impulse_raw, rel=0.01)
    assert raw.max() > 400.0


def test_sensor_streams_round_trip_through_mmm_xml(sample_dataset: Path) -> None:
    result = _ingest(sample_dataset, "walk_medium_forceplates")
    streams = sensor_streams(result.tables["sensor_frames"])
    assert [(s.kind, s.name) for s in streams] == [("ForcePlate", "plate1"),
                                                   ("ForcePlate", "plate2")]
    n = len(streams[0].times_s)
    motion = MMMMotion.create("s01", times_s=streams[0].times_s, root_position_m=np.zeros((n, 3)),
                              root_rpy_rad=np.zeros((n, 3)), sensor_streams=streams)
    text = mmm_to_string(motion)
    assert '<Sensor type="ForcePlate" name="plate1" version="1.0">' in text
    back = parse_mmm(text)[0]
    for a, b in zip(streams, back.sensor_streams, strict=True):
        assert (a.kind, a.name) == (b.kind, b.name)
        np.testing.assert_array_equal(a.times_s, b.times_s)
        assert set(a.values) == set(b.values) == {"Force", "Torque", "CoP"}
        for key in a.values:  # CoP is NaN while a plate is unloaded: no element then
            np.testing.assert_array_equal(a.values[key], b.values[key])
    assert mmm_to_string(back) == text
    with pytest.raises(InputError, match="legacy"):
        mmm_to_string(motion, version="legacy")


def test_bad_streams_are_refused() -> None:
    with pytest.raises(InputError, match="Barometer"):
        SensorStream.create("Barometer", "b", [0.0], {})
    with pytest.raises(InputError, match="Torque"):
        SensorStream.create("IMU", "imu", [0.0], {"Torque": [[0, 0, 0]]})
    with pytest.raises(InputError, match="shape"):
        SensorStream.create("Force", "push", [0.0, 0.1], {"Force": [[0, 0, 0]]})


def test_workflow_puts_streams_into_the_motion_file(workflow_results: Path) -> None:
    from motiondb.formats.mmm import read_mmm

    motions = read_mmm(workflow_results / "motions" / "push_recovery" / "motion.xml")
    kinds = {(s.kind, s.name) for s in motions[0].sensor_streams}
    assert kinds == {("Force", "Push"), ("IMU", "IMU")}
    table = pq.read_table(Layout(workflow_results).table("sensor_frames")).to_pandas()
    assert {"push_recovery", "walk_medium_forceplates"} <= set(table.motion_id)
