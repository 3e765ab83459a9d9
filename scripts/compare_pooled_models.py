"""Snakemake script of rule compare_pooled_models: leave one subject out over one finger's and LED's data sets."""

from fingernail.workflow.calibration import compare_pooled_models
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    compare_pooled_models(list(sm.input.textures), sm.params.sessions, sm.output.table, sm.params.seed,
                          f"{sm.wildcards.finger}_{sm.wildcards.led}", settings=sm.params.settings)
