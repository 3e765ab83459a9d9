"""Snakemake script of rule compare_calibration_strategies: every calibration strategy at every
budget on one data set."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.calibration import compare_calibration_strategies
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i, p = sm.input, sm.params
    compare_calibration_strategies(i.session, i.registration, i.frame_aam, i.forces, i.recording,
                                   sm.output.strategies, p.seed, p.session, settings=p.settings,
                                   decoded_dir=copy_dir_of(sm.config, sm.wildcards))
