"""C3D ingestion checked on real files: every robustness file, OpenSim's expected walking2
conversion, ezc3d as an independent reader, physical plausibility, and the `inspect` command."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from motiondb.body.model import load_marker_sets
from motiondb.cli import main
from motiondb.errors import InputError
from motiondb.formats.c3d import (
    COP_MIN_FORCE_N,
    C3DRecording,
    detect_marker_set,
    parse_c3d,
    read_c3d,
    split_label,
    unique_labels,
)
from motiondb.formats.c3d_summary import marker_set_labels
from motiondb.raw.ingest import analog_table, markers_table
from motiondb.resources import SHARED_DATA

ROBUSTNESS = SHARED_DATA / "c3d" / "robustness"
ROBUSTNESS_FILES = sorted(ROBUSTNESS.glob("*.c3d")) if ROBUSTNESS.is_dir() else []

# Files that must be rejected, with the phrase the error must contain; every other file of the
# folder must load.
REJECTED = {
    "Empty.c3d": "empty file (0 bytes)",
    "simple.c3d": "processor type 0",  # 1 KiB stub: header and a blank parameter block
    "phasespace_sample.c3d": "no parameters",  # data, but the parameter section is empty
    "bad_parameter_section.c3d": "corrupt parameter section: parameter EVENT:LABELS",
}

# Reads files in a child process, so that a crash (a segfault in native code, say) fails that
# file's test instead of killing pytest. Prints one JSON line per file, flushed at once.
_WORKER = """
import json, sys
import numpy as np
from motiondb.formats.c3d import read_c3d
from motiondb.errors import InputError
for path in sys.argv[1:]:
    try:
        r = read_c3d(path)
    except InputError as exc:
        print(json.dumps({"status": "rejected", "error": str(exc)}), flush=True)
        continue
    finite = np.isfinite(r.markers)
    print(json.dumps({
        "status": "loaded",
        "shape": list(r.markers.shape),
        "labels": len(r.labels),
        "nan_consistent": bool((finite.all(-1) == finite.any(-1)).all()),
        "max_abs_m": float(np.abs(r.markers[finite]).max()) if finite.any() else 0.0,
        "analog": list(r.analog.data.shape),
        "analog_finite": bool(np.isfinite(r.analog.data).all()),
        "rate_hz": r.rate_hz,
    }), flush=True)
"""


def read_in_child_processes(paths: list[Path], worker: str = _WORKER) -> dict[str, dict]:
    """Outcome of reading each file; a file whose read ends the child process is recorded as
    ``crashed`` and a new child goes on with the next file."""
    outcomes: dict[str, dict] = {}
    pending = list(paths)
    while pending:
        run = subprocess.run(
            [sys.executable, "-c", worker, *map(str, pending)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        lines = run.stdout.splitlines()
        outcomes.update({p.name: json.loads(line) for p, line in zip(pending, lines, strict=False)})
        if run.returncode != 0:
            crashed = pending[len(lines)]
            outcomes[crashed.name] = {
                "status": "crashed",
                "code": run.returncode,
                "log": run.stderr,
            }
            lines.append("")
        pending = pending[len(lines) :]
    return outcomes


@pytest.fixture(scope="session")
def robustness_runs(shared_data: Path) -> dict[str, dict]:
    return read_in_child_processes(ROBUSTNESS_FILES)


@pytest.fixture(scope="session")
def robustness(shared_data: Path) -> Path:
    return shared_data / "c3d" / "robustness"


@pytest.fixture(scope="session")
def walking2(shared_data: Path) -> C3DRecording:
    return read_c3d(shared_data / "c3d" / "forceplates" / "walking2.c3d")


# --------------------------------------------------------------------------- robustness folder


@pytest.mark.parametrize("path", ROBUSTNESS_FILES, ids=lambda p: p.name)
def test_robustness_file_loads_or_is_rejected_by_name(
    path: Path, robustness_runs: dict[str, dict]
) -> None:
    outcome = robustness_runs[path.name]
    assert outcome["status"] != "crashed", outcome
    if path.name in REJECTED:
        assert outcome["status"] == "rejected"
        assert outcome["error"].startswith(str(path))
        assert REJECTED[path.name] in outcome["error"]
        return
    assert outcome["status"] == "loaded", outcome
    n_frames, n_markers, _ = outcome["shape"]
    assert n_frames > 0 and n_markers == outcome["labels"] > 0
    assert outcome["nan_consistent"]  # a sample is missing as a whole, never one coordinate
    assert outcome["max_abs_m"] < 10.0  # metres, inside any capture volume
    assert outcome["analog"][0] % n_frames == 0 and outcome["analog_finite"]
    assert outcome["rate_hz"] > 0


def test_a_crashing_read_fails_only_its_file(tmp_path: Path) -> None:
    crashing = """
import json, os, signal, sys
for path in sys.argv[1:]:
    if path.endswith("crash.c3d"):
        os.kill(os.getpid(), signal.SIGSEGV)
    print(json.dumps({"status": "loaded"}), flush=True)
"""
    outcomes = read_in_child_processes(
        [tmp_path / f"{n}.c3d" for n in ("a", "crash", "b")], crashing
    )
    assert outcomes["crash.c3d"]["status"] == "crashed"
    assert outcomes["crash.c3d"]["code"] == -signal.SIGSEGV
    assert outcomes["a.c3d"] == outcomes["b.c3d"] == {"status": "loaded"}


def test_robustness_folder_holds_the_rejected_files(robustness: Path) -> None:
    assert set(REJECTED) <= {p.name for p in robustness.glob("*.c3d")}


SAME_DATA = {
    # c3d.org sample 2: one capture stored by Intel (pc), DEC and MIPS (sgi) machines.
    "sample02": ("pc_int", "pc_real", "dec_int", "dec_real", "sgi_int", "sgi_real"),
    # c3d.org sample 1: p = Intel, v = DEC, s = MIPS; i = integer, r = real.
    "Eb015": ("Eb015pi", "Eb015pr", "Eb015vi", "Eb015vr", "Eb015si", "Eb015sr"),
}


@pytest.mark.parametrize("names", SAME_DATA.values(), ids=SAME_DATA.keys())
def test_processor_and_storage_variants_agree(robustness: Path, names: tuple[str, ...]) -> None:
    recs = {name: read_c3d(robustness / f"{name}.c3d") for name in names}
    ref = recs[names[0]]
    # One integer count of POINT:SCALE (in m): integer files round the real coordinates.
    step = 0.28118187189102173e-3 if names[0] == "pc_int" else 0.0833333358168602e-3
    assert ref.rate_hz == 50.0 and ref.analog.rate_hz == 200.0  # DEC header floats decode
    for name, rec in recs.items():
        assert rec.labels == ref.labels, name
        np.testing.assert_array_equal(np.isnan(rec.markers), np.isnan(ref.markers), name)
        np.testing.assert_allclose(rec.markers, ref.markers, rtol=0, atol=step * 1.0001)
        np.testing.assert_array_equal(rec.analog.data, ref.analog.data, name)
        for plate, ref_plate in zip(rec.force_plates, ref.force_plates, strict=True):
            np.testing.assert_array_equal(plate.forces, ref_plate.forces, name)
            np.testing.assert_array_equal(plate.cop, ref_plate.cop, name)
    reals = [recs[name] for name in names[1::2]]
    for rec in reals[1:]:  # real storage: identical whatever the processor (DEC decoded exactly)
        np.testing.assert_array_equal(rec.markers, reals[0].markers)


def test_labels2_beyond_255_points(robustness: Path) -> None:
    rec = read_c3d(robustness / "HC002D02.c3d")
    assert len(rec.labels) + len(rec.model_outputs) == 311 > 255
    assert "LOxfordTrunkAngles" in rec.model_outputs  # first label of POINT:LABELS2
    assert rec.labels[-1] == "JUG"  # last point, from LABELS2, a modelled marker
    assert np.isfinite(rec.markers[:, -1]).all()
    assert "LHipAngles" not in rec.labels  # model outputs are not markers


def test_duplicate_labels_are_suffixed_and_reported(robustness: Path) -> None:
    rec = read_c3d(robustness / "duplicate_labels.c3d")
    assert len(rec.labels) == 48 and len(set(rec.labels)) == 48
    assert {"T8", "T8_2", "ACG", "ACG_2"} <= set(rec.labels)
    assert any("duplicate marker labels" in w and "T8" in w for w in rec.warnings)


@pytest.mark.parametrize("name", ["giant.c3d", "golf.c3d"])
def test_all_residuals_minus_one_give_all_nan(robustness: Path, name: str) -> None:
    rec = read_c3d(robustness / name)
    assert rec.n_frames > 100 and np.isnan(rec.markers).all()
    assert any("every marker sample is missing" in w for w in rec.warnings)


def test_unsigned_analog_offsets_match_the_raw_baseline(robustness: Path) -> None:
    """128analogchannels.c3d: ANALOG:FORMAT UNSIGNED, and OFFSET (int16) holds values above
    32767 as negatives. These channels' offsets are the mean of their first 10 raw samples, so
    read unsigned the first 10 scaled samples average to less than one count (|OFFSET| would
    leave 2 to 744 counts)."""
    rec = read_c3d(robustness / "128analogchannels.c3d")
    assert rec.analog.data.shape == (4038, 128)
    negative_offsets = [2, 9, 15, 17, 24, 25, 26, 29, 43, 51, 91, 96, 98, 104, 106]  # 0-based
    for channel in negative_offsets:
        values = rec.analog.data[:, channel]
        count = np.diff(np.unique(values)).min()  # one ADC count, |SCALE·GEN_SCALE|
        assert abs(values[:10].mean()) < count, rec.analog.labels[channel]


def test_kistler_plates_put_the_cop_under_the_foot(robustness: Path) -> None:
    """128analogchannels.c3d: 14 type-3 plates; markers *6 and *7 are on one foot. While that
    foot is flat (both below 6 cm) above a loaded plate, the CoP lies at the foot."""
    rec = read_c3d(robustness / "128analogchannels.c3d")
    assert [p.plate_type for p in rec.force_plates] == [3] * 14
    foot = rec.markers[:, [5, 6], :]
    flat = (foot[..., 2] < 0.06).all(axis=1)
    middle = foot.mean(axis=1)
    distances = []
    for plate in rec.force_plates:  # analog rate = marker rate here
        low, high = plate.corners.min(axis=0), plate.corners.max(axis=0)
        loaded = np.linalg.norm(plate.forces, axis=1) > 200
        above = ((middle[:, :2] >= low[:2]) & (middle[:, :2] <= high[:2])).all(axis=1)
        cop = plate.cop[loaded]
        assert ((cop >= low - 0.01) & (cop <= high + 0.01)).all()  # on the plate
        pick = loaded & above & flat
        distances.extend(np.linalg.norm(plate.cop[pick, :2] - middle[pick, :2], axis=1))
    assert len(distances) > 1000
    assert np.median(distances) < 0.03


def test_analog_channel_count_in_header_word(robustness: Path) -> None:
    rec = read_c3d(robustness / "MotionMonitorC3D.c3d")
    assert rec.analog.rate_hz == 980.0 and rec.analog.data.shape == (840 * 7, 16)
    assert any("header word 3" in w for w in rec.warnings)


@pytest.mark.parametrize(
    ("name", "warning"),
    [
        ("sgi_int.c3d", "parameter record LABELS: bad offset"),
        ("badParameterOffset.c3d", "parameter ANALOG:UNITS: its dimensions overrun"),
        ("short-copy.c3d", "POINT:DATA_START (14) differs from the header (9)"),
        ("Dance.c3d", "POINT:DATA_START (0)"),
    ],
)
def test_writer_quirks_load_with_a_warning(robustness: Path, name: str, warning: str) -> None:
    rec = read_c3d(robustness / name)
    assert any(warning in w for w in rec.warnings), rec.warnings
    assert np.isfinite(rec.markers).any()


def test_float_offset_and_description_less_labels_load(robustness: Path) -> None:
    dance = read_c3d(robustness / "Dance.c3d")  # ANALOG:OFFSET stored as floats
    assert dance.analog.data.shape == (499, 8) and np.isfinite(dance.analog.data).all()
    sing = read_c3d(robustness / "Facial-Sing.c3d")  # POINT:LABELS has no description byte
    assert len(sing.labels) == 38 and sing.labels[0] == "root-1"
    assert not sing.warnings


def _cut(data: bytes, start: int, stop: int, replacement: bytes) -> bytes:
    return data[:start] + replacement + data[stop:]


def test_malformed_bytes_are_rejected_with_the_problem(robustness: Path) -> None:
    data = (robustness / "pc_real.c3d").read_bytes()
    point_group = data.index(b"POINT", 512)
    cases = {
        "truncated: 89 frames need": data[:-3000],
        "too short for a C3D header": data[:100],
        "not a C3D file": _cut(data, 1, 2, b"\x00"),
        "no parameter section: the header points to block 200": _cut(data, 0, 1, b"\xc8"),
        "missing POINT group": _cut(data, point_group, point_group + 5, b"PXINT"),
        "the header puts the data at block 1": _cut(data, 16, 18, b"\x01\x00"),
    }
    for problem, broken in cases.items():
        with pytest.raises(InputError, match=problem) as info:
            parse_c3d(broken, "broken.c3d")
        assert str(info.value).startswith("broken.c3d: ")


def test_unreadable_path_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read the file"):
        read_c3d(tmp_path / "absent.c3d")


# --------------------------------------------------------------------------- ezc3d cross-check


# Files ezc3d 1.7.2 reads with default options (never ignore_bad_formatting, which segfaults on
# a corrupt file); it is an independent decoder of the same bytes.
EZC3D_FILES = [
    "forceplates/walking2.c3d",
    "forceplates/PiG_Motion-FlatFoot-Full.c3d",
    "robustness/dec_real.c3d",
    "robustness/Eb015vi.c3d",
    "robustness/HC002D02.c3d",
    "robustness/MotionMonitorC3D.c3d",
    "robustness/bigparlove.c3d",  # DATA_START 188 > 127
    "objects/Vicon.c3d",
]


@pytest.mark.parametrize("name", EZC3D_FILES)
def test_agrees_with_ezc3d(shared_data: Path, name: str) -> None:
    ezc3d = pytest.importorskip("ezc3d")
    path = shared_data / "c3d" / name
    rec = read_c3d(path)
    ref = ezc3d.c3d(str(path), extract_forceplat_data=True)
    point = ref["parameters"]["POINT"]
    labels = point["LABELS"]["value"] + point.get("LABELS2", {}).get("value", [])
    labels = [split_label(text)[1] for text in labels[: ref["header"]["points"]["size"]]]
    keep = [i for i, label in enumerate(labels) if label not in set(rec.model_outputs)]
    metres = {"mm": 1e-3, "m": 1.0}[point["UNITS"]["value"][0].strip()]
    expected = ref["data"]["points"][:3, keep, :].transpose(2, 1, 0) * metres
    expected[(expected == 0).all(axis=-1)] = np.nan  # ezc3d keeps the all-zero convention
    np.testing.assert_allclose(rec.markers, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rec.analog.data, ref["data"]["analogs"][0].T, rtol=1e-12)
    for plate, platform in zip(rec.force_plates, ref["data"]["platform"], strict=True):
        length = 1e-3 if platform["unit_position"] == "mm" else 1.0
        moment = 1e-3 if platform["unit_moment"] == "Nmm" else 1.0
        np.testing.assert_allclose(plate.forces, platform["force"].T, atol=1e-9)
        np.testing.assert_allclose(plate.moments, platform["moment"].T * moment, atol=1e-9)
        cop = np.isfinite(plate.cop[:, 0])
        np.testing.assert_allclose(
            plate.cop[cop], platform["center_of_pressure"].T[cop] * length, atol=1e-9
        )


# --------------------------------------------------------------------------- walking2 vs OpenSim


def _read_sto(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    start = lines.index("endheader") + 1
    columns = lines[start].split()
    rows = [[float(v) for v in line.split()] for line in lines[start + 1 :] if line.strip()]
    return columns, np.array(rows)


def test_walking2_markers_match_opensim_trc(shared_data: Path, walking2: C3DRecording) -> None:
    """std_walking2_markers.trc: header says 250 Hz, mm, 44 markers, OrigDataStartFrame 1; the
    rows are frames 0, 10, 20, … and the last, at time = frame / 250 s, in the C3D lab axes
    (no rotation: the values match as they are). Each value is compared within half a unit of
    its last printed decimal (the TRC prints 5 significant digits), plus one float32 ulp: the C3D
    stores float32 and three values sit on a rounding tie that OpenSim rounded the other way."""
    lines = (shared_data / "c3d" / "forceplates" / "std_walking2_markers.trc").read_text()
    lines = lines.splitlines()
    assert lines[2].split("\t")[:5] == ["250.000000", "250.000000", "126", "44", "mm"]
    names = [name for name in lines[3].split("\t")[2:] if name]
    assert tuple(names) == walking2.labels
    rows = [line.split("\t") for line in lines[5:] if line.strip()]
    frames = np.rint(np.array([float(row[1]) for row in rows]) * 250).astype(int)
    assert frames[-1] == walking2.n_frames - 1 and (np.diff(frames[:-1]) == 10).all()
    texts = np.array([row[2 : 2 + 3 * len(names)] for row in rows]).reshape(len(rows), -1, 3)
    expected = texts.astype(float)  # "NaN" parses as nan
    decimals = np.vectorize(lambda t: len(t.split(".")[1]) if "." in t else 0)(texts)
    ours = walking2.markers[frames] * 1000.0
    np.testing.assert_array_equal(np.isnan(ours), np.isnan(expected))
    valid = ~np.isnan(expected)
    error = np.abs(ours - expected)[valid]
    assert valid.sum() > 2500
    float32_ulp = np.abs(expected[valid]) * 2.0**-23
    assert (error <= 0.5 * 10.0 ** -decimals[valid] + float32_ulp).all()


def test_walking2_force_plates_match_opensim_sto(shared_data: Path, walking2: C3DRecording) -> None:
    """std_walking2_grfs.sto: per plate force f (N), point p = centre of the plate's surface
    (mm) and moment m about it (N·mm), every 100th analog sample (2000 Hz), printed with 8
    decimals: compared within 1e-8. std_cop_walking2_grfs.sto: p = CoP (mm), m = free moment
    (N·mm), printed from ~10 significant digits: compared with rtol 1e-9 where the plate is
    loaded (OpenSim also writes a CoP for the unloaded plate's noise; ours is NaN there)."""
    folder = shared_data / "c3d" / "forceplates"
    columns, at_centre = _read_sto(folder / "std_walking2_grfs.sto")
    _, at_cop = _read_sto(folder / "std_cop_walking2_grfs.sto")
    assert columns[1:10] == [f"{q}1_{i}" for q in "fpm" for i in (1, 2, 3)]
    samples = np.rint(at_centre[:, 0] * walking2.analog.rate_hz).astype(int)
    assert len(walking2.force_plates) == 2 and samples[-1] == walking2.analog.n_samples - 1
    loaded_total = 0
    for k, plate in enumerate(walking2.force_plates):
        force, point, moment = (
            at_centre[:, 1 + 9 * k + 3 * j : 4 + 9 * k + 3 * j] for j in range(3)
        )
        np.testing.assert_allclose(plate.forces[samples], force, rtol=0, atol=1e-8)
        np.testing.assert_allclose(np.tile(plate.centre * 1e3, (len(samples), 1)), point, atol=1e-8)
        np.testing.assert_allclose(plate.moments[samples] * 1e3, moment, rtol=0, atol=1e-8)
        cop, free = (at_cop[:, 4 + 9 * k + 3 * j : 7 + 9 * k + 3 * j] for j in range(2))
        loaded = np.abs(plate.forces[samples, 2]) >= COP_MIN_FORCE_N
        assert np.isnan(plate.cop[samples][~loaded]).all()
        np.testing.assert_allclose(plate.cop[samples][loaded] * 1e3, cop[loaded], rtol=1e-9)
        np.testing.assert_allclose(
            plate.free_moment[samples][loaded] * 1e3, free[loaded], rtol=1e-9, atol=1e-8
        )
        loaded_total += loaded.sum()
    assert loaded_total >= 20


def test_walking2_analog_matches_opensim_sto(shared_data: Path, walking2: C3DRecording) -> None:
    """std_walking2_analog.sto prints the raw channels (N, N·mm) at full float precision."""
    columns, expected = _read_sto(shared_data / "c3d" / "forceplates" / "std_walking2_analog.sto")
    samples = np.rint(expected[:, 0] * walking2.analog.rate_hz).astype(int)
    channels = [walking2.analog.labels.index(c) for c in columns[1:]]
    np.testing.assert_allclose(walking2.analog.data[samples][:, channels], expected[:, 1:], 1e-12)
    assert walking2.analog.units[:4] == ("N", "N", "N", "Nmm")


# --------------------------------------------------------------------------- events, time base


def test_events_share_the_frame_time_base(shared_data: Path) -> None:
    rec = read_c3d(shared_data / "c3d" / "forceplates" / "PiG_Motion-FlatFoot-Full.c3d")
    assert rec.first_frame == 148 and rec.times[0] == pytest.approx(1.47)
    times = [e.time_s for e in rec.events]
    assert len(times) == 12 and times == sorted(times)
    assert rec.times[0] <= times[0] and times[-1] <= rec.times[-1]
    assert times[0] == pytest.approx(1.53, abs=1e-6)
    assert {(e.context, e.label) for e in rec.events} == {
        (side, label) for side in ("Left", "Right") for label in ("Foot Strike", "Foot Off")
    }
    assert rec.analog_times[0] == rec.times[0]
    assert rec.analog_times[10] == pytest.approx(rec.times[1])


# --------------------------------------------------------------------------- labels, marker sets


def test_split_and_unique_labels() -> None:
    assert split_label(" Derrick:LASI ") == ("Derrick", "LASI")
    assert split_label("LASI") == ("", "LASI")
    labels, repeated = unique_labels(["X", "X", "Y", "X", "X"], ["", "", "", "", "b"])
    assert labels == ("X", "X_2", "Y", "X_3", "X") and repeated == ("X",)


def test_subject_prefixes_are_kept(shared_data: Path) -> None:
    rec = read_c3d(shared_data / "c3d" / "objects" / "Vicon.c3d")
    assert Counter(rec.prefixes) == {"Daphnee": 43, "boite": 8}


def test_detect_marker_set_is_a_pure_overlap_choice() -> None:
    sets = {"a": ["LASI", "RASI", "C7"], "b": ["LASI", "RASI", "C7", "T10", "CLAV"], "c": ["X"]}
    match = detect_marker_set(["lasi", "RASI", "C7", "Foo"], sets)
    assert match.name == "a"  # tie on 3 shared labels: fewer missing wins
    assert match.matched == ("lasi", "RASI", "C7") and match.unknown == ("Foo",)
    assert match.missing == ()
    assert detect_marker_set(["LASI", "T10"], sets).name == "b"
    assert detect_marker_set(["LASI", "T10"], sets).missing == ("RASI", "C7", "CLAV")
    none = detect_marker_set(["Q"], sets)
    assert none.name is None and none.unknown == ("Q",)


def test_marker_set_labels_are_the_model_marker_sets() -> None:
    assert marker_set_labels() == {name: s.labels for name, s in load_marker_sets().items()}


def test_hdm05_recording_is_detected_as_the_cmu_set(shared_data: Path) -> None:
    rec = read_c3d(shared_data / "c3d" / "wholebody" / "HDM_bd_05-01_01_120.c3d")
    match = detect_marker_set(rec.labels, marker_set_labels())
    assert match.name == "cmu" and len(match.matched) == 41 and match.missing == ()
    assert "*0" in match.unknown


# --------------------------------------------------------------------------- tables


def test_markers_table_of_a_recording(walking2: C3DRecording) -> None:
    owner: list[str | None] = ["s1"] * len(walking2.labels)
    rows = markers_table("m1", walking2, owner).to_pandas()
    assert len(rows) == walking2.n_frames * len(walking2.labels)
    assert rows["frame"].dtype == np.int32 and rows["frame"].iloc[-1] == walking2.n_frames - 1
    row = rows[(rows["frame"] == 600) & (rows["marker"] == "RTH2")]
    xyz = row[["x_m", "y_m", "z_m"]].to_numpy()[0]
    np.testing.assert_array_equal(xyz, walking2.markers[600, walking2.labels.index("RTH2")])
    assert rows["time_s"].iloc[-1] == walking2.times[-1]
    assert rows["x_m"].isna().sum() == np.isnan(walking2.markers[..., 0]).sum()


def test_analog_table_carries_units(walking2: C3DRecording) -> None:
    rows = analog_table("m1", walking2).to_pandas()
    assert list(dict.fromkeys(rows["channel"])) == list(walking2.analog.labels)
    assert set(rows.loc[rows["channel"] == "Mx1", "unit"]) == {"Nmm"}
    fz2 = rows[rows["channel"] == "Fz2"]
    assert len(fz2) == 9992 and fz2["time_s"].iloc[1] == 1 / 2000
    np.testing.assert_array_equal(fz2["value"].to_numpy(), walking2.analog.data[:, 8])


def test_recording_arrays_are_read_only(walking2: C3DRecording) -> None:
    with pytest.raises(ValueError):
        walking2.markers[0, 0, 0] = 1.0
    with pytest.raises(ValueError):
        walking2.force_plates[0].cop[0, 0] = 1.0


# --------------------------------------------------------------------------- inspect command


def test_inspect_json(shared_data: Path, walking2: C3DRecording, capsys) -> None:
    path = shared_data / "c3d" / "forceplates" / "walking2.c3d"
    assert main(["inspect", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 1249 and summary["rate_hz"] == 250.0
    assert summary["duration_s"] == pytest.approx(4.996) and summary["point_units"] == "mm"
    valid = np.isfinite(walking2.markers[..., 0]).sum(axis=0)
    assert [m["valid_frames"] for m in summary["markers"]] == valid.tolist()
    assert summary["analog"]["rate_hz"] == 2000.0
    assert summary["analog"]["channels"][3] == {"label": "Mx1", "unit": "Nmm"}
    plates = summary["force_plates"]
    assert [p["channels"][2] for p in plates] == ["Fz1", "Fz2"]
    assert plates[0]["max_normal_force_n"] == pytest.approx(950.954, abs=1e-3)
    assert summary["marker_set"]["name"] == "kit" and summary["warnings"] == []


def test_inspect_text(shared_data: Path, capsys) -> None:
    path = shared_data / "c3d" / "forceplates" / "PiG_Motion-FlatFoot-Full.c3d"
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    assert "force plates  2" in out and "events        12" in out
    assert "Right Foot Off" in out and "model outputs 80" in out


@pytest.mark.parametrize("name", ["Empty.c3d", "bad_parameter_section.c3d", "absent.c3d"])
def test_inspect_bad_file_exits_2_naming_it(robustness: Path, name: str, capsys) -> None:
    assert main(["inspect", str(robustness / name), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("motiondb: error: ") and name in captured.err
