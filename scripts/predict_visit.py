"""Snakemake script of rule predict_visit: a visit through live prediction, intervals and the monitor."""

from pathlib import Path

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.visits import predict_visit

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    p = sm.params
    predict_visit(str(Path(sm.input.session).parent), str(Path(sm.input.aam).parents[1]), sm.output.table,
                  variant=p.variant, model=p.model, intervals=p.intervals, replace_at=p.replace_at,
                  registration=p.registration)
