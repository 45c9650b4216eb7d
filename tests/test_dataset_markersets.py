"""A raw dataset's own marker set (markersets/<id>.yaml, issue 14 item 4): OpenSim's gait
markers on walking2.c3d reconstructed, with offsets the subject calibration fits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from motiondb.body.markersets import resolve
from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.commands import validate
from motiondb.errors import DatasetError
from motiondb.raw.loader import load_motion
from motiondb.raw.markersets import dataset_documents, known_ids
from motiondb.recon.ik import IKOptions
from motiondb.recon.reconstruct import marker_matrix, reconstruct_motion
from motiondb.recon.session import (
    SessionMember,
    calibrate_session,
    calibration_document,
    document_text,
    read_calibration,
)
from motiondb.sample.writer import write_scale_sample
from tests.opensim_gait import OPENSIM_GAIT, dataset, ingest


@pytest.fixture(scope="module")
def walking(shared_data: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dataset(tmp_path_factory.mktemp("walking"),
                   shared_data / "c3d" / "forceplates" / "walking2.c3d", OPENSIM_GAIT)


def test_the_dataset_marker_set_is_placed_on_the_model(walking: Path) -> None:
    (gait,) = resolve(["opensim_gait"], dataset_documents(walking)).values()
    kit = {m.name: m for m in load_marker_sets()["kit"].markers}
    placed = {m.name: m for m in gait.markers}
    assert len(placed) == 44 and set(known_ids(walking)) >= {"kit", "cmu", "opensim_gait"}
    assert placed["RLFC"] == kit["RKNE"].__class__("RLFC", "r_thigh", kit["RKNE"].offset)
    assert placed["RMFC"].offset == pytest.approx(np.add(kit["RKNE"].offset, [-0.055, 0, 0]))
    assert (placed["LHJC"].segment, placed["LHJC"].offset) == ("l_thigh", (0.0, 0.0, 0.0))


def test_opensim_gait_markers_are_reconstructed(walking: Path) -> None:
    ingested = ingest(walking)
    manifest = ingested.manifest
    assert manifest.ok, manifest.error
    (subject,) = manifest.subjects
    assert subject.n_markers == 44 and subject.detected_marker_set == "opensim_gait"
    assert subject.marker_set_file == "raw/markersets/opensim_gait.yaml"
    assert not [w for w in manifest.warnings if "not in opensim_gait" in w or "missing" in w]
    markers = ingested.tables["markers"]
    seen = markers.to_pandas().dropna(subset=["x_m"]).groupby("frame").size()
    fittable = int((seen >= 22).sum())  # the walker enters and leaves the capture volume
    documents = {subject.marker_set: (subject.marker_set_file, subject.marker_set_document)}
    marker_model = resolve([subject.marker_set], documents)[subject.marker_set]
    observed = marker_matrix(markers, subject.id, marker_model.labels, manifest.n_frames)
    half = manifest.n_frames // 2
    body = scale(load_model(), subject.height_m, subject.mass_kg)
    cal, refs = calibrate_session(body, marker_model, [observed[:half]], manifest.rate_hz, 20)
    member = SessionMember("first_half", subject.height_m, subject.mass_kg, subject.marker_set)
    session = read_calibration(document_text(calibration_document(
        subject.id, "s", member, cal, ("first_half",), refs, 1)))
    errors = {}
    for label, calibrations in (("scaled", None), ("calibrated", {subject.id: session})):
        produced, _, fits = reconstruct_motion(manifest, markers, IKOptions(), calibrations)
        (fit,) = fits
        assert fit.fit.fitted.sum() >= 0.95 * fittable > 500
        errors[label] = float(np.nanmean(fit.fit.mean_error_m[half:]))  # never calibrated on
        assert produced["joint_angles"].num_rows > 0
    print(f"OpenSim walking, second half: {errors['scaled'] * 1e3:.1f} mm (height-scaled) -> "
          f"{errors['calibrated'] * 1e3:.1f} mm on the first half's calibration")
    # rough cluster placements: 54 mm before calibration
    assert errors["scaled"] < 0.07
    assert errors["calibrated"] < 0.5 * errors["scaled"]


def test_marker_set_problems_fail_only_the_motions_naming_it(tmp_path: Path) -> None:
    broken = {"markers": {"RASI": {"landmark": "RASIS"}, "X": {"segment": "r_thig",
                                                             "offset": [0, 0, 0]},
                          "Y": {"landmark": "C7"}}}
    root = tmp_path / "raw"
    write_scale_sample(tmp_path / "src", 1, seconds=0.3)
    source = tmp_path / "src" / "motions" / "walk_00000" / "walk_00000.c3d"
    dataset(root, source, broken, name="lab_set")
    ingested = ingest(root)  # the labels are fine; the places fail reconstruction
    assert ingested.manifest.ok, ingested.manifest.error
    with pytest.raises(DatasetError) as failure:
        reconstruct_motion(ingested.manifest, ingested.tables["markers"], IKOptions())
    error = str(failure.value)
    assert "raw/markersets/lab_set.yaml: markers.RASI.landmark: expected a landmark of the " \
           "model" in error and "did you mean 'RASI'" in error
    assert "markers.X.segment: expected a segment of the MMM model, found 'r_thig'; did you " \
           "mean 'r_thigh'" in error
    report = validate.check(root)
    assert report.status == "problems"
    assert any(p.field == "markers.X.segment" for p in report.problems)
    spec = yaml.safe_load((root / "motions" / "walk_00000" / "motion.yaml").read_text())
    spec["subjects"][0]["marker_set"] = "lab_sett"
    (root / "motions" / "walk_00000" / "motion.yaml").write_text(yaml.safe_dump(spec))
    with pytest.raises(DatasetError, match="did you mean 'lab_set'"):
        load_motion(root, "walk_00000", marker_sets=known_ids(root))
    (root / "markersets" / "kit.yaml").write_text(yaml.safe_dump(OPENSIM_GAIT))
    assert "one of MotionDB's marker sets" in str(dataset_documents(root)["kit"])
    (root / "markersets" / "bad.yaml").write_text("markers: {A: {landmark: C7, offset: 3}}\n")
    assert "markers.A" in str(dataset_documents(root)["bad"])
