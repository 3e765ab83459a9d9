"""Snakemake script of rule compute_sensitivity."""

from fingernail.workflow.sensitivity import compute_sensitivity
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compute_sensitivity(sm.wildcards.effect, float(sm.wildcards.magnitude), sm.params.datasets, sm.params.seed,
                        sm.params.simulation, sm.output.points, n_splits=sm.params.n_splits)
