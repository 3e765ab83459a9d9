"""The one exception family of the data contract."""

from __future__ import annotations

from os import PathLike


class DataError(Exception):
    """Bad input data: the message names the file (and line or image) and what is wrong.

    Parameters
    ----------
    path
        The offending file or directory.
    problem
        What is wrong, in words a user can act on.
    line
        1-based line number in a text file, when known.
    image
        Image file name or number, when the problem is one image of a session.
    """

    def __init__(
        self,
        path: str | PathLike[str] | None,
        problem: str,
        *,
        line: int | None = None,
        image: str | int | None = None,
    ) -> None:
        self.path = None if path is None else str(path)
        self.problem = problem
        self.line = line
        self.image = image
        where = self.path or "<no file>"
        if line is not None:
            where += f", line {line}"
        if image is not None:
            where += f", image {image}"
        super().__init__(f"{where}: {problem}")


class CodecError(DataError):
    """A force cannot be encoded in, or decoded from, pixel (1,1)."""


def read_json_object(path: str | PathLike[str], what: str) -> dict:
    """Read a JSON file whose top level is an object; DataError naming the file otherwise.

    ``what`` names the file in the "missing" message (e.g. "session.json").
    """
    import json
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise DataError(p, f"{what} is missing")
    try:
        raw = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise DataError(p, f"not valid JSON ({exc.msg})", line=exc.lineno) from None
    except UnicodeDecodeError:
        raise DataError(p, "not UTF-8 text") from None
    if not isinstance(raw, dict):
        raise DataError(p, "top level must be a JSON object")
    return raw
