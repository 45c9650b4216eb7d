"""Subcommands of the `motiondb` command line.

Each module here exposes ``register(subparsers)``, which adds its parser and sets ``run``
(a function taking the parsed arguments and returning an exit code).
"""

from __future__ import annotations

from types import ModuleType

from motiondb.commands import (
    fit,
    inspection,
    model,
    object,
    query,
    release,
    sample,
    validate,
    verify,
)

COMMANDS: tuple[ModuleType, ...] = (
    fit, inspection, model, object, query, release, sample, validate, verify
)
