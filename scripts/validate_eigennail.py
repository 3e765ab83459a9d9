"""Snakemake script of rule validate_eigennail."""

from fingernail.stages import validate_eigennail_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    summary = validate_eigennail_stage(sm.input.textures, sm.output.validation, sm.params.seed,
                                       sm.params.session, **sm.params.validation)
    log.info("EigenNail on registered pixels: %s", summary)
