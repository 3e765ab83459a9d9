"""Snakemake script of rule decode_images: every image of the data set, decoded once."""

from fingernail.workflow.ingest import decode_images
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    decode_images(sm.input.session, sm.input.forces, sm.output.decoded)
