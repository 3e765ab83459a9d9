"""Snakemake script of rule simulate_session: one session on the simulated rig."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.simulate import simulate_session

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    w = sm.wildcards
    simulate_session(w.subject, w.finger, w.led, sm.params.seed, sm.params.simulation, sm.output.session,
                     sm.output.truth, identification=sm.input.identification[0] if sm.input.identification else None)
