"""The study's design: which data sets, registrations and models a configuration runs, and
which artefacts make up the study.

The workflow's ``rules/common.smk`` builds one :class:`StudyPlan` from the configuration and
keeps only Snakemake's input functions; every decision about *what* is computed lives here,
where it is tested without Snakemake (``tests/test_plan.py``).

Paths are the data contract's (``docs/architecture.md``): ``{data}/raw/{subject}/{finger}_{led}/``,
``{results}/{subject}/{finger}_{led}/…`` and ``{results}/study/…``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from fingernail import vocab
from fingernail.io.paths import STEREO_DIR, SessionId

SID = "{subject}/{finger}_{led}"
"""The session part of every per-data-set path pattern."""

SUMMARY_FILES = ("summary.parquet", "models.parquet", "reduction.parquet", "observability.parquet",
                 "timing.parquet", "registrations.parquet", "registrations.csv", "oracle_gap.parquet", "outliers.csv",
                 "figures/force_rms.png", "figures/models.png", "figures/reduction.png",
                 "figures/observability.png", "figures/registrations.png", "figures/intervals.png")
"""What ``summarize_study`` writes into ``results/study/``."""

VISIT_FILES = ("visits.parquet", "visits.csv", "figures/visits.png")
"""What ``summarize_visits`` writes into ``results/study/``."""
VISIT_PATTERN = "[a-z0-9_-]+"
"""A visit's name (``monitoring.visits``): a directory name under ``{data}/visits/``."""

STATISTICS_FILES = ("table.parquet", "table.csv", "statistics/groups.csv", "statistics/anova.csv",
                    "statistics/tukey.csv", "findings.md", "reference.csv")
"""What ``compute_statistics`` writes into ``results/study/`` (besides the comparison figures)."""

COMPARISON_FIGURES = "figures/comparisons"
"""The study's directory of comparison figures, ``chapter{N}/{comparison}.png`` in it (rule
draw_comparisons)."""

AAM_DIAGNOSTICS = {"shape_modes": "shape modes", "texture_modes": "texture modes", "spectra": "eigenvalue spectra",
                   "registered": "registered sample", "appearance_modes": "appearance modes",
                   "parameter_pairs": "parameter pairs", "covariance": "covariance", "refinement": "refinement"}
"""The AAM diagnostics figures of a data set (§3.4.3–3.4.6), key → label."""

CONTROLLER_FILES = ("step_responses.parquet", "step_metrics.parquet", "rotating_shear.parquet",
                    "rotating_shear_summary.parquet", "frequency_response.parquet", "margins.parquet",
                    "steps.png", "rotating_shear.png", "bode_force.png", "bode_angle.png")
"""What :func:`fingernail.acquisition.characterize.characterize` writes into its directory
(rule characterize_controller)."""
CONTRIBUTION_MODELS = ("eigennail", "lsm", "texture_params")
"""Models whose contribution maps are drawn when configured (eq. 4.10, figs 4.15–4.20)."""

NOMINAL_RIG = ("nominal", "table_2_2")
"""The simulated rig's compensation and gains that need no identification run first."""


def full_grid_simulation(simulation: Mapping[str, Any]) -> dict[str, Any]:
    """``simulation`` without its ``calibration_design``: the settings of sessions that record the
    full grid whatever the study's design (visits, the rig comparison, the sensitivity target),
    so that changing the design does not rerun them."""
    return {k: v for k, v in simulation.items() if k != "calibration_design"}


@dataclass(frozen=True)
class StudyPlan:
    """What one configuration computes.

    Attributes
    ----------
    sessions
        Every data set of the study, subject × finger × LED in the configuration's order.
    variants, methods
        The AAM variants (``analysis.variants``) and the registrations without an AAM of their
        own (``analysis.registration_methods``).
    models, variant_models
        Force models validated on the standard registration, and on every other one.
    simulate
        Whether the workflow simulates the sessions (``data_source: simulate``).
    data_dir, results_dir
        Roots of ``raw/`` + ``truth/`` and of the artefacts.
    rig
        ``simulation.rig`` (compensation and gains of the simulated rig).
    sensitivity
        ``sensitivity`` (the target that scales one nuisance effect at a time).
    rig_comparison
        ``rig_comparison`` (the target that records each data set on both rigs).
    monitoring
        ``monitoring``: the later sessions (visits) of calibrated data sets played through live
        prediction, with intervals and the re-placement monitor.
    figures_for
        ``analysis.figures_for``: the data sets (``"S01/index_white"``) that get the per-data-set
        figures — AAM diagnostics, registration diagnostics, contribution maps; None: every one.
        Names of data sets outside the study select nothing (a configuration narrowed to fewer
        subjects keeps its list).
    has_truth_dir
        Whether a recorded session has a truth directory (the oracle needs one); a simulated
        study always has truth. Replaced in tests.
    has_visit_dir
        Whether a lab has recorded a visit of a data set (recorded studies). Replaced in tests.
    has_stereo_dir
        Whether a recorded session has a stereo pair (the 2-D-to-3-D registration needs one); a
        simulated study's sessions have one when drawn with marks, which the plan requires.
        Replaced in tests.
    """

    sessions: tuple[SessionId, ...]
    variants: tuple[str, ...]
    methods: tuple[str, ...]
    models: tuple[str, ...]
    variant_models: tuple[str, ...]
    simulate: bool
    data_dir: str = "data"
    results_dir: str = "results"
    rig: Mapping[str, Any] = field(default_factory=dict)
    sensitivity: Mapping[str, Any] = field(default_factory=dict)
    rig_comparison: Mapping[str, Any] = field(default_factory=dict)
    monitoring: Mapping[str, Any] = field(default_factory=dict)
    figures_for: tuple[str, ...] | None = None
    has_truth_dir: Callable[[str], bool] = field(default=os.path.isdir, compare=False, repr=False)
    has_visit_dir: Callable[[str], bool] = field(default=os.path.isdir, compare=False, repr=False)
    has_stereo_dir: Callable[[str], bool] = field(default=os.path.isdir, compare=False, repr=False)

    @classmethod
    def from_config(cls, config: Mapping[str, Any]) -> "StudyPlan":
        """The plan of a validated configuration (``config/schema/config.schema.yaml``).

        Raises ValueError if the 2-D-to-3-D registration is asked of simulated sessions drawn
        without fiducial marks (it would fail on every data set)."""
        study, analysis = config["study"], config["analysis"]
        if (vocab.MARKS_METHOD in analysis["registration_methods"] and config["data_source"] == "simulate"
                and not config.get("simulation", {}).get("fiducial_marks", False)):
            raise ValueError(f"analysis.registration_methods lists {vocab.MARKS_METHOD!r}, the 2-D-to-3-D "
                             "registration, but simulation.fiducial_marks is false: the sessions would have no "
                             "marks and no stereo pair (set it true, or drop the method)")
        return cls(
            sessions=tuple(SessionId(s, f, led) for s in study["subjects"] for f in study["fingers"]
                           for led in study["leds"]),
            variants=tuple(analysis["variants"]), methods=tuple(analysis["registration_methods"]),
            models=tuple(analysis["models"]), variant_models=tuple(analysis["variant_models"]),
            simulate=config["data_source"] == "simulate", data_dir=config["data_dir"],
            results_dir=config["results_dir"], rig=dict(config.get("simulation", {}).get("rig", {})),
            sensitivity=dict(config.get("sensitivity", {})),
            rig_comparison=dict(config.get("rig_comparison", {})),
            monitoring=dict(config.get("monitoring", {})),
            figures_for=None if analysis.get("figures_for") is None else tuple(analysis["figures_for"]))

    @property
    def figure_sessions(self) -> tuple[SessionId, ...]:
        """The data sets that get the per-data-set figures (:attr:`figures_for`, else all)."""
        if self.figures_for is None:
            return self.sessions
        return tuple(s for s in self.sessions if str(s) in self.figures_for)

    # -- registrations and models ------------------------------------------------------------

    @property
    def standard(self) -> str:
        """The registration the study summary is made for: the standard 75-point RGB model when
        it is configured, else the first variant."""
        std = str(vocab.STANDARD_VARIANT)
        return std if std in self.variants else self.variants[0]

    @property
    def compared_variant_pattern(self) -> str:
        """Regular expression of every AAM variant but :attr:`standard`."""
        return rf"(?!{self.standard}\b){vocab.variant_pattern()}"

    @property
    def timed_variants(self) -> list[str]:
        """The AAM variants whose evaluation also times registration + prediction (§3.7): every
        variant but the standard, whose models rule time_models times."""
        return [v for v in self.variants if v != self.standard]

    def registrations(self) -> list[str]:
        """The study's registrations: the variants, then the methods."""
        return list(self.variants) + list(self.methods)

    def models_for(self, registration: str) -> list[str]:
        """Force models validated on a registration: every configured model on the standard,
        ``analysis.variant_models`` on the others — without AAM-parameter models on
        registrations that have no AAM parameters (the prior methods, Convert Sides, the
        oracle)."""
        if registration == self.standard:
            return list(self.models)
        return self.compared_models(vocab.is_variant(registration))

    def compared_models(self, on_variants: bool) -> list[str]:
        """Force models validated on a compared registration: ``analysis.variant_models`` on the
        variants (which have AAM parameters), those without AAM-parameter models on the methods."""
        from fingernail.models import get_model

        return [m for m in self.variant_models if on_variants or get_model(m).features != "aam_parameters"]

    @property
    def compared_method_pattern(self) -> str:
        """Regular expression of the registration methods (:data:`fingernail.vocab.REGISTRATION_METHODS`)."""
        return "|".join(vocab.REGISTRATION_METHODS)

    def has_truth(self, session: SessionId) -> bool:
        """Whether the session has (or, simulated, will have) ground truth."""
        return self.simulate or self.has_truth_dir(f"{self.data_dir}/truth/{session}")

    def has_stereo(self, session: SessionId) -> bool:
        """Whether the session has (or, simulated with marks, will have) a stereo pair."""
        return self.simulate or self.has_stereo_dir(f"{self.data_dir}/raw/{session}/{STEREO_DIR}")

    def registration_sessions(self, registration: str) -> list[SessionId]:
        """The data sets a registration runs on: all, but the oracle only where there is truth
        and the 2-D-to-3-D registration only where there is a stereo pair."""
        if registration == "oracle":
            return [s for s in self.sessions if self.has_truth(s)]
        if registration == vocab.MARKS_METHOD:
            return [s for s in self.sessions if self.has_stereo(s)]
        return list(self.sessions)

    @property
    def contribution_models(self) -> list[str]:
        """Configured models whose contribution maps are drawn."""
        return [m for m in CONTRIBUTION_MODELS if m in self.models]

    def comparisons(self) -> list:
        """The comparisons of chapters 2–4 this configuration can make
        (:func:`fingernail.study.comparisons.available`)."""
        from fingernail.study.comparisons import available

        return available(self.registrations(), list(self.models), list(self.variant_models))

    # -- the simulated rig and the sensitivity target ------------------------------------------

    @property
    def uses_identification(self) -> bool:
        """Whether the simulated rig runs with the identified compensator or tuned gains, so that
        the rig must be identified before any session is simulated."""
        chosen = (self.rig.get("compensation", NOMINAL_RIG[0]), self.rig.get("gains", NOMINAL_RIG[1]))
        return self.simulate and self.rig.get("kind", "maglev") == "maglev" and chosen != NOMINAL_RIG

    def sensitivity_datasets(self) -> list[str]:
        """The data sets of the ``sensitivity`` target: configured, or the study's first two
        subjects' first finger and LED."""
        given = self.sensitivity.get("datasets")
        if given:
            return list(given)
        subjects = list(dict.fromkeys(s.subject for s in self.sessions))
        first = self.sessions[0]
        return [f"{s}/{first.finger}_{first.led}" for s in subjects[:2]]

    # -- visits: later sessions of calibrated data sets ------------------------------------------

    def visit_names(self) -> list[str]:
        """The configured visits (``monitoring.visits``), checked to be directory names."""
        names = list((self.monitoring.get("visits") or {}))
        bad = [n for n in names if not re.fullmatch(VISIT_PATTERN, n)]
        if bad:
            raise ValueError(f"monitoring.visits names must match {VISIT_PATTERN}: {bad}")
        return names

    def visit_replace_at(self, visit: str) -> list[int]:
        """The trajectories before which the finger is placed anew in a simulated ``visit``."""
        return [int(k) for k in (self.monitoring.get("visits") or {})[visit]]

    def visit_sessions(self) -> list[SessionId]:
        """The data sets whose visits are played: those of ``monitoring.subjects`` (default: every
        subject), and of them only ``monitoring.datasets`` (``"S01/index_white"``) where given."""
        subjects, datasets = self.monitoring.get("subjects"), self.monitoring.get("datasets")
        return [s for s in self.sessions if (not subjects or s.subject in subjects)
                and (datasets is None or str(s) in datasets)]

    @property
    def visits_dir(self) -> str:
        """The root of the visits' sessions: ``{data}/visits``, or under
        ``monitoring.visits_data_dir`` (a copy of the study that predicts another's visits)."""
        return f"{self.monitoring.get('visits_data_dir') or self.data_dir}/visits"

    @property
    def records_visits(self) -> bool:
        """Whether this workflow simulates its visits (a simulated study whose visits are its own)."""
        return self.simulate and self.monitoring.get("visits_data_dir") in (None, self.data_dir)

    def visit_pairs(self) -> list[tuple[SessionId, str]]:
        """Each (data set, visit) played: every configured pair when the study simulates them,
        else those a lab has recorded (``{data}/visits/{visit}/raw/{subject}/{finger}_{led}/``)."""
        pairs = [(s, v) for s in self.visit_sessions() for v in self.visit_names()]
        if self.simulate:
            return pairs
        return [(s, v) for s, v in pairs if self.has_visit_dir(f"{self.visits_dir}/{v}/raw/{s}")]

    def visit_raw(self, name: str = "") -> str:
        """A file of a visit's raw session: ``{data}/visits/{visit}/raw/{subject}/{finger}_{led}/<name>``."""
        return f"{self.visits_dir}/{{visit}}/raw/{SID}/{name}".rstrip("/")

    def visit_truth(self, name: str) -> str:
        """A file of a simulated visit's ground truth."""
        return f"{self.visits_dir}/{{visit}}/truth/{SID}/{name}"

    def visit_targets(self, subject: str | None = None) -> list[str]:
        """Each visited data set's prediction per visit, and (for the study) the visits' summary."""
        files = [self.res("visits/{visit}.parquet").format(subject=s.subject, finger=s.finger, led=s.led, visit=v)
                 for s, v in self.visit_pairs() if subject in (None, s.subject)]
        if files and subject is None:
            files += [self.study(name) for name in VISIT_FILES]
        return files

    def rig_comparison_datasets(self) -> list[str]:
        """The data sets of the ``compare_rigs`` target: configured, or the study's first four
        subjects' first finger and LED (the same people on both rigs)."""
        given = self.rig_comparison.get("datasets")
        if given:
            return list(given)
        subjects = list(dict.fromkeys(s.subject for s in self.sessions))
        first = self.sessions[0]
        return [f"{s}/{first.finger}_{first.led}" for s in subjects[:4]]

    # -- the calibration target's pooled models -----------------------------------------------

    def sessions_with(self, finger: str | None = None, led: str | None = None) -> tuple[SessionId, ...]:
        """The data sets of one finger (and LED), in the study's order."""
        return tuple(s for s in self.sessions if finger in (None, s.finger) and led in (None, s.led))

    def pooled_groups(self) -> list[str]:
        """The ``{finger}_{led}`` groups the pooled models are compared in (people pooled within
        one finger under one LED), those with data sets of at least two subjects."""
        groups = dict.fromkeys(f"{s.finger}_{s.led}" for s in self.sessions)
        return [g for g in groups if len({s.subject for s in self.sessions_with(*g.split("_"))}) >= 2]

    # -- paths ------------------------------------------------------------------------------

    def raw(self, name: str = "") -> str:
        """A file of the session's raw data: ``{data}/raw/{subject}/{finger}_{led}/<name>``."""
        return f"{self.data_dir}/raw/{SID}/{name}".rstrip("/")

    def truth(self, name: str) -> str:
        """A file of the session's ground truth (simulated sessions only)."""
        return f"{self.data_dir}/truth/{SID}/{name}"

    def res(self, name: str) -> str:
        """An artefact of the session: ``{results}/{subject}/{finger}_{led}/<name>``."""
        return f"{self.results_dir}/{SID}/{name}"

    def study(self, name: str) -> str:
        """An artefact of the whole study: ``{results}/study/<name>``."""
        return f"{self.results_dir}/study/{name}"

    def for_sessions(self, pattern: str, subject: str | None = None,
                     sessions: Sequence[SessionId] | None = None, **fixed: str) -> list[str]:
        """``pattern`` (with the session's wildcards) filled in for every data set (or one
        subject's, or ``sessions``); ``fixed`` fills further wildcards (``registration="75_rgb"``)."""
        return [pattern.format(subject=s.subject, finger=s.finger, led=s.led, **fixed)
                for s in (self.sessions if sessions is None else sessions)
                if subject is None or s.subject == subject]

    def statistics_targets(self) -> list[str]:
        """The study's statistics: tables, findings, the comparisons' figures and, with the
        simulated rig, the controller characterisation."""
        files = [self.study(n) for n in STATISTICS_FILES]
        if self.comparisons():
            files.append(self.study(COMPARISON_FIGURES))
        if self.simulate:
            files.append(f"{self.results_dir}/controller/characterisation.csv")
        return files

    def final_targets(self, subject: str | None = None) -> list[str]:
        """Every final artefact of the study, or of one subject (without the study summary).

        Every registration gets its registration error and its models' validation; reduction,
        observability, timing, the contribution maps, the AAM diagnostics and the registration
        diagnostics are made for the standard registration (the figures for :attr:`figure_sessions`).
        """
        files = self.for_sessions(self.res("log.parquet"), subject)
        files += self.for_sessions(self.res("tracking.parquet"), subject)
        for r in self.registrations():
            for s in self.registration_sessions(r):
                if subject is not None and s.subject != subject:
                    continue
                w = dict(subject=s.subject, finger=s.finger, led=s.led, registration=r)
                files.append(self.res("regerror/{registration}.parquet").format(**w))
                files += [self.res("validation/{model}/{registration}.parquet").format(**w, model=m)
                          for m in self.models_for(r)]
        std = self.standard
        for name in ("reduction", "observability", "timing"):
            files += self.for_sessions(self.res(f"{name}/{{registration}}.parquet"), subject, registration=std)
        shown = self.figure_sessions
        if self.contribution_models:
            files += self.for_sessions(self.res("figures/contributions_{registration}.png"), subject, shown,
                                       registration=std)
        for key in AAM_DIAGNOSTICS:
            files += self.for_sessions(self.res(f"figures/aam_{{variant}}_{key}.png"), subject, shown, variant=std)
        files += self.for_sessions(self.res("figures/registration_diagnostics_{registration}.png"), subject,
                                   shown, registration=std)
        if subject is None:
            files += [self.study(name) for name in SUMMARY_FILES] + self.statistics_targets()
        return files + self.visit_targets(subject)
