"""Shared by the Snakemake scripts: logging to the rule's log."""

from __future__ import annotations

import logging
import sys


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
