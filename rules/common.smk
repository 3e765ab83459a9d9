# Helpers shared by every rule file: the study's sessions, path patterns, wildcard
# constraints and the get_* input functions.
import os

# One BLAS/OpenMP thread per job: `snakemake -j2` runs two jobs on the two cores, and
# multithreaded BLAS inside each would oversubscribe them (measured 4x slower validation).
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from fingernail.io.paths import SessionId
from fingernail.io.session import REGION_ORDER_LENGTH

DATA = config["data_dir"]
RESULTS = config["results_dir"]
SIMULATE = config["data_source"] == "simulate"

SESSIONS = [
    SessionId(subject, finger, led)
    for subject in config["study"]["subjects"]
    for finger in config["study"]["fingers"]
    for led in config["study"]["leds"]
]

# {subject}/{finger}_{led} patterns of ARCHITECTURE.md
RAW = DATA + "/raw/{subject}/{finger}_{led}"
TRUTH = DATA + "/truth/{subject}/{finger}_{led}"
RES = RESULTS + "/{subject}/{finger}_{led}"
SID = "{subject}/{finger}_{led}"
TRAJECTORIES = [f"{k:02d}" for k in range(1, REGION_ORDER_LENGTH + 1)]


VARIANTS = config["analysis"]["variants"]
# the study summary is made for the standard model when it is configured, else the first
STANDARD = "75_rgb" if "75_rgb" in VARIANTS else VARIANTS[0]


wildcard_constraints:
    subject=r"S\d{2,3}",
    finger="index|thumb",
    led="white|green",
    variant=r"(75|50|25|15|6|sides)_(rgb|gray|red|green|blue)",


def session_targets(pattern, subject=None):
    """Expand a {subject}/{finger}_{led} pattern over the study's sessions (or one subject's)."""
    return [
        pattern.format(subject=s.subject, finger=s.finger, led=s.led)
        for s in SESSIONS
        if subject is None or s.subject == subject
    ]


def get_session_json(wildcards):
    return RAW.format(**wildcards) + "/session.json"


def get_session_logs(wildcards):
    return [RAW.format(**wildcards) + f"/logs/traj_{k}.txt" for k in TRAJECTORIES]


def get_session_images(wildcards):
    # the directory, not each PNG: their number is known only once the session exists
    return RAW.format(**wildcards) + "/images"


def get_truth_dir(wildcards):
    """The session's truth directory when it has (or will have) one, else ''."""
    d = TRUTH.format(**wildcards)
    return d if SIMULATE or os.path.isdir(d) else ""


def get_truth_files(wildcards):
    d = get_truth_dir(wildcards)
    return [d + "/truth.parquet", d + "/contours.npz"] if d else []


PER_VARIANT = (
    RES + "/regerror/{variant}.parquet",
    RES + "/validation/eigennail/{variant}.parquet",
    RES + "/validation/eigennail_fixedcrop/{variant}.parquet",
)


def get_all_targets(subject=None):
    """Every final artefact of the study, or of one subject (without the study summary)."""
    files = [f for f in session_targets(RES + "/log.parquet", subject)]
    for variant in VARIANTS:
        for pattern in PER_VARIANT:
            files += session_targets(pattern.replace("{variant}", variant), subject)
    if subject is None:
        files += [RESULTS + "/study/summary.parquet", RESULTS + "/study/figures/force_rms.png"]
    return files
