"""OpenSim's walking recording (walking2.c3d, ``../shared/data/c3d/forceplates/``) as a raw
dataset with its own marker set: shared by tests/test_dataset_markersets.py, tests/test_dynamics.py
and the inverse dynamics benchmark (bench/dynamics.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml

from motiondb.errors import DatasetError
from motiondb.raw.ingest import MotionIngest, ingest_motion
from motiondb.raw.loader import load_object, load_subject
from motiondb.raw.markersets import dataset_documents, labels
from motiondb.sample.writer import write_scale_sample

# OpenSim's gait markers (walking2.c3d): anatomical ones at the model's landmarks (shifted
# where the KIT set has only the lateral one), clusters near the KIT thigh and shank markers,
# joint centres at the segments' origins; fractions of body height in the segment frames.
_LANDMARKS = {label: {"landmark": label} for label in (
    "RFHD", "LFHD", "RBHD", "LBHD", "C7", "T10", "CLAV", "STRN", "RASI", "LASI", "RPSI",
    "LPSI", "RMT1", "LMT1")}
OPENSIM_GAIT = {
    "description": "OpenSim gait markers (walking2.c3d)",
    "markers": {
        **_LANDMARKS,
        **{f"{s}CAL": {"landmark": f"{s}HEE"} for s in "RL"},
        **{f"{s}LFC": {"landmark": f"{s}KNE"} for s in "RL"},
        **{f"{s}LMAL": {"landmark": f"{s}ANK"} for s in "RL"},
        "RMFC": {"landmark": "RKNE", "shift": [-0.055, 0, 0]},
        "LMFC": {"landmark": "LKNE", "shift": [0.055, 0, 0]},
        "RMMAL": {"landmark": "RANK", "shift": [-0.04, 0, 0]},
        "LMMAL": {"landmark": "LANK", "shift": [0.04, 0, 0]},
        "RMT2": {"landmark": "RMT1", "shift": [0.014, 0.005, 0]},
        "LMT2": {"landmark": "LMT1", "shift": [-0.014, 0.005, 0]},
        **{f"{s}TH{i}": {"landmark": f"{s}THI", "shift": shift}
           for s in "RL" for i, shift in ((1, [0, 0, 0.02]), (2, [0, 0.03, -0.01]),
                                          (3, [0, -0.03, -0.01]))},
        **{f"{s}TB{i}": {"landmark": f"{s}TIP", "shift": shift}
           for s in "RL" for i, shift in ((1, [0, 0, 0.02]), (2, [0, 0.02, -0.01]),
                                          (3, [0, -0.02, -0.01]))},
        **{f"{s}HJC": {"segment": f"{side}_thigh", "offset": [0, 0, 0]}
           for s, side in (("R", "r"), ("L", "l"))},
        **{f"{s}KJC": {"segment": f"{side}_shank", "offset": [0, 0, 0]}
           for s, side in (("R", "r"), ("L", "l"))},
        **{f"{s}AJC": {"segment": f"{side}_hindfoot", "offset": [0, 0, 0]}
           for s, side in (("R", "r"), ("L", "l"))},
    },
}


def dataset(root: Path, c3d: Path, marker_set: dict, name: str = "opensim_gait") -> Path:
    """One motion: ``c3d`` worn with the dataset's marker set ``name``."""
    write_scale_sample(root, 1, seconds=0.3)
    motion = root / "motions" / "walk_00000"
    for old in motion.glob("*"):
        if old.name != "motion.yaml":
            old.unlink()
    shutil.copyfile(c3d, motion / "walking2.c3d")
    spec = yaml.safe_load((motion / "motion.yaml").read_text())
    spec["files"] = [{"path": "walking2.c3d", "kind": "c3d", "visibility": "public"}]
    spec["subjects"][0]["marker_set"] = name
    (motion / "motion.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    subject = root / "subjects" / f"{spec['subjects'][0]['id']}.yaml"
    doc = yaml.safe_load(subject.read_text())
    doc.update(height=1.80, mass=72.6, anthropometrics={})  # OpenSim's subject01
    subject.write_text(yaml.safe_dump(doc))
    (root / "markersets").mkdir()
    (root / "markersets" / f"{name}.yaml").write_text(yaml.safe_dump(marker_set))
    return root


def ingest(root: Path) -> MotionIngest:
    """The one motion of a :func:`dataset` ingested."""
    found = dataset_documents(root)
    documents = {n: d for n, d in found.items() if not isinstance(d, DatasetError)}
    return ingest_motion(root, "walk_00000",
                         marker_sets=labels(found), documents=documents,
                         object_model=lambda o: load_object(root, o),
                         subject=lambda s: load_subject(root, s))
