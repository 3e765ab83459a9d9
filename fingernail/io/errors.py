"""The one exception family of the data contract, and the helpers that turn a reader's
failure on damaged bytes into it."""

from __future__ import annotations

import json
import re
import sys
from os import PathLike
from pathlib import Path

# every character str.splitlines() breaks at: a message holding one of them would print as
# several lines, and a data error must stay the single line the workflow logs
_LINE_BREAKS = re.compile("[\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029]+")
_MAX_REASON = 200
"""Characters kept of a library's own error text (some quote whole rows or buffers)."""


def one_line(text: str) -> str:
    """``text`` with every line break replaced by one space."""
    return _LINE_BREAKS.sub(" ", text)


def shown(value: str, limit: int = 40) -> str:
    """``repr(value)``, shortened to about ``limit`` characters: a damaged file may hold a
    "value" of thousands of characters, and the message quoting it must stay readable."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit - 1]}…' ({len(value)} characters)"


class DataError(Exception):
    """Bad input data: the message names the file (and line or image) and what is wrong.

    The message is always one line (line breaks in the parts are replaced by spaces), so
    that the workflow can report it as the single line ``file[, line N | , image I]: problem``.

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
        super().__init__(one_line(f"{where}: {problem}"))

    def __reduce__(self):
        # rebuilt from its parts, so that it crosses a process pool (an error in a worker
        # reaches the parent as the same one-line DataError, not as a broken pool)
        return (_rebuild, (type(self), self.path, self.problem, self.line, self.image))


def _rebuild(cls: type, path: str | None, problem: str, line: int | None, image: str | int | None) -> DataError:
    return cls(path, problem, line=line, image=image)


class CodecError(DataError):
    """A force cannot be encoded in, or decoded from, pixel (1,1)."""


def failure_reason(exc: BaseException) -> str:
    """A short, one-line account of why a library could not read a file.

    OpenCV's errors carry the failed check apart from their source location, an ``OSError``
    its ``strerror``; anything else is its (shortened) text, or its type if it has none.
    """
    err = getattr(exc, "err", None)
    if type(exc).__module__.startswith("cv2") and isinstance(err, str) and err:
        text = f"OpenCV: {err}"        # cv2.error, without importing OpenCV here
    elif isinstance(exc, OSError) and exc.strerror:
        text = exc.strerror
    else:
        text = str(exc).strip() or type(exc).__name__
    text = one_line(text).strip()
    return text if len(text) <= _MAX_REASON else text[:_MAX_REASON - 1] + "…"


def unreadable(path: str | PathLike[str], what: str, exc: BaseException) -> DataError:
    """The :class:`DataError` for a library's failure ``exc`` on ``path``: ``what (reason)``.

    Call sites wrap only the library call that parses the file's bytes, so that a failure
    there is reported as bad data while a bug in the code around it keeps its traceback.
    """
    return DataError(path, f"{what} ({failure_reason(exc)})")


def read_file_bytes(path: str | PathLike[str], what: str) -> bytes:
    """The bytes of ``path``; DataError naming the file if it is missing or cannot be read.

    ``what`` names the file in the messages (e.g. "session.json", "image file").
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, f"{what} is missing")
    try:
        return p.read_bytes()
    except OSError as exc:
        raise unreadable(p, f"{what} cannot be read", exc) from None


class _RepeatedKey(Exception):
    """A JSON object names one key twice (raised out of json's object hook)."""


def _unique_keys(pairs: list[tuple[str, object]]) -> dict:
    # json keeps the last of repeated keys silently; a repeated key means two writers or an
    # edit gone wrong, and which value was meant cannot be known
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise _RepeatedKey(key)
        out[key] = value
    return out


def read_json_object(path: str | PathLike[str], what: str) -> dict:
    """Read a JSON file whose top level is an object; DataError naming the file otherwise.

    ``what`` names the file in the "missing" message (e.g. "session.json"). Besides syntax
    errors and non-UTF-8 bytes, a key repeated in one object, numbers too long to convert
    and nesting too deep for the parser are reported as bad data.
    """
    p = Path(path)
    data = read_file_bytes(p, what)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise DataError(p, f"not UTF-8 text (byte 0x{data[exc.start]:02x})", line=line) from None
    try:
        raw = json.loads(text, object_pairs_hook=_unique_keys)
    except json.JSONDecodeError as exc:
        raise DataError(p, f"not valid JSON ({exc.msg})", line=exc.lineno) from None
    except _RepeatedKey as exc:
        raise DataError(p, f"key {exc.args[0]!r} appears twice in one object") from None
    except RecursionError:
        raise DataError(p, "not valid JSON (nested too deeply)") from None
    except ValueError as exc:
        # the only other ValueError of json.loads: an integer literal longer than Python
        # converts; its text would advise changing the interpreter's limit
        if "digits" in str(exc):
            raise DataError(p, f"not valid JSON (a number has more than {sys.get_int_max_str_digits()} "
                            "digits)") from None
        raise unreadable(p, "not valid JSON", exc) from None
    if not isinstance(raw, dict):
        raise DataError(p, "top level must be a JSON object")
    return raw
