# Input functions shared by the rules files, over the study's plan (fingernail/workflow/plan.py
# says which data sets, registrations, models and final artefacts a configuration has). Paths
# follow docs/architecture.md.
from fingernail import vocab
from fingernail.io.logs import trajectory_log_name
from fingernail.io.stereo import STEREO_DIR, STEREO_FILES
from fingernail.io.paths import SessionId
from fingernail.models import MODELS, get_model
from fingernail.workflow.plan import (AAM_DIAGNOSTICS, COMPARISON_FIGURES, CONTROLLER_FILES, SID, VISIT_PATTERN,
                                     StudyPlan, full_grid_simulation)

PLAN = StudyPlan.from_config(config)
SIMULATE = PLAN.simulate
RESULTS = PLAN.results_dir
STANDARD = PLAN.standard
STANDARD_MODEL = str(vocab.STANDARD_VARIANT)
"""The standard 75-point RGB model: the prior methods carry its landmarks, Convert Sides converts
its registration, and the variants' registration error is computed from it (§3.6)."""
RIG_IDENTIFICATION = f"{RESULTS}/rig/rig.json"
raw, truth, res, study = PLAN.raw, PLAN.truth, PLAN.res, PLAN.study


wildcard_constraints:
    subject=vocab.SUBJECT_PATTERN,
    finger="|".join(vocab.FINGERS),
    led="|".join(vocab.LEDS),
    variant=vocab.variant_pattern(),
    registration=vocab.registration_pattern(),
    model="|".join(MODELS),


def by_attempt(base):
    """A resource (``mem_mb``, ``runtime`` in minutes) that doubles with each attempt: with
    ``retries: 1`` (profiles/slurm) a job killed for memory or time runs again with twice both.
    The bases are the default study's measured peaks and times with headroom (docs/slurm.md)."""
    return lambda wildcards, attempt: base * 2 ** (attempt - 1)


LOG_TAG = config.get("log_tag", "")
"""What a copy of the study (an adaptive design, rules/adaptive.smk) puts between a log's rule and
its name, so that its logs and benchmarks stand beside the study's: ``designs/<design>_<share %>/``."""


def log_file(rule_name, suffix="", what=SID):
    """logs/<rule>/<tag>{subject}/{finger}_{led}<suffix>.log (``what``: another name than the data set's)"""
    return f"logs/{rule_name}/{LOG_TAG}{what}{suffix}.log"


def benchmark_file(rule_name, suffix="", what=SID):
    """benchmarks/<rule>/<tag>{subject}/{finger}_{led}<suffix>.tsv"""
    return f"benchmarks/{rule_name}/{LOG_TAG}{what}{suffix}.tsv"


def magnitude_label(m):
    """A magnitude as it appears in file names: 0, 0.5, 1, 2."""
    return f"{float(m):g}"


def get_sensitivity_points(wildcards=None):
    """Every (effect, magnitude) point of the `sensitivity` target (each effect checked against
    the simulation's blanching model)."""
    from fingernail.acquisition.sim.effects import check_effects

    s = config["sensitivity"]
    check_effects(s["effects"], config.get("simulation", {}).get("blanching", "contact"))
    return [f"{RESULTS}/sensitivity/points/{e}_{magnitude_label(m)}.parquet"
            for e in s["effects"] for m in s["magnitudes"]]


def get_rig_comparison_points(wildcards=None):
    """Every data set's row of the `compare_rigs` target (the maglev and the fixed sensor)."""
    return [f"{RESULTS}/rig_comparison/points/{d}.parquet" for d in PLAN.rig_comparison_datasets()]


def get_rig_identification(wildcards=None):
    """``rig.json`` when the simulated rig runs with the identified compensator or tuned gains, else nothing."""
    return [RIG_IDENTIFICATION] if PLAN.uses_identification else []


def get_session_json(wildcards):
    return raw("session.json").format(**wildcards)


def get_session_logs(wildcards):
    return [raw(f"logs/{trajectory_log_name(k)}").format(**wildcards) for k in range(1, vocab.REGION_ORDER_LENGTH + 1)]


def get_session_images(wildcards):
    # the directory, not each PNG: their number is known only once the session exists
    return raw("images").format(**wildcards)


def get_stereo_outputs():
    """The stereo pair a simulated session writes when its finger carries fiducial marks."""
    if config.get("simulation", {}).get("fiducial_marks", False):
        return [raw(f"{STEREO_DIR}/{name}") for name in STEREO_FILES]
    return []


def get_stereo_images(wildcards):
    """The session's stereo pair (the 2-D-to-3-D registration's model)."""
    return [raw(f"{STEREO_DIR}/{name}").format(**wildcards) for name in STEREO_FILES]


def get_truth_dir(wildcards):
    """The session's truth directory when it has (or will have) one, else ''."""
    d = truth("").rstrip("/").format(**wildcards)
    return d if PLAN.has_truth(SessionId(wildcards.subject, wildcards.finger, wildcards.led)) else ""


def get_truth_files(wildcards):
    d = get_truth_dir(wildcards)
    return [f"{d}/truth.parquet", f"{d}/contours.npz"] if d else []


def get_frame_aam(wildcards):
    """The AAM whose mean shape and triangulation are the registration's texture frame."""
    return res(f"aam/{vocab.frame_variant(wildcards.registration)}.npz").format(**wildcards)


def _regerror_inputs(wildcards):
    """What the registration error needs beyond the textures and the registration: the truth,
    when simulated; for a variant other than the standard model, what its error as the
    dissertation computes it needs (the standard registration, the images, the variant's AAM)."""
    files = {"truth": get_truth_files(wildcards)}
    if vocab.is_variant(wildcards.registration) and wildcards.registration != STANDARD_MODEL:
        files.update(standard_registration=res(f"registration/{STANDARD_MODEL}.parquet").format(**wildcards),
                     session=get_session_json(wildcards), images=get_session_images(wildcards),
                     aam=res("aam/{registration}.npz").format(**wildcards))
    return files


def _model_inputs(wildcards, models):
    """What the features of ``models`` need besides the textures and the session: the registration
    and its AAM for AAM-parameter models; for unregistered crops the images, forces and the
    training landmarks of the registration's frame."""
    files = {}
    features = {get_model(m).features for m in models}
    if "aam_parameters" in features:
        files["registration"] = res("registration/{registration}.parquet").format(**wildcards)
        files["aam"] = res("aam/{registration}.npz").format(**wildcards)
    if "fixed_crop" in features:
        frame = vocab.frame_variant(wildcards.registration)
        files.update(images=get_session_images(wildcards), forces=res("forces.parquet").format(**wildcards),
                     landmarks=res(f"landmarks/{frame}.parquet").format(**wildcards))
    return files


def get_evaluation_inputs(wildcards):
    """What a registration's evaluation reads: what its textures are sampled from (the session,
    images, registration, frame AAM, forces), what its registration error needs besides
    (:func:`_regerror_inputs`) and what its models' features need (:func:`_model_inputs`)."""
    files = {"session": get_session_json(wildcards), "images": get_session_images(wildcards),
             "registration": res("registration/{registration}.parquet").format(**wildcards),
             "frame_aam": get_frame_aam(wildcards), "forces": res("forces.parquet").format(**wildcards)}
    return files | _regerror_inputs(wildcards) | _model_inputs(wildcards, PLAN.models_for(wildcards.registration))


def evaluation_outputs(models, temporary_models=False, textures=True):
    """Named outputs of a registration's evaluation validating ``models``: ``textures``
    (temporary; none if not ``textures``, where no later rule reads them), ``regerror``, and per
    model ``validation_<model>`` (the held-out predictions) and ``model_<model>`` (the fit on
    all images, temporary if ``temporary_models``)."""
    out = {"textures": temp(res("textures/{registration}.npz"))} if textures else {}
    out["regerror"] = res("regerror/{registration}.parquet")
    for m in models:
        out[f"validation_{m}"] = res(f"validation/{m}/{{registration}}.parquet")
        fitted = res(f"models/{m}/{{registration}}.npz")
        out[f"model_{m}"] = temp(fitted) if temporary_models else fitted
    return out


def get_diagnostics_inputs(wildcards):
    """The registration's textures and table, its frame's AAM, and (simulated) the truth and the
    oracle's textures in the same frame."""
    files = {"textures": res("textures/{registration}.npz").format(**wildcards),
             "registration": res("registration/{registration}.parquet").format(**wildcards),
             "aam": get_frame_aam(wildcards), "truth": get_truth_files(wildcards)}
    session = SessionId(wildcards.subject, wildcards.finger, wildcards.led)
    if "oracle" in PLAN.methods and session in PLAN.registration_sessions("oracle") and \
            vocab.frame_variant("oracle") == vocab.frame_variant(wildcards.registration):
        files["oracle_textures"] = res("textures/oracle.npz").format(**wildcards)
    return files


def evaluation_params(models):
    """The parameters of a registration's evaluation validating ``models``: the truth (for the
    landmark error), the kernel of the registration error, the conversion's interpolation, the
    splits' seed and session, the validation's and the models' settings, the conformal intervals'."""
    return dict(models=list(models), truth_dir=get_truth_dir, kernel=config["analysis"]["registration_error"],
                interpolation=config["analysis"]["conversion_interpolation"], seed=config["study"]["seed"],
                session=SID, validation=config["analysis"]["validation"], settings=get_model_settings(),
                intervals=config["analysis"]["intervals"])


def get_aam_settings():
    """The registration settings of how a model is built (its training landmarks' refinement),
    and only those: changing the search does not rebuild the models."""
    from fingernail.registration.sequential import RegistrationParams

    return RegistrationParams.aam_settings(config["analysis"]["registration"])


def get_calibration_settings():
    """The calibration strategies' settings (``analysis.calibration``, with EigenNail's variance
    kept from ``analysis.validation``)."""
    from fingernail.workflow.calibration import calibration_settings

    return calibration_settings(config["analysis"])


def get_pooled_settings():
    """The pooled models' settings (``analysis.pooled``, with EigenNail's variance kept)."""
    from fingernail.workflow.calibration import pooled_settings

    return pooled_settings(config["analysis"])


def get_generic_frame_sessions(wildcards):
    """The data sets of the finger whose generic frame is built."""
    return [str(s) for s in PLAN.sessions_with(wildcards.finger)]


def get_generic_frame_aams(wildcards):
    """The standard AAMs of those data sets (their mean shapes make the generic frame)."""
    return _finger_files(wildcards, res(f"aam/{STANDARD_MODEL}.npz"))


def get_pooled_sessions(wildcards):
    """The data sets of one finger and LED, pooled across their subjects."""
    return [str(s) for s in PLAN.sessions_with(wildcards.finger, wildcards.led)]


def get_pooled_textures(wildcards):
    """Their generic-frame pixels, in the same order."""
    return _pooled_files(wildcards, res("pooled/textures.npz"))


def _finger_files(wildcards, pattern):
    """``pattern`` for every data set of the wildcards' finger."""
    return PLAN.for_sessions(pattern, sessions=PLAN.sessions_with(wildcards.finger))


def _pooled_files(wildcards, pattern):
    """``pattern`` for every data set of the wildcards' finger and LED."""
    return PLAN.for_sessions(pattern, sessions=PLAN.sessions_with(wildcards.finger, wildcards.led))


def get_pooled_session_files(wildcards):
    """The session.json of each data set of one finger and LED."""
    return _pooled_files(wildcards, raw("session.json"))


def get_pooled_image_dirs(wildcards):
    return _pooled_files(wildcards, raw("images"))


def get_pooled_landmarks(wildcards):
    """Their training images' landmarks (the standard model's, from the clicks)."""
    return _pooled_files(wildcards, res(f"landmarks/{STANDARD_MODEL}.parquet"))


def get_pooled_annotations(wildcards):
    return _pooled_files(wildcards, res("annotations"))


def get_model_settings():
    """Per-model settings from the configuration (analysis.lsm, analysis.eigennail_cv, analysis.pls)."""
    return {name: config["analysis"].get(name, {}) for name in ("lsm", "eigennail_cv", "pls")}


def _model_files(wildcards, names):
    return {f"model_{m}": res("models/{model}/{registration}.npz").format(model=m, **wildcards) for m in names}


def get_timing_inputs(wildcards):
    """Every configured model's saved fit, plus what their features and the registration timing need."""
    files = _model_files(wildcards, PLAN.models)
    files.update(textures=res("textures/{registration}.npz").format(**wildcards),
                 registration=res("registration/{registration}.parquet").format(**wildcards),
                 aam=res("aam/{registration}.npz").format(**wildcards), session=get_session_json(wildcards),
                 images=get_session_images(wildcards))
    return files


def get_contribution_inputs(wildcards):
    files = _model_files(wildcards, PLAN.contribution_models)
    files["aam"] = res("aam/{registration}.npz").format(**wildcards)
    return files


def get_summary_inputs(wildcards):
    """Per data set, the standard registration, its registration error and each configured
    model's validation (named validation_<model>); per registration (named reg_<name>,
    regerror_<name>, validation_<name>_<model>) the same for the comparison of registrations,
    for the data sets that registration runs on."""
    for_sessions = PLAN.for_sessions
    files = {"registration": for_sessions(res("registration/{registration}.parquet"), registration=STANDARD),
             "regerror": for_sessions(res("regerror/{registration}.parquet"), registration=STANDARD)}
    for m in PLAN.models:
        files[f"validation_{m}"] = for_sessions(res("validation/{model}/{registration}.parquet"), model=m,
                                                registration=STANDARD)
    for name in ("reduction", "observability", "timing"):
        files[name] = for_sessions(res(f"{name}/{{registration}}.parquet"), registration=STANDARD)
    files["sessions"] = for_sessions(raw("session.json"))
    for r in PLAN.registrations():
        sets = PLAN.registration_sessions(r)
        files[f"reg_{r}"] = for_sessions(res("registration/{registration}.parquet"), sessions=sets, registration=r)
        files[f"regerror_{r}"] = for_sessions(res("regerror/{registration}.parquet"), sessions=sets, registration=r)
        for m in PLAN.models_for(r):
            files[f"validation_{r}_{m}"] = for_sessions(res("validation/{model}/{registration}.parquet"),
                                                        sessions=sets, model=m, registration=r)
        if r in PLAN.timed_variants:
            files[f"timing_{r}"] = for_sessions(res("timing/{registration}.parquet"), sessions=sets, registration=r)
    return files


def get_registration_summary_params():
    """Per registration, the data sets it runs on, the models validated on it and whether its
    evaluation timed its chain (the AAM variants but the standard, which rule time_models times)."""
    return {r: {"sessions": [str(s) for s in PLAN.registration_sessions(r)], "models": PLAN.models_for(r),
                "timed": r in PLAN.timed_variants}
            for r in PLAN.registrations()}


def get_comparison_captions():
    """What each comparison figure's caption shows (rules/report/comparison.rst), by name, in the
    order the figures are drawn."""
    return {c.name: {"title": c.title, "source": c.source, "note": c.note, "chapter": c.chapter}
            for c in PLAN.comparisons()}


def get_tracking_files(wildcards=None):
    return PLAN.for_sessions(res("tracking.parquet"))


def get_visit_tables(wildcards):
    """Every played visit's prediction table, in the order of get_visit_names."""
    return [res("visits/{visit}.parquet").format(subject=s.subject, finger=s.finger, led=s.led, visit=v)
            for s, v in PLAN.visit_pairs()]


def get_visit_names(wildcards):
    """The visit of each table of get_visit_tables."""
    return [v for _, v in PLAN.visit_pairs()]


def get_all_targets(subject=None):
    """Every final artefact of the study, or of one subject (fingernail.workflow.plan)."""
    return PLAN.final_targets(subject)
