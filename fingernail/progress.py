"""Progress of long work, where the person running it looks.

On an interactive terminal (the ``fingernail-rig`` and ``fingernail-predict`` commands, a
benchmark) :func:`progress` is a tqdm bar. Inside a workflow job (while
:func:`fingernail.workflow.rulelog.rule_logging` is active) Snakemake runs two jobs side by side
and their bars would interleave on the terminal and fill the run log with hundreds of updates;
there the job's progress goes to its own rule log instead, as a few lines: one at each tenth of
the work (and at most one a minute otherwise) and one when it ends.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Iterable, Iterator
from typing import Any

_job_log: logging.Logger | None = None

LOG_FRACTIONS = 10
"""A workflow job logs its progress this many times over the work (besides the end)."""
LOG_EVERY_S = 60.0
"""… and at least this often [s] when a tenth of the work takes longer."""


def log_progress_to(logger: logging.Logger | None) -> None:
    """Send :func:`progress` to ``logger`` (a workflow job's rule log), or back to tqdm (None)."""
    global _job_log
    _job_log = logger


class LoggedProgress:
    """The part of tqdm's interface the package uses (iteration, ``update``, ``close``, ``n``,
    a context manager), reporting to a logger a few times instead of drawing a bar."""

    def __init__(self, iterable: Iterable | None, total: int | None, desc: str, unit: str,
                 logger: logging.Logger) -> None:
        self._iterable, self.desc, self.unit, self._log = iterable, desc, unit, logger
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)  # type: ignore[arg-type]
        self.total, self.n = total, 0
        self._t0 = self._last = time.perf_counter()
        self._next = self._step()
        self._closed = False
        self._postfix = ""

    def _step(self) -> float:
        return self.n + max(1.0, self.total / LOG_FRACTIONS) if self.total else float("inf")

    def _report(self, what: str) -> None:
        of = f"/{self.total}" if self.total else ""
        share = f" ({100 * self.n / self.total:.0f} %)" if self.total else ""
        self._log.info("%s: %d%s %s%s, %.1f s %s%s", self.desc, self.n, of, self.unit, share,
                       time.perf_counter() - self._t0, what, self._postfix)

    def set_postfix(self, **values: object) -> None:
        """Values shown after the count in the next report (tqdm's ``set_postfix``)."""
        self._postfix = "; " + ", ".join(f"{k} {v}" for k, v in values.items()) if values else ""

    def update(self, n: int = 1) -> None:
        """Count ``n`` more units of work done."""
        self.n += n
        now = time.perf_counter()
        if self.n >= self._next or now - self._last >= LOG_EVERY_S:
            if not (self.total and self.n >= self.total):   # the end is reported by close()
                self._report("so far")
            self._next, self._last = self._step(), now

    def __iter__(self) -> Iterator:
        if self._iterable is None:
            raise TypeError("this progress has no iterable; call update() instead")
        try:
            for item in self._iterable:
                yield item
                self.update(1)
        finally:
            self.close()

    def close(self) -> None:
        """Report the end (once)."""
        if not self._closed:
            self._closed = True
            self._report("in all")

    def __enter__(self) -> "LoggedProgress":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
             disable: bool = False, leave: bool = True) -> Any:
    """A progress bar over ``iterable`` (or one advanced by ``update(n)`` up to ``total``).

    ``disable`` turns it off wherever it runs; ``leave`` (tqdm's) keeps the finished bar on the
    terminal. Inside a workflow job it reports to the rule's log (module docstring).
    """
    if _job_log is not None and not disable:
        return LoggedProgress(iterable, total, desc, unit, _job_log)
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, unit=unit, disable=disable, leave=leave, mininterval=1.0)
