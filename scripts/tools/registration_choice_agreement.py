"""Check registration settings chosen on one run against truth on other seeds.

Reads the ``results.csv`` files of ``choose_registration_settings.py``: those of the run the
choice is made on (``--choice``) and those of check runs on other seeds (``--check
NAME=FILE[,FILE…]``), and writes per setting and lab criterion the value chosen, the value
truth chooses on each check run and their rank agreement (Kendall τ;
fingernail.study.setting_choice.held_out_agreement). Example:

    python scripts/tools/registration_choice_agreement.py --choice /work/runs/seed20140801/results.csv \\
        --check "seed 1=/work/runs/seed1/results.csv" --check "seed 2=/work/runs/seed2/results.csv" \\
        --out /tmp/agreement.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from fingernail.study.setting_choice import held_out_agreement, markdown_table, read_results


def read_runs(paths: str) -> pd.DataFrame:
    """The rows of one or more ``results.csv`` (comma-separated paths)."""
    tables = []
    for path in paths.split(","):
        p = Path(path)
        if not p.is_file():
            raise SystemExit(f"{p}: no such results file (written by choose_registration_settings.py)")
        tables.append(read_results(p))
    return pd.concat(tables, ignore_index=True)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="The registration settings chosen on one run by measures a lab has, "
                                "checked against truth on runs of other seeds.")
    p.add_argument("--choice", required=True, help="results.csv of the run the choice is made on (comma-separated "
                   "for several)")
    p.add_argument("--check", action="append", required=True, metavar="NAME=FILE[,FILE…]",
                   help="a check run: its name and results.csv (repeatable; at least three seeds are customary)")
    p.add_argument("--out", required=True, help="Markdown file to write (a CSV beside it)")
    a = p.parse_args(argv)
    checks = {}
    for item in a.check:
        name, sep, files = item.partition("=")
        if not sep:
            p.error(f"--check expects NAME=FILE, got {item!r}")
        checks[name.strip()] = read_runs(files)
    table = held_out_agreement(read_runs(a.choice), checks)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    from fingernail.io.atomic import write_csv, write_text

    write_csv(out.with_suffix(".csv"), table)
    write_text(out, markdown_table(table, digits=2))
    print(table.to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
