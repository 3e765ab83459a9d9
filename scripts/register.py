"""Snakemake script of rule register."""

from fingernail.stages import register_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    reg = sm.params.registration
    register_stage(sm.input.session, sm.input.forces, sm.input.landmarks, sm.input.aam,
                   sm.params.truth_dir or None, sm.output.registration, sm.wildcards.variant,
                   sm.params.seed, sm.params.allow_simulated, max_passes=reg["max_passes"],
                   jump_factor=reg["jump_factor"], group_method=reg["group_method"],
                   interpolation=sm.params.interpolation,
                   snap_radius_px=sm.params.snap_radius_px)
