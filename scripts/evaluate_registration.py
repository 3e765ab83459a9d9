"""Snakemake script of rule evaluate_registration (and evaluate_compared_variant,
evaluate_compared_method): a registration's textures, registration error and validated models
(and, for the compared AAM variants, the time of their registration + prediction chain)."""

from fingernail.io.decoded import copy_dir_of
from fingernail.workflow.evaluate import evaluate_registration, time_models
from fingernail.workflow.rulelog import rule_logging

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i, p = sm.input, sm.params
    outputs = {m: (sm.output[f"validation_{m}"], sm.output[f"model_{m}"]) for m in p.models}
    done = evaluate_registration(
        sm.wildcards.registration, session_dir=i.session, registration_path=i.registration,
        frame_aam_path=i.frame_aam, forces_path=i.forces, textures_path=sm.output.get("textures"),
        regerror_path=sm.output.regerror, outputs=outputs, study_seed=p.seed, session_id=p.session,
        truth_dir=p.truth_dir or None, kernel=p.kernel, standard_registration_path=i.get("standard_registration"),
        aam_path=i.get("aam"), interpolation=p.interpolation, decoded_dir=copy_dir_of(sm.config, sm.wildcards),
        landmarks_path=i.get("landmarks"), settings=p.settings, intervals=p.intervals, **p.validation)
    if "timing" in sm.output.keys():
        time_models({m: sm.output[f"model_{m}"] for m in p.models}, sm.output.get("textures"), sm.output.timing,
                    p.seed, p.session, sm.wildcards.registration, registration_path=i.registration, aam_path=i.aam,
                    session_dir=i.session, max_search_pixels=p.max_search_pixels, n_images=p.timing["n_images"],
                    with_registration=p.timing["registration"], textures=done["textures"])
