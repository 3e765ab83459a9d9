"""Snakemake script of rule convert_registration."""

from fingernail.io import read_session
from fingernail.workflow.register import convert_registration, frame_size_of
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    convert_registration(sm.input.registration, sm.output.registration, "sides", sm.params.interpolation,
                         frame_size_of(read_session(sm.input.session)), sm.params.frame_tolerance_px)
