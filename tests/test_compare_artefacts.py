"""scripts/tools/compare_artefacts.py: same bytes, same content, renamed artefacts, real differences."""

import importlib.util
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from fingernail.io.atomic import write_csv, write_npz, write_parquet
from fingernail.io.images import write_image

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("compare_artefacts", REPO / "scripts" / "tools" / "compare_artefacts.py")
tool = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(tool)


def _run(root: Path, model="fixed_crop", pixel=7) -> Path:
    table = pd.DataFrame({"image": [1, 2], f"{model}_rms_N": [0.1, 0.2]})
    write_parquet(root / "results" / "S01" / model / "v.parquet", table, summary={f"{model}_rms_overall_N": 0.15})
    write_csv(root / "results" / "study" / "summary.csv", table)
    write_npz(root / "results" / "S01" / "t.npz", a=np.arange(3.0))
    img = np.full((4, 5, 3), pixel, np.uint8)
    write_image(root / "data" / "raw" / "000001.png", img)
    return root


def test_identical_runs_and_reencoded_images(tmp_path):
    a, b = _run(tmp_path / "a"), _run(tmp_path / "b")
    lines, bad = tool.compare(tool.manifest(a), tool.manifest(b))
    assert not bad and "4 byte-identical" in lines[-1]
    # the same pixels in another PNG encoding: same content, other bytes
    cv2.imwrite(str(b / "data" / "raw" / "000001.png"), np.full((4, 5, 3), 7, np.uint8))
    lines, bad = tool.compare(tool.manifest(a), tool.manifest(b))
    assert not bad and lines[0] == "same content, other bytes: data/raw/000001.png"


def test_renamed_artefacts_compare_under_their_new_names(tmp_path):
    old, new = _run(tmp_path / "old", model="baseline"), _run(tmp_path / "new", model="fixed_crop")
    _, bad = tool.compare(tool.manifest(old), tool.manifest(new))
    assert "only in the first run: results/S01/baseline/v.parquet" in bad
    assert "content differs: results/study/summary.csv" in bad
    lines, bad = tool.compare(tool.manifest(old, [("baseline", "fixed_crop")]), tool.manifest(new))
    assert not bad, lines


def test_a_changed_value_is_a_difference_and_the_cli_says_so(tmp_path, capsys):
    a, b = _run(tmp_path / "a"), _run(tmp_path / "b", pixel=8)
    assert tool.main(["manifest", str(a), "-o", str(tmp_path / "a.json")]) == 0
    assert tool.main(["compare", str(tmp_path / "a.json"), str(b)]) == 1
    assert "content differs: data/raw/000001.png" in capsys.readouterr().out
