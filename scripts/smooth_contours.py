"""Snakemake script of rule smooth_contours."""

from fingernail.stages import smooth_contours_stage
from fingernail.workflow import rule_logging

with rule_logging(snakemake.log[0]) as log:  # noqa: F821 (injected by Snakemake)
    sm = snakemake  # noqa: F821
    table = smooth_contours_stage(sm.input.annotations, sm.wildcards.variant, sm.output.landmarks,
                                  interpolation=sm.params.interpolation,
                                  snap_radius_px=sm.params.snap_radius_px, session_dir=sm.input.session)
    log.info("%d training images smoothed to %s landmarks (%s interpolation)", len(table),
             sm.wildcards.variant, sm.params.interpolation)
    if sm.params.snap_radius_px > 0:
        log.info("snapped to edges within %.1f px: RMS move per image %s px", sm.params.snap_radius_px,
                 ", ".join(f"{v:.2f}" for v in table["snap_rms_px"]))
