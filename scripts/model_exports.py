"""Snakemake entry point: model report, URDF, OpenSim and MMM exports of the scaled MMM model."""

import json

from _helpers import configure_logging

from motiondb.body.model import load_marker_sets, load_model, scale
from motiondb.commands.model import model_report
from motiondb.files import write_atomic
from motiondb.formats.osim import to_osim
from motiondb.formats.simox import to_simox
from motiondb.formats.urdf import to_urdf

log = configure_logging(snakemake)  # noqa: F821
options = snakemake.params.options  # noqa: F821  (motiondb.options.ModelExport)
body = scale(load_model(snakemake.input.model), options.height_m, options.mass_kg)  # noqa: F821
markers = load_marker_sets()[options.marker_set]
out = snakemake.output  # noqa: F821
write_atomic(out.report, json.dumps(model_report(body), indent=2) + "\n")
write_atomic(out.urdf, to_urdf(body, markers))
write_atomic(out.osim, to_osim(body, markers))
write_atomic(out.mmm, to_simox(body, markers))
log.info("model %s: %d DoF, %d markers, height %.2f m", body.name, body.dof,
         len(markers.markers), body.height)
