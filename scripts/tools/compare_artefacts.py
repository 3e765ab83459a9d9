"""Fingerprint a run's artefacts and compare two runs: are they the same bytes, or the same content?

Two runs of the same configuration on the same machine give the same bytes (tests/test_reliability.py);
across machines, ``sums RUN_DIR`` prints every file's SHA-256 for ``sha256sum -c`` there.

Used to check that a refactoring changes the structure and not the results: run the same
config before and after, then

    python scripts/tools/compare_artefacts.py manifest RUN_DIR -o before.json
    python scripts/tools/compare_artefacts.py compare before.json RUN_DIR_AFTER

Every file under ``RUN_DIR/results`` and ``RUN_DIR/data`` gets two fingerprints: the SHA-256
of its bytes, and of its *content* — the decoded pixels of a PNG, the arrays of an NPZ, the
columns (in any order) and the stored summary of a Parquet file, the columns of a CSV, the
bytes of anything else. ``compare`` lists files missing on either side, files whose content
differs, and files whose bytes differ with equal content; it exits 1 if any file is missing
or differs in content, else 0.

A renamed artefact or column is compared under its new name with ``--rename OLD=NEW``
(repeatable, applied in order as substring replacements to the first run's paths, column
names and summary keys); the first run must then be a run directory, not a manifest.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import sys
from collections.abc import Sequence
from pathlib import Path

ROOTS = ("results", "data")
SUMMARY_KEY = b"fingernail.summary"


def _sha(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return h.hexdigest()


def _rename(text: str, renames: Sequence[tuple[str, str]]) -> str:
    for old, new in renames:
        text = text.replace(old, new)
    return text


def _array_parts(a) -> list[bytes]:
    import numpy as np

    a = np.ascontiguousarray(a)
    return [str(a.dtype).encode(), str(a.shape).encode(), a.tobytes()]


def _columns_hash(columns: dict[str, bytes], renames: Sequence[tuple[str, str]], extra: bytes = b"") -> str:
    named = sorted((_rename(k, renames), v) for k, v in columns.items())
    return _sha(*(p for name, value in named for p in (name.encode(), value)), extra)


def content_hash(path: Path, renames: Sequence[tuple[str, str]] = ()) -> str:
    """SHA-256 of what the file holds, independent of how it was encoded."""
    suffix = path.suffix.lower()
    if suffix == ".png":
        import cv2

        img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if img is None:
            return "unreadable-png:" + _sha(path.read_bytes())
        return _sha(*_array_parts(img))
    if suffix == ".npz":
        import numpy as np

        with np.load(path, allow_pickle=False) as z:
            return _sha(*(p for name in sorted(z.files) for p in (name.encode(), *_array_parts(z[name]))))
    if suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pq.read_table(path)
        meta = table.schema.metadata or {}
        summary = {_rename(k, renames): v for k, v in json.loads(meta.get(SUMMARY_KEY, b"{}")).items()}
        columns = {}
        for name in table.column_names:
            col = table.select([name]).replace_schema_metadata(None)
            col = col.rename_columns(["column"])
            sink = pa.BufferOutputStream()
            with pa.ipc.new_stream(sink, col.schema) as writer:
                writer.write_table(col)
            columns[name] = sink.getvalue().to_pybytes()
        return _columns_hash(columns, renames, json.dumps(summary, sort_keys=True).encode())
    if suffix == ".csv":
        rows = list(csv.reader(io.StringIO(path.read_text())))
        if not rows:
            return _sha(b"")
        return _columns_hash({name: json.dumps([r[i] for r in rows[1:]]).encode() for i, name in enumerate(rows[0])},
                             renames)
    return _sha(path.read_bytes())


def manifest(run_dir: Path, renames: Sequence[tuple[str, str]] = ()) -> dict[str, dict[str, str]]:
    """``{relative path: {"bytes": sha, "content": sha}}`` of every artefact of a run; ``bytes``
    is the file's plain SHA-256 (what ``sha256sum`` prints)."""
    out = {}
    for root in ROOTS:
        base = run_dir / root
        for p in sorted(base.rglob("*")) if base.is_dir() else []:
            if p.is_file() and not p.name.startswith("."):
                key = _rename(p.relative_to(run_dir).as_posix(), renames)
                data = p.read_bytes()
                out[key] = {"bytes": hashlib.sha256(data).hexdigest(), "content": content_hash(p, renames)}
    return out


def _load(source: str, renames: Sequence[tuple[str, str]] = ()) -> dict[str, dict[str, str]]:
    p = Path(source)
    if p.is_file():
        if renames:
            raise SystemExit(f"--rename needs the first run's directory, not the manifest {p}")
        return json.loads(p.read_text())
    return manifest(p, renames)


def compare(a: dict, b: dict) -> tuple[list[str], list[str]]:
    """Report lines, and the lines that make the runs differ (missing files, other content)."""
    only_a = sorted(set(a) - set(b))
    only_b = sorted(set(b) - set(a))
    common = sorted(set(a) & set(b))
    content = [k for k in common if a[k]["content"] != b[k]["content"]]
    encoding = [k for k in common if a[k]["content"] == b[k]["content"] and a[k]["bytes"] != b[k]["bytes"]]
    bad = [f"only in the first run: {k}" for k in only_a] + [f"only in the second run: {k}" for k in only_b]
    bad += [f"content differs: {k}" for k in content]
    lines = bad + [f"same content, other bytes: {k}" for k in encoding]
    lines.append(f"{len(common)} files in both runs: {len(common) - len(content) - len(encoding)} byte-identical, "
                 f"{len(encoding)} with the same content in other bytes, {len(content)} with other content; "
                 f"{len(only_a)} only in the first, {len(only_b)} only in the second")
    return lines, bad


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Fingerprint the artefacts of a run (results/ and data/) and "
                                            "compare two runs by bytes and by content.")
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("manifest", help="write the fingerprints of a run directory as JSON")
    m.add_argument("run_dir", type=Path, help="directory holding results/ and data/")
    m.add_argument("-o", "--out", type=Path, help="JSON file to write (default: standard output)")
    h = sub.add_parser("sums", help="print the SHA-256 of every artefact in sha256sum's format "
                                    "(check another machine's run with `sha256sum -c` in its run directory)")
    h.add_argument("run_dir", type=Path, help="directory holding results/ and data/")
    c = sub.add_parser("compare", help="compare two runs (each a run directory or a manifest JSON)")
    c.add_argument("first")
    c.add_argument("second")
    c.add_argument("--rename", action="append", default=[], metavar="OLD=NEW",
                   help="compare the first run's OLD (path part, column or summary key) as NEW; repeatable")
    args = p.parse_args(argv)
    if args.command == "manifest":
        text = json.dumps(manifest(args.run_dir), indent=1, sort_keys=True)
        if args.out:
            args.out.write_text(text + "\n")
        else:
            print(text)
        return 0
    if args.command == "sums":
        for root in ROOTS:
            base = args.run_dir / root
            for f in sorted(base.rglob("*")) if base.is_dir() else []:
                if f.is_file() and not f.name.startswith("."):
                    print(f"{hashlib.sha256(f.read_bytes()).hexdigest()}  {f.relative_to(args.run_dir).as_posix()}")
        return 0
    renames = [tuple(r.split("=", 1)) for r in args.rename]
    if any(len(r) != 2 for r in renames):
        p.error("--rename takes OLD=NEW")
    lines, bad = compare(_load(args.first, renames), _load(args.second))
    print("\n".join(lines))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
