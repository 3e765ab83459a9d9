"""Snakemake script of rule annotate_training."""

from collections import Counter

from fingernail.stages import annotate_training_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    sources = annotate_training_stage(sm.input.session, sm.input.training, sm.params.truth_dir or None,
                                      sm.output.annotations, sm.params.allow_simulated, sm.params.seed)
    log.info("annotations of %d training images; sources: %s", len(sources), dict(Counter(sources.values())))
