"""Snakemake script of rule register_oracle."""

from fingernail.io import read_session
from fingernail.workflow.register import register_oracle, frame_size_of
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    if not sm.params.truth_dir:
        raise SystemExit("the oracle registration needs the session's truth (data/truth/…): only simulated "
                         "sessions have it")
    register_oracle(sm.input.forces, sm.params.truth_dir, sm.output.registration,
                    frame_size=frame_size_of(read_session(sm.input.session)),
                    frame_tolerance_px=sm.params.frame_tolerance_px)
