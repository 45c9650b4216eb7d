"""Shared by the Snakemake scripts: logging to the rule's log, and running one motion's stage."""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from typing import TypeVar

from motiondb.layout import DERIVED_PREFIX, RAW_PREFIX
from motiondb.stage import StageStatus, guarded

T = TypeVar("T")


def configure_logging(snakemake) -> logging.Logger:
    """Send log records and uncaught exceptions of this script to ``snakemake.log[0]``."""
    handlers: list[logging.Handler] = [logging.StreamHandler()]
    if snakemake.log:
        handlers.append(logging.FileHandler(snakemake.log[0], mode="w"))
    logging.basicConfig(level=logging.INFO, handlers=handlers, force=True,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    logger = logging.getLogger(snakemake.rule)

    def hook(kind, value, traceback):
        logger.error("uncaught exception", exc_info=(kind, value, traceback))

    sys.excepthook = hook
    return logger


def motion_stage(snakemake, stage: str, work: Callable[[], T], log: logging.Logger,
                 raw_root: str | None = None) -> tuple[T | None, StageStatus]:
    """Run ``work`` as ``stage`` of the job's motion (``wildcards.motion``) with the rule's
    ``params.timeout_s``; failures come back as the status (see :func:`motiondb.stage.guarded`),
    with paths below the raw dataset (``raw_root``, default ``params.raw``) and the results
    folder written as ``raw/`` and ``derived/``."""
    return guarded(snakemake.wildcards.motion, stage, work, log,
                   timeout_s=snakemake.params.timeout_s,
                   roots=public_roots(snakemake, raw_root))


def public_roots(snakemake, raw_root: str | None = None) -> tuple[tuple[str, str], ...]:
    """The local folders that public messages name as ``raw/`` and ``derived/``: the raw
    dataset (``raw_root``, default the rule's ``params.raw``; none when unknown) and the
    results folder."""
    raw = raw_root or getattr(snakemake.params, "raw", None)
    return (*(((raw, RAW_PREFIX),) if raw else ()), (snakemake.config["results"], DERIVED_PREFIX))
