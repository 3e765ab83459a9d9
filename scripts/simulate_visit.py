"""Snakemake script of rule simulate_visit: another session of a simulated data set."""

from pathlib import Path

from fingernail.io import read_session
from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.simulate import simulate_visit

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    w, p = sm.wildcards, sm.params
    simulate_visit(w.subject, w.finger, w.led, p.seed, p.simulation, w.visit, Path(sm.output.session).parents[2],
                   Path(sm.output.truth).parents[2], grid=read_session(Path(sm.input.session).parent).grid,
                   replace_at=tuple(p.replace_at), identification=sm.input.get("identification") or None,
                   overwrite=True)
