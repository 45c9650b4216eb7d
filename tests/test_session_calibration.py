"""Subject calibration per capture session (motiondb.recon.session, rules/calibrate.smk): fitted
once on some motions of a session, every motion of the session reconstructed on it, errors
reported on frames the calibration did not see; the generator's perturbed subject gives the
truth, real KIT markers the held-out check."""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
import tarfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from conftest import project_files

from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.formats.mmm import read_mmm
from motiondb.jobs.calibrate import SUFFIXES, read_calibration_record
from motiondb.layout import Layout
from motiondb.manifest import read_manifest
from motiondb.privacy import PrivacyError, load_gate
from motiondb.recon.ik import IKOptions
from motiondb.recon.reconstruct import fit_subject, marker_matrix
from motiondb.recon.session import (
    SessionMember,
    calibrate_session,
    calibration_document,
    choose_sources,
    document_text,
    read_calibration,
    session_groups,
)
from motiondb.release.archive import build_release, bytes_member, check_private, plan_release
from motiondb.resources import PROJECT_ROOT
from motiondb.sample.writer import SAMPLE_DATE, STATIC_SESSION, write_calibration_sample

SNAKEMAKE = str(Path(sys.executable).parent / "snakemake")


def test_sources_are_spread_over_the_session_and_kept() -> None:
    members = [f"m{i}" for i in range(7)]
    assert choose_sources(members, None, 3, False) == ("m0", "m3", "m6")
    assert choose_sources(members[:2], None, 3, False) == ("m0", "m1")
    # a motion added to the session: the sources stay, unless the session is refitted
    grown = [*members, "m7"]
    assert choose_sources(grown, ("m0", "m3", "m6"), 3, False) == ("m0", "m3", "m6")
    assert choose_sources(grown, ("m0", "m3", "m6"), 3, True) == ("m0", "m4", "m7")
    # a source removed from the session: picked again
    assert choose_sources(["m1", "m2", "m3"], ("m0", "m3"), 2, False) == ("m1", "m3")


def test_motions_group_by_subject_and_session() -> None:
    def member(motion_id: str) -> SessionMember:
        return SessionMember(motion_id, 1.7, 70.0, "kit")

    groups = session_groups([("s1", "a", member("m2")), ("s1", "a", member("m1")),
                             ("s2", "a", member("m1")), ("s1", "b", member("m3"))])
    assert list(groups) == [("s1", "a"), ("s1", "b"), ("s2", "a")]
    assert [m.motion_id for m in groups["s1", "a"]] == ["m1", "m2"]


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The generator's calibration sample (one subject whose body and marker placement differ
    from the height-scaled model; a session of four motions, two of them the sources, and a
    session of two motions with a static trial) through the workflow with calibration on."""
    raw = tmp_path_factory.mktemp("raw")
    write_calibration_sample(raw, static_trial=True)
    results = tmp_path_factory.mktemp("results")
    with project_files():
        run = subprocess.run(_command(raw, results), cwd=PROJECT_ROOT, capture_output=True,
                             text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    return raw, results


def _command(raw: Path, results: Path) -> list[str]:
    return [SNAKEMAKE, "--nolock", "--cores", "2", "--config", f"raw={raw}",
            f"results={results}", 'ik={"calibrate": true}', "calibration={motions: 2}",
            "jobs={batches: 2}"]


def _truth(raw: Path) -> dict:
    return json.loads((raw / "ground_truth" / "calibration.json").read_text())


def test_the_perturbed_subject_is_recovered(calibrated: tuple[Path, Path]) -> None:
    raw, results = calibrated
    truth = _truth(raw)
    values = [r for r in pq.read_table(Layout(results).table("calibration_values")).to_pylist()
              if r["session"] == SAMPLE_DATE]
    scales = {r["name"]: r["value"] for r in values if r["quantity"] == "segment_scale"}
    for group, factor in scales.items():
        assert factor == pytest.approx(truth["scale_factors"].get(group, 1.0), rel=0.02), group
    offsets: dict[str, list[float]] = {}
    for r in sorted(values, key=lambda r: r["quantity"]):
        if r["quantity"].startswith("marker_offset_"):
            offsets.setdefault(r["name"], []).append(r["value"])
    assert len(offsets) == 53
    errors = {m: np.linalg.norm(np.subtract(v, truth["offset_changes_m"].get(m, (0, 0, 0))))
              for m, v in offsets.items()}
    print("recovered scales", {g: round(f, 4) for g, f in scales.items()},
          "largest offset errors (mm)",
          sorted(((m, round(e * 1e3, 1)) for m, e in errors.items()), key=lambda x: -x[1])[:4])
    assert max(errors.values()) < 0.005


def test_held_out_motions_fit_far_better_on_the_session_calibration(
        calibrated: tuple[Path, Path]) -> None:
    """Out of sample: the motions the calibration never saw, against the height-scaled model
    fitted to the same markers."""
    _, results = calibrated
    layout = Layout(results)
    summary = pq.read_table(layout.table("fit_summary")).to_pylist()
    roles = {r["motion_id"]: r["calibration"] for r in summary}
    assert sorted(roles.values()) == ["held_out"] * 4 + ["source"] * 2
    calibrations = {r["session"]: r
                    for r in pq.read_table(layout.table("calibrations")).to_pylist()}
    pooled, static = calibrations[SAMPLE_DATE], calibrations[STATIC_SESSION]
    assert pooled["status"] == "ok" and pooled["motions"] == 4 and pooled["source"] == "motions"
    assert set(pooled["source_motions"].split(",")) == {
        m for m, role in roles.items() if role == "source"}
    # the second session is calibrated on its static trial: every frame of its motions held out
    assert static["source"] == "static" and static["source_motions"] == "calib_reach_05"
    assert roles["calib_walk_04"] == roles["calib_reach_05"] == "held_out"
    kit = load_marker_sets()["kit"]
    for row in summary:
        frames = pq.read_table(layout.motion_table(row["motion_id"], "fit_frames")).to_pylist()
        in_sample = [f["frame"] for f in frames if f["calibration_frame"]]
        assert (row["held_out_frames"] == row["frames_fitted"] - len(in_sample))
        if row["calibration"] == "held_out":
            assert not in_sample
            manifest = read_manifest(layout.manifest(row["motion_id"]))
            markers = marker_matrix(pq.read_table(layout.motion_table(row["motion_id"],
                                                                      "markers")),
                                    "s02", kit.labels, manifest.n_frames)
            plain = fit_subject("s02", 1.78, 76.0, kit, markers, manifest.rate_hz, IKOptions())
            before = float(np.mean(plain.fit.mean_error_m))
            print(f"{row['motion_id']}: held-out mean marker error {before * 1e3:.2f} mm "
                  f"(height-scaled) -> {row['held_out_mean_error_m'] * 1e3:.2f} mm")
            assert row["held_out_mean_error_m"] < 0.6 * before
        else:
            assert 0 < len(in_sample) <= 20


def test_a_new_motion_of_the_session_does_not_recalibrate(calibrated: tuple[Path, Path],
                                                          tmp_path: Path) -> None:
    raw, results = calibrated
    copy_raw, copy_results = tmp_path / "raw", tmp_path / "results"
    shutil.copytree(raw, copy_raw)
    shutil.copytree(results, copy_results, symlinks=True)
    before = read_calibration_record(Layout(copy_results).calibration_record)
    walk = copy_raw / "motions" / "calib_walk_00"
    shutil.copytree(walk, copy_raw / "motions" / "calib_walk_09")
    (copy_raw / "motions" / "calib_walk_09" / "calib_walk_00.c3d").rename(
        copy_raw / "motions" / "calib_walk_09" / "calib_walk_09.c3d")
    spec = (copy_raw / "motions" / "calib_walk_09" / "motion.yaml")
    spec.write_text(spec.read_text().replace("calib_walk_00.c3d", "calib_walk_09.c3d"))
    with project_files():
        run = subprocess.run(_command(copy_raw, copy_results), cwd=PROJECT_ROOT,
                             capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    after = read_calibration_record(Layout(copy_results).calibration_record)
    key = ("s02", SAMPLE_DATE)
    assert after[key].fingerprint == before[key].fingerprint
    assert after[key].outputs == before[key].outputs and len(after[key].motions) == 5
    assert "calibrated subject s02, session " + SAMPLE_DATE not in (
        Layout(copy_results).log("calibrate.log").read_text())
    summary = {r["motion_id"]: r for r in pq.read_table(
        Layout(copy_results).table("fit_summary")).to_pylist()}
    assert summary["calib_walk_09"]["calibration"] == "held_out"


def test_calibration_documents_round_trip(tmp_path: Path) -> None:
    """A document read back gives the model the calibration fitted (URDF-free check)."""
    kit = load_marker_sets()["kit"]
    body = scale(load_model(), 1.7, 70.0)
    from motiondb.body import kinematics

    kin = kinematics.build(body, kit)
    rng = np.random.default_rng(4)
    q = np.tile(kin.neutral(), (30, 1))
    q[:, 6:] += rng.normal(0.0, 0.2, (30, kin.nq - 6))
    observed = np.stack([kinematics.marker_positions(kin, x) for x in q])
    cal, refs = calibrate_session(body, kit, [observed[:15], observed[15:]], 10.0, 10)
    assert all(0 <= f < 15 for _, f in refs) and {s for s, _ in refs} <= {0, 1}
    doc = calibration_document("s9", "day-1", SessionMember("a", 1.7, 70.0, "kit"), cal,
                               ("a", "b"), refs, 2)
    read = read_calibration(document_text(doc))
    assert read.frames_of("a") | read.frames_of("b") and read.scale_factors == cal.scale_factors
    assert read.offset_changes_m == {k: tuple(v) for k, v in cal.offset_changes_m.items()}


def test_real_kit_markers_held_out_in_time(shared_data: Path) -> None:
    """A real KIT recording split in time: the session is calibrated on its first half and the
    second half (never seen) is fitted on it, against the height-scaled model."""
    kit = load_marker_sets()["kit"]
    for name in ("Cut_files_motions_3021_Cut1_c_0_05cm_03.xml",
                 "Pour_files_motions_2967_Pour1_cs_ms_0_20l_04.xml"):
        motion = next(m for m in read_mmm(shared_data / "mmm" / "kit-bimanual" / name)
                      if m.name.startswith("true_") and m.height_m is not None)
        observed = np.full((len(motion.markers_m), len(kit.labels), 3), np.nan)
        for k, label in enumerate(kit.labels):  # a marker the recording lacks stays missing
            if label in motion.marker_names:
                observed[:, k] = motion.markers_m[:, motion.marker_names.index(label)]
        half = len(observed) // 2
        body = scale(load_model(), motion.height_m, motion.mass_kg)
        cal, _ = calibrate_session(body, kit, [observed[:half]], 10.0, 20)
        doc = calibration_document("kit", "s", SessionMember("first", motion.height_m,
                                                             motion.mass_kg, "kit"),
                                   cal, ("first",), [(0, f) for f in cal.frames], 2)
        session = read_calibration(document_text(doc))
        rest = observed[half:]
        plain = fit_subject("kit", motion.height_m, motion.mass_kg, kit, rest, 10.0, IKOptions())
        fitted = fit_subject("kit", motion.height_m, motion.mass_kg, kit, rest, 10.0,
                             IKOptions(), session, "second")
        assert not fitted.calibration_frames
        before = float(np.mean(plain.fit.mean_error_m))
        after = float(np.mean(fitted.fit.mean_error_m))
        print(f"KIT {name[:30]}: second half ({len(rest)} frames) {before * 1e3:.1f} mm "
              f"(height-scaled) -> {after * 1e3:.1f} mm on the first half's calibration")
        assert after < 0.6 * before


def test_the_subject_page_links_its_calibrated_models(calibrated: tuple[Path, Path]) -> None:
    _, results = calibrated
    page = (results / "site" / "subject" / "s02.html").read_text(encoding="utf-8")
    section = page[page.index("<h2>Calibrations</h2>"):page.index("<h2>Motions")]
    assert SAMPLE_DATE in section and STATIC_SESSION in section
    assert "static trial of calib_reach_05" in section
    links = re.findall(r'href="\.\./(files/derived/calibrations/[^"]+)"', section)
    assert len(links) == 6  # URDF, OpenSim and MMM model of each session
    for link in links:
        copy = results / "site" / link
        original = results / link.removeprefix("files/derived/")
        assert copy.read_bytes() == original.read_bytes()


def test_an_unreadable_manifest_leaves_only_its_motion_out(tmp_path: Path) -> None:
    import logging

    from motiondb.jobs.batches import MotionRun
    from motiondb.jobs.calibrate import CalibrateJob
    from motiondb.manifest import Manifest, SubjectEntry, write_manifest
    from motiondb.recon.session import SessionOptions

    layout = Layout(tmp_path)
    write_manifest(layout.manifest("good"), Manifest(
        "good", "ok", date="2026-01-01", session="s1",
        subjects=(SubjectEntry("s02", 1.78, 76.0, "kit"),)))
    layout.manifest("bad").parent.mkdir(parents=True)
    layout.manifest("bad").write_text("{not json")
    runs = {m: MotionRun(m, "ok", "f", {"manifest.json": m}) for m in ("bad", "good")}
    job = CalibrateJob(layout, True, SessionOptions(3, 20, False), IKOptions(), "x", runs, None,
                       logging.getLogger("test"))
    groups = job.members()
    assert [m.motion_id for m in groups["s02", "s1"]] == ["good"]


def test_the_release_ships_every_calibration(calibrated: tuple[Path, Path],
                                             tmp_path: Path) -> None:
    """The metadata archive holds each session's calibration document and calibrated models
    byte for byte, listed in its manifest with the checksums the calibrate job recorded, at the
    calibrations table's paths; the privacy gate reads them."""
    raw, results = calibrated
    layout = Layout(results)
    out = tmp_path / "release"
    index = build_release(results, raw, out, part_max_mb=2000, date="2026-12-01")
    (metadata,) = [a for a in index["archives"] if a["kind"] == "metadata"]
    record = read_calibration_record(layout.calibration_record)
    assert set(record) == {("s02", SAMPLE_DATE), ("s02", STATIC_SESSION)}
    with tarfile.open(out / metadata["file"]) as tar:
        root = index["root"]
        listing = json.loads(tar.extractfile(f"{root}/manifests/metadata.json").read())
        listed = {f["path"]: f for f in listing["files"]}
        shipped = {}
        for (subject_id, session), run in record.items():
            for suffix in SUFFIXES:
                path = f"calibrations/{subject_id}/{session}{suffix}"
                data = tar.extractfile(f"{root}/{path}").read()
                assert data == layout.calibration(subject_id, session, suffix).read_bytes()
                digest = hashlib.sha256(data).hexdigest()
                assert listed[path] == {"path": path, "bytes": len(data), "sha256": digest}
                assert run.outputs[suffix] == digest
                shipped[path] = data
    assert {p for p in listed if p.startswith("calibrations/")} == set(shipped)
    for row in pq.read_table(layout.table("calibrations")).to_pylist():
        for kind in ("model_urdf", "model_osim", "model_mmm"):
            assert row[kind].removeprefix("derived/") in shipped
    gate = load_gate(raw / "subjects")  # no subject's private value (build_release checked)
    assert all(gate.check_bytes(path, data) == [] for path, data in shipped.items())
    release = plan_release(results, raw, part_max_mb=2000, date="2026-12-01")
    archive = release.archives[0]
    for suffix in (".json", ".urdf"):  # a private value planted in a calibration file is found
        path = f"calibrations/s02/{SAMPLE_DATE}{suffix}"
        members = tuple(bytes_member(path, shipped[path] + b"BOB EXAMPLE") if m.path == path
                        else m for m in archive.members)
        leaky = replace(release, archives=(replace(archive, members=members),))
        with pytest.raises(PrivacyError, match=re.escape(f"{path}: contains subject s02's "
                                                         "private.name")):
            check_private(leaky, gate)
