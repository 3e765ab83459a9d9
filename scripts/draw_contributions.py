"""Snakemake script of rule draw_contributions: per-pixel contribution maps in the mean shape."""

from fingernail.workflow.evaluate import draw_contributions
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    models = {k[len("model_"):]: v for k, v in sm.input.items() if k.startswith("model_")}
    draw_contributions(models, sm.input.aam, sm.output.figure, sm.params.session, sm.wildcards.registration)
