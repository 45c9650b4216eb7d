"""The workflow's configuration as typed options: one place turns the validated configuration
(``config/config.yaml``, schema ``config/schemas/config.yaml``) into the options each stage
takes, and the defaults live in ``config/config.yaml`` alone (:func:`defaults`).

Scripts pass these options through unchanged; library users and the command line start from
:func:`defaults`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from motiondb.analysis.dynamics import DynamicsOptions
from motiondb.media.anonymise import Settings
from motiondb.media.publish import WebSettings
from motiondb.recon.ik import IKOptions
from motiondb.recon.session import SessionOptions
from motiondb.resources import default_config


@dataclass(frozen=True)
class ModelExport:
    """The reference subject the model exports are scaled to, and the marker set they carry."""

    height_m: float
    mass_kg: float
    marker_set: str


@dataclass(frozen=True)
class Reconstruction:
    """Inverse kinematics, subject calibration and object pose gap filling (``ik``)."""

    ik: IKOptions
    calibrate: bool
    object_max_gap_s: float


@dataclass(frozen=True)
class Video:
    """Face anonymisation and web transcodes (``video``); ``face_model`` empty: the detector
    the pinned package ships."""

    anonymise: Settings
    web: WebSettings
    face_model: str


@dataclass(frozen=True)
class Release:
    """Release archives (``release``); ``date`` None: SOURCE_DATE_EPOCH's day, else today."""

    part_max_mb: float
    date: str | None


@dataclass(frozen=True)
class Options:
    """Every stage's options."""

    model: ModelExport
    reconstruction: Reconstruction
    calibration: SessionOptions
    dynamics: DynamicsOptions
    video: Video
    stage_timeout_s: float
    batches: int
    release: Release


def from_config(config: Mapping[str, Any]) -> Options:
    """The options of a validated workflow configuration."""
    ik, video, release = config["ik"], config["video"], config["release"]
    return Options(
        model=ModelExport(**config["model"]),
        reconstruction=Reconstruction(
            IKOptions(solver=ik["solver"], joint_set=ik["joint_set"],
                      weights=dict(ik["marker_weights"])),
            calibrate=ik["calibrate"], object_max_gap_s=ik["object_max_gap_s"]),
        calibration=SessionOptions(**config["calibration"]),
        dynamics=DynamicsOptions(window_s=config["analysis"]["dynamics_window_s"]),
        video=Video(
            Settings(detect_short_sides_px=tuple(video["detect_short_sides_px"]),
                     detect_every=video["detect_every"], follow_frames=video["follow_frames"]),
            WebSettings(max_size_px=video["max_size_px"], thumbnails=video["thumbnails"]),
            face_model=video["face_model"]),
        stage_timeout_s=config["limits"]["stage_timeout_s"],
        batches=config["jobs"]["batches"],
        release=Release(release["part_max_mb"], release["date"] or None),
    )


def defaults() -> Options:
    """The options of the default configuration."""
    return from_config(default_config())
