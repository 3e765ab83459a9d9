"""Snakemake script of rule summarize_study."""

from fingernail.workflow.rulelog import rule_logging
from fingernail.workflow.study import summarize_study
from fingernail.workflow.study import RegistrationFiles

sm = snakemake  # noqa: F821 (snakemake is injected by Snakemake)
with rule_logging(sm.log[0]):
    i = sm.input
    validation = {m: list(i[f"validation_{m}"]) for m in sm.params.models}
    registrations = {
        r: RegistrationFiles(p["sessions"], list(i[f"reg_{r}"]), list(i[f"regerror_{r}"]),
                             {m: list(i[f"validation_{r}_{m}"]) for m in p["models"]},
                             timing=list(i[f"timing_{r}"]) if p["timed"] else [])
        for r, p in sm.params.registrations.items()}
    summarize_study(sm.params.sessions, i.registration, i.regerror, validation, dict(sm.output.items()),
                    reduction=list(i.reduction), observability=list(i.observability), timing=list(i.timing),
                    session_files=list(i.get("sessions", [])), registrations=registrations)
