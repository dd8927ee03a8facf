"""Atomic file output: results are either complete on disk or absent, never half-written.

JSON files are strict JSON: a non-finite number (e.g. the mean of no values, or the minimum
separation of an episode without pairs) is written as one of the strings ``"NaN"``,
``"Infinity"``, ``"-Infinity"`` (which ``float()`` reads back exactly), never as the bare
``NaN`` that JSON parsers other than Python's reject. :func:`read_number` undoes it.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # what open() would give a new file


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same directory and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _MODE)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` as UTF-8 to ``path`` atomically (:func:`atomic_write_bytes`); returns the
    path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as strict JSON (:func:`json_text`) to ``path`` atomically; returns the path."""
    return atomic_write_text(path, json_text(obj))


def json_text(obj: Any) -> str:
    """Strict JSON (non-finite numbers as strings), keys sorted, two-space indent."""
    return json.dumps(finite_json(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"


def read_json_file(path: str | os.PathLike, what: str, keys: Sequence[str] = ()) -> Any:
    """The JSON object in ``path`` (``what`` it is, for messages), with ``keys`` present; a
    missing, unreadable or malformed file is a :class:`~quietsky.errors.DataError` naming it."""
    from quietsky.errors import DataError

    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise DataError(f"{p}: no such file (the {what})") from None
    except (OSError, UnicodeDecodeError) as e:
        why = getattr(e, "strerror", None) or str(e)
        raise DataError(f"{p}: cannot read the {what}: {why}") from None
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise DataError(
            f"{p}, line {e.lineno}: the {what} is not valid JSON ({e.msg}); it was damaged or "
            "edited"
        ) from None
    if keys:
        miss = [k for k in keys if not isinstance(obj, dict) or k not in obj]
        if miss:
            raise DataError(
                f"{p}: the {what} lacks {', '.join(repr(k) for k in miss)}; it was damaged or "
                "edited"
            )
    return obj


NON_FINITE = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def read_number(v: Any) -> Any:
    """A value read from our JSON: the non-finite strings back to floats, others as they are."""
    return NON_FINITE.get(v, v) if isinstance(v, str) else v


def finite_json(o: Any) -> Any:
    """``o`` with numpy values made plain and every non-finite float written as a string."""
    if isinstance(o, float):
        if math.isfinite(o):
            return o
        return "NaN" if math.isnan(o) else ("Infinity" if o > 0 else "-Infinity")
    if isinstance(o, Mapping):
        return {str(k) if not isinstance(k, str) else k: finite_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [finite_json(v) for v in o]
    if isinstance(o, (str, int, bool)) or o is None:
        return o
    if is_dataclass(o) and not isinstance(o, type):
        return finite_json(asdict(o))
    return finite_json(_json_default(o))


def atomic_write_csv(
    path: str | os.PathLike, rows: Iterable[Mapping[str, Any]], fieldnames: Sequence[str]
) -> Path:
    """Write ``rows`` as CSV to ``path`` atomically: a header of ``fieldnames``, then each row's
    values of them (missing ones empty, floats exactly by ``repr``); returns the path."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fieldnames), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _csv_value(row.get(k)) for k in fieldnames})
    return atomic_write_text(path, buf.getvalue())


def _csv_value(v: Any) -> Any:
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    if hasattr(v, "item"):  # numpy scalar
        return _csv_value(v.item())
    return v


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):  # numpy arrays and scalars
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()
