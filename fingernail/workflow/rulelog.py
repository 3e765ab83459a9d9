"""Glue for the thin scripts under ``scripts/``: logging into the rule's ``log:`` file."""

from __future__ import annotations

import contextlib
import logging
import sys
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def rule_logging(log_path: str | None, name: str = "fingernail", threads: int | None = 1) -> Iterator[logging.Logger]:
    """Log to the rule's log file, warnings and errors also to stderr; record a failure there.

    Used as ``with rule_logging(snakemake.log[0]) as log: ...`` in every script, so a
    failing rule leaves the reason in ``logs/{rule}/...log``. The terminal, shared by the jobs
    Snakemake runs side by side, keeps Snakemake's job lines and the jobs' warnings; the jobs'
    progress (:func:`fingernail.progress.progress`) goes to their own logs. Bad input
    (:class:`~fingernail.io.errors.DataError`) is the user's to fix, not a bug: it is logged as
    the one line ``file[, line N | , image I]: problem`` and the rule exits with status 1,
    without a traceback. Any other exception keeps its traceback.

    ``threads``: the threads the rule declares (``snakemake.threads``); the job decodes images
    in no more (:func:`fingernail.io.images.decode_with`). Every rule declares one unless its
    script passes more.
    """
    from fingernail.io.errors import DataError
    from fingernail.io.images import decode_with
    from fingernail.progress import log_progress_to

    if threads is not None:
        decode_with(threads)
    logger = logging.getLogger(name)
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    fmt = logging.Formatter("%(asctime)s %(levelname)s %(message)s")
    terminal = logging.StreamHandler(sys.stderr)
    terminal.setLevel(logging.WARNING if log_path else logging.INFO)
    handlers: list[logging.Handler] = [terminal]
    if log_path:
        Path(log_path).parent.mkdir(parents=True, exist_ok=True)
        handlers.append(logging.FileHandler(log_path, mode="w", encoding="utf-8"))
    for h in handlers:
        h.setFormatter(fmt)
        logger.addHandler(h)
    if log_path:
        log_progress_to(logger)
    try:
        yield logger
    except DataError as exc:
        logger.error("%s", exc)
        raise SystemExit(1) from None
    except Exception:
        logger.exception("rule failed")
        raise
    finally:
        log_progress_to(None)
        for h in handlers:
            h.close()
        logger.handlers.clear()
