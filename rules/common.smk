# Helpers shared by every rule file: the study's sessions, path patterns, wildcard
# constraints and the get_* input functions.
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


wildcard_constraints:
    subject=r"S\d{2,3}",
    finger="index|thumb",
    led="white|green",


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


def get_all_targets(subject=None):
    """Every final artefact of the study, or of one subject."""
    return [
        f
        for pattern in (RES + "/log.parquet", RES + "/forces.parquet")
        for f in session_targets(pattern, subject)
    ]
