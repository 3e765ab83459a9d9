"""Snakemake script of rule select_training."""

from fingernail.stages import select_training_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    table = select_training_stage(sm.input.forces, sm.output.training, sm.params.seed, sm.params.session,
                                  core_shear_N=sm.params.core_shear_N)
    chosen = table.loc[table["chosen"]]
    log.info("%s: %d training images from %d groups: %s", sm.params.session, len(chosen),
             table["group"].nunique(), ", ".join(f"{k:06d}.png" for k in chosen["image"]))
