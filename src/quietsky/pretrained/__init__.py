"""Pretrained policies shipped with the package: ``pretrained:rho=0.3`` and friends.

``index.json`` records, for each file, the sweep that produced it (configuration, seed,
update of the best evaluation) and its evaluation on the sweep's evaluation seeds, so a fresh
install can check that it reproduces them, and the SHA-256 of each file, which
:func:`resolve` verifies before a shipped policy is used.
"""

from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path

from quietsky.errors import ConfigError, IntegrityError


def index() -> dict:
    """The shipped ``index.json`` (``{"policies": {}}`` when the package has none)."""
    ref = resources.files("quietsky.pretrained") / "index.json"
    return json.loads(ref.read_text()) if ref.is_file() else {"policies": {}}


def available() -> list[float]:
    """The rho values of the shipped per-rho policies, ascending."""
    return sorted(float(k) for k in index()["policies"])


def resolve(spec: str) -> Path:
    """``pretrained:rho=0.3`` (or ``pretrained:conditioned``, the rho-conditioned policy) ->
    the path of the shipped checkpoint."""
    body = spec.split(":", 1)[1] if spec.startswith("pretrained:") else spec
    if body == "conditioned":
        entry = index().get("conditioned")
        if entry is None:
            raise ConfigError(f"{spec!r}: no rho-conditioned policy in this installation")
        return _verified(entry)
    key, _, value = body.partition("=")
    have = available()
    if key != "rho" or not value:
        raise ConfigError(
            f"{spec!r}: expected pretrained:rho=R with R one of "
            f"{', '.join(f'{r:g}' for r in have) or '(none shipped)'}, or pretrained:conditioned"
        )
    try:
        rho = float(value)
    except ValueError:
        raise ConfigError(f"{spec!r}: rho must be a number") from None
    entry = next((v for k, v in index()["policies"].items() if abs(float(k) - rho) < 1e-9), None)
    if entry is None:
        raise ConfigError(
            f"{spec!r}: no pretrained policy for rho = {rho:g}; shipped: "
            f"{', '.join(f'{r:g}' for r in have) or 'none'}"
        )
    return _verified(entry)


def _verified(entry: dict) -> Path:
    path = Path(str(resources.files("quietsky.pretrained") / entry["file"]))
    want = entry.get("sha256")
    if want is not None and hashlib.sha256(path.read_bytes()).hexdigest() != want:
        raise IntegrityError(
            f"{path}: the shipped policy does not match the SHA-256 its index records; the "
            "installation is damaged (reinstall quietsky)"
        )
    return path
