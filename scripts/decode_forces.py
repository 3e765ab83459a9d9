"""Snakemake script of rule decode_forces: pixel (1,1) of every image -> forces.parquet."""

from fingernail.workflow.ingest import decode_forces
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0], threads=sm.threads):
    decode_forces(sm.input.session, sm.input.log, sm.output.forces, workers=sm.threads)
