"""Snakemake script of rule compute_tracking."""

from fingernail.evaluation.tracking import TrackingParams
from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.ingest import compute_tracking

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compute_tracking(sm.input.log, sm.output.tracking, TrackingParams(**sm.params.tracking))
