"""Snakemake script of rule compute_statistics."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.statistics import compute_statistics

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    study_files = {k: i[k] for k in ("summary", "registrations", "models", "reduction", "observability", "timing")}
    compute_statistics(study_files, sm.params.sessions, list(i.tracking), sm.params.comparisons,
                       dict(sm.output.items()), study_name=sm.params.study_name,
                       controller=i.controller[0] if i.controller else None)
