"""Progress in a workflow job goes to the rule's log as a few lines, never to the terminal;
elsewhere it is a tqdm bar."""

import logging

from fingernail.progress import LOG_FRACTIONS, LoggedProgress, progress
from fingernail.workflow.rulelog import rule_logging


def test_a_job_logs_its_progress_a_few_times_and_the_terminal_stays_quiet(tmp_path, capsys):
    log = tmp_path / "job.log"
    with rule_logging(str(log)) as logger:
        logger.info("an info line for the log only")
        for _ in progress(range(1000), desc="register pass 1", unit="img"):
            pass
        with progress(total=7, desc="register rigid", unit="img") as bar:
            for _ in range(7):
                bar.update(1)
            bar.set_postfix(best="0.25")
        logger.warning("a warning for both")
    text = log.read_text()
    lines = [line for line in text.splitlines() if "register pass 1" in line]
    # one line per tenth (the last tenth is the end's line) and one at the end
    assert len(lines) == LOG_FRACTIONS and lines[-1].split("register pass 1: ")[1].startswith("1000/1000 img (100 %)")
    assert "in all" in lines[-1] and "so far" in lines[0]
    assert "register rigid: 7/7 img (100 %)" in text and "best 0.25" in text
    err = capsys.readouterr().err
    assert "a warning for both" in err
    assert "register" not in err and "an info line" not in err and "\r" not in err


def test_outside_a_job_it_is_a_tqdm_bar(capsys):
    from tqdm import tqdm

    bar = progress(range(3), desc="outside")
    assert isinstance(bar, tqdm)
    assert list(bar) == [0, 1, 2]
    assert "outside" in capsys.readouterr().err
    assert not isinstance(progress(range(3), disable=True), LoggedProgress)


def test_logged_progress_without_a_total_reports_counts_and_the_end():
    records = []

    class Keep(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    logger = logging.getLogger("test_progress_no_total")
    logger.addHandler(Keep())
    logger.setLevel(logging.INFO)
    bar = LoggedProgress(iter(range(5)), None, "frames", "frame", logger)
    assert list(bar) == list(range(5))
    assert records == [records[-1]] and records[-1].startswith("frames: 5 frame, ") and "in all" in records[-1]
