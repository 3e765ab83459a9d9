"""Snakemake script of rule diagnose_registration: a registration's errors by region and force."""

from fingernail.study.registration_diagnostics import diagnose_registration
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    diagnose_registration(i.textures, i.registration, i.aam, sm.output.table, sm.output.figure, sm.params.title,
                          truth_dir=sm.params.truth_dir or None, oracle_textures_path=i.get("oracle_textures"),
                          **sm.params.kernel)
