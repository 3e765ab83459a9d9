# Helpers shared by the rules files: the study's sessions, path patterns, wildcard
# constraints and the get_* input functions. Paths follow docs/architecture.md.
import os

# One BLAS/OpenMP thread per job: `snakemake -j2` runs two jobs on the two cores, and
# multithreaded BLAS inside each would oversubscribe them (measured 4x slower validation).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from fingernail import vocab
from fingernail.io.logs import trajectory_log_name
from fingernail.io.paths import SessionId
from fingernail.models import MODELS, get_model
from fingernail.study.comparisons import BY_NAME as COMPARISON_BY_NAME, available as available_comparisons
from fingernail.workflow.statistics import CONTROLLER_FILES

DATA = config["data_dir"]
RESULTS = config["results_dir"]
SIMULATE = config["data_source"] == "simulate"

SESSIONS = [
    SessionId(subject, finger, led)
    for subject in config["study"]["subjects"]
    for finger in config["study"]["fingers"]
    for led in config["study"]["leds"]
]
SID = "{subject}/{finger}_{led}"
VARIANTS = config["analysis"]["variants"]
METHODS = config["analysis"]["registration_methods"]
MODEL_NAMES = config["analysis"]["models"]
VARIANT_MODELS = config["analysis"]["variant_models"]
SUMMARY_FILES = ("summary.parquet", "models.parquet", "reduction.parquet", "observability.parquet",
                 "timing.parquet", "registrations.parquet", "registrations.csv", "oracle_gap.parquet",
                 "figures/force_rms.png", "figures/models.png", "figures/reduction.png",
                 "figures/observability.png", "figures/registrations.png")
# the study summary is made for the standard model when it is configured, else the first
STANDARD = str(vocab.STANDARD_VARIANT) if str(vocab.STANDARD_VARIANT) in VARIANTS else VARIANTS[0]
COMPARED_PATTERN = rf"(?!{STANDARD}\b){vocab.registration_pattern()}"
"""Every registration name but the study's standard one (the compared registrations)."""
STANDARD_MODEL = str(vocab.STANDARD_VARIANT)
"""The standard 75-point RGB model: the prior methods carry its landmarks, Convert Sides converts
its registration, and the variants' registration error is computed from it (§3.6)."""


wildcard_constraints:
    subject=vocab.SUBJECT_PATTERN,
    finger="|".join(vocab.FINGERS),
    led="|".join(vocab.LEDS),
    variant=vocab.registration_pattern(),
    model="|".join(MODELS),
    chapter="[0-9]+",
    comparison="|".join(COMPARISON_BY_NAME),


def sensitivity_datasets():
    """The data sets of the `sensitivity` target: configured, or the study's first two subjects'
    first finger and LED."""
    given = config["sensitivity"].get("datasets")
    if given:
        return given
    study_cfg = config["study"]
    return [f"{s}/{study_cfg['fingers'][0]}_{study_cfg['leds'][0]}" for s in study_cfg["subjects"][:2]]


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


def by_attempt(base):
    """A resource (``mem_mb``, ``runtime`` in minutes) that doubles with each attempt: with
    ``retries: 1`` (profiles/slurm) a job killed for memory or time runs again with twice both.
    The bases are the default study's measured peaks and times with headroom (README, "Running
    on a SLURM cluster")."""
    return lambda wildcards, attempt: base * 2 ** (attempt - 1)


def raw(name=""):
    """A file of the session's raw data: data/raw/{subject}/{finger}_{led}/<name>."""
    return f"{DATA}/raw/{SID}/{name}".rstrip("/")


def truth(name):
    """A file of the session's ground truth (simulated sessions only)."""
    return f"{DATA}/truth/{SID}/{name}"


def res(name):
    """An artefact of the session: results/{subject}/{finger}_{led}/<name>."""
    return f"{RESULTS}/{SID}/{name}"


def study(name):
    """An artefact of the whole study: results/study/<name>."""
    return f"{RESULTS}/study/{name}"


def log_file(rule_name, suffix=""):
    """logs/<rule>/{subject}/{finger}_{led}<suffix>.log"""
    return f"logs/{rule_name}/{SID}{suffix}.log"


def benchmark_file(rule_name, suffix=""):
    """benchmarks/<rule>/{subject}/{finger}_{led}<suffix>.tsv"""
    return f"benchmarks/{rule_name}/{SID}{suffix}.tsv"


def session_targets(pattern, subject=None, **fixed):
    """Expand a {subject}/{finger}_{led} pattern over the study's sessions (or one subject's);
    ``fixed`` fills further wildcards (e.g. variant="75_rgb")."""
    return [
        pattern.format(subject=s.subject, finger=s.finger, led=s.led, **fixed)
        for s in SESSIONS
        if subject is None or s.subject == subject
    ]


RIG = config.get("simulation", {}).get("rig", {})
RIG_IDENTIFICATION = f"{RESULTS}/rig/rig.json"
USES_IDENTIFICATION = SIMULATE and (RIG.get("compensation", "nominal"), RIG.get("gains", "table_2_2")) != (
    "nominal", "table_2_2")


def get_rig_identification(wildcards=None):
    """``rig.json`` when the simulated rig runs with the identified compensator or tuned gains, else nothing."""
    return [RIG_IDENTIFICATION] if USES_IDENTIFICATION else []


def get_session_json(wildcards):
    return raw("session.json").format(**wildcards)


def get_session_logs(wildcards):
    return [raw(f"logs/{trajectory_log_name(k)}").format(**wildcards) for k in range(1, vocab.REGION_ORDER_LENGTH + 1)]


def get_session_images(wildcards):
    # the directory, not each PNG: their number is known only once the session exists
    return raw("images").format(**wildcards)


def get_truth_dir(wildcards):
    """The session's truth directory when it has (or will have) one, else ''."""
    d = truth("").rstrip("/").format(**wildcards)
    return d if SIMULATE or os.path.isdir(d) else ""


def get_truth_files(wildcards):
    d = get_truth_dir(wildcards)
    return [f"{d}/truth.parquet", f"{d}/contours.npz"] if d else []


def session_wildcards(session):
    return {"subject": session.subject, "finger": session.finger, "led": session.led}


def has_truth(session):
    """Whether the session has (or, simulated, will have) ground truth: the oracle needs it."""
    return SIMULATE or os.path.isdir(f"{DATA}/truth/{session.subject}/{session.finger}_{session.led}")


def registrations():
    """The study's registrations: the variants, then the methods."""
    return list(VARIANTS) + list(METHODS)


def models_for(registration):
    """Force models validated on a registration: all configured models on the standard variant,
    ``analysis.variant_models`` on the others (without AAM-parameter models on registrations
    that have no AAM parameters: the prior methods, Convert Sides, the oracle)."""
    if registration == STANDARD:
        return list(MODEL_NAMES)
    return [m for m in VARIANT_MODELS
            if vocab.is_variant(registration) or get_model(m).features != "aam_parameters"]


def get_frame_aam(wildcards):
    """The AAM whose mean shape and triangulation are the registration's texture frame."""
    return res(f"aam/{vocab.frame_variant(wildcards.variant)}.npz").format(**wildcards)


def get_regerror_inputs(wildcards):
    """The registration's textures and table (and truth, when simulated); for a variant other than
    the standard model, also what its registration error as the dissertation computes it needs:
    the standard registration, the images and the variant's AAM."""
    files = {"textures": res("textures/{variant}.npz").format(**wildcards),
             "registration": res("registration/{variant}.parquet").format(**wildcards),
             "truth": get_truth_files(wildcards)}
    if vocab.is_variant(wildcards.variant) and wildcards.variant != STANDARD_MODEL:
        files.update(standard_registration=res(f"registration/{STANDARD_MODEL}.parquet").format(**wildcards),
                     session=get_session_json(wildcards), images=get_session_images(wildcards),
                     aam=res("aam/{variant}.npz").format(**wildcards))
    return files


def get_validation_inputs(wildcards):
    """What the model's features need: the variant's textures and the session (forces, image
    numbers, pixel count, bit depth) always; the registration for AAM-parameter models; for
    unregistered crops also the images, forces and training landmarks."""
    files = {"textures": res("textures/{variant}.npz").format(**wildcards),
             "session": get_session_json(wildcards)}
    features = get_model(wildcards.model).features
    if features == "aam_parameters":
        files["registration"] = res("registration/{variant}.parquet").format(**wildcards)
        files["aam"] = res("aam/{variant}.npz").format(**wildcards)
    if features == "fixed_crop":
        frame = vocab.frame_variant(wildcards.variant)
        files.update(images=get_session_images(wildcards), forces=res("forces.parquet").format(**wildcards),
                     landmarks=res(f"landmarks/{frame}.parquet").format(**wildcards))
    return files


def get_model_settings():
    """Per-model settings from the configuration (analysis.lsm, analysis.pls)."""
    return {name: config["analysis"].get(name, {}) for name in ("lsm", "pls")}


AAM_DIAGNOSTICS = {"shape_modes": "shape modes", "texture_modes": "texture modes", "spectra": "eigenvalue spectra",
                   "registered": "registered sample"}
"""The AAM diagnostics figures of a data set (§3.4.3–3.4.5), key → label."""

MAPPED_MODELS = [m for m in ("eigennail", "lsm", "texture_params") if m in MODEL_NAMES]
"""Models whose contribution maps are drawn (eq. 4.10, figs 4.15–4.20)."""


def _model_files(wildcards, names):
    return {f"model_{m}": res("models/{model}/{variant}.npz").format(model=m, **wildcards) for m in names}


def get_timing_inputs(wildcards):
    """Every configured model's saved fit, plus what their features and the registration timing need."""
    files = _model_files(wildcards, MODEL_NAMES)
    files.update(textures=res("textures/{variant}.npz").format(**wildcards),
                 registration=res("registration/{variant}.parquet").format(**wildcards),
                 aam=res("aam/{variant}.npz").format(**wildcards), session=get_session_json(wildcards),
                 images=get_session_images(wildcards))
    return files


def get_contribution_inputs(wildcards):
    files = _model_files(wildcards, MAPPED_MODELS)
    files["aam"] = res("aam/{variant}.npz").format(**wildcards)
    return files


def get_summary_inputs(wildcards):
    """Per data set, the standard variant's registration, its registration error and each
    configured model's validation (named validation_<model>); per registration (named
    reg_<name>, regerror_<name>, validation_<name>_<model>) the same for the comparison of
    registrations, listed for the data sets of :func:`registration_sessions`."""
    files = {"registration": session_targets(res("registration/{variant}.parquet"), variant=STANDARD),
             "regerror": session_targets(res("regerror/{variant}.parquet"), variant=STANDARD)}
    for m in MODEL_NAMES:
        files[f"validation_{m}"] = session_targets(res("validation/{model}/{variant}.parquet"), model=m,
                                                   variant=STANDARD)
    for name in ("reduction", "observability", "timing"):
        files[name] = session_targets(res(f"{name}/{{variant}}.parquet"), variant=STANDARD)
    files["sessions"] = session_targets(raw("session.json"))
    for r in registrations():
        sets = [dict(session_wildcards(s), variant=r) for s in registration_sessions(r)]
        files[f"reg_{r}"] = [res("registration/{variant}.parquet").format(**w) for w in sets]
        files[f"regerror_{r}"] = [res("regerror/{variant}.parquet").format(**w) for w in sets]
        for m in models_for(r):
            files[f"validation_{r}_{m}"] = [res("validation/{model}/{variant}.parquet").format(**w, model=m)
                                            for w in sets]
    return files


def registration_sessions(registration):
    """The data sets a registration runs on: all, but the oracle only where there is truth."""
    return [s for s in SESSIONS if registration != "oracle" or has_truth(s)]


COMPARISONS = available_comparisons(registrations(), MODEL_NAMES, VARIANT_MODELS)
"""The comparisons of chapters 2–4 this configuration can make (fingernail.study.comparisons)."""


def comparison_figure(comparison):
    return study(f"figures/chapter{comparison.chapter}/{comparison.name}.png")


def comparison_caption(name):
    """What the comparison figure's caption shows (rules/report/comparison.rst)."""
    c = COMPARISON_BY_NAME[name]
    return {"title": c.title, "source": c.source, "note": c.note, "chapter": c.chapter}


def statistics_targets():
    """The study's statistics: tables, findings, a figure per comparison, and (simulated rig)
    the controller characterisation."""
    files = [study(n) for n in ("table.parquet", "table.csv", "statistics/groups.csv", "statistics/anova.csv",
                                "statistics/tukey.csv", "findings.md", "reference.csv")]
    files += [comparison_figure(c) for c in COMPARISONS]
    if SIMULATE:
        files.append(f"{RESULTS}/controller/characterisation.csv")
    return files


def get_all_targets(subject=None):
    """Every final artefact of the study, or of one subject (without the study summary).

    Every registration gets its registration error and its models' validation; reduction,
    observability, timing and the contribution maps are made for the standard variant.
    """
    files = session_targets(res("log.parquet"), subject) + session_targets(res("tracking.parquet"), subject)
    for r in registrations():
        for s in registration_sessions(r):
            if subject is not None and s.subject != subject:
                continue
            w = dict(session_wildcards(s), variant=r)
            files.append(res("regerror/{variant}.parquet").format(**w))
            files += [res("validation/{model}/{variant}.parquet").format(**w, model=m) for m in models_for(r)]
    for name in ("reduction", "observability", "timing"):
        files += session_targets(res(f"{name}/{{variant}}.parquet"), subject, variant=STANDARD)
    if MAPPED_MODELS:
        files += session_targets(res("figures/contributions_{variant}.png"), subject, variant=STANDARD)
    for key in AAM_DIAGNOSTICS:
        files += session_targets(res(f"figures/aam_{{variant}}_{key}.png"), subject, variant=STANDARD)
    if subject is None:
        files += [study(name) for name in SUMMARY_FILES] + statistics_targets()
    return files


# Each data set's images decoded once (fingernail/io/decoded.py: a cache outside the graph,
# made by the first job that reads them all, at most a few kept at a time) are deleted when
# the run has succeeded.
onsuccess:
    if config["analysis"]["decode_once"]:
        from fingernail.io.decoded import remove_copies

        remove_copies(RESULTS)
