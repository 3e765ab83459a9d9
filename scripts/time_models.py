"""Snakemake script of rule time_models: per-image prediction (and registration) time."""

from fingernail.workflow.evaluate import time_models
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    models = {k[len("model_"):]: v for k, v in i.items() if k.startswith("model_")}
    time_models(models, i.textures, sm.output.timing, sm.params.seed, sm.params.session, sm.wildcards.registration,
                registration_path=i.registration, aam_path=i.aam, session_dir=i.session,
                max_search_pixels=sm.params.max_search_pixels, n_images=sm.params.timing["n_images"],
                with_registration=sm.params.timing["registration"])
