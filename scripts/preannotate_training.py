"""Snakemake script of rule preannotate_training: a generic AAM of the other subjects pre-annotates each data set's training images."""

from pathlib import Path

from fingernail.workflow.calibration import preannotate_training
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    preannotate_training([str(Path(p).parent) for p in sm.input.sessions], list(sm.input.landmarks),
                         list(sm.input.annotations), sm.params.sessions, sm.output.table)
