"""Checkpoints: written atomically, loaded safely.

A checkpoint is one ``torch.save`` file holding only tensors, numbers, strings, lists and dicts:
``format``, ``kind`` (``"train"``), the model, env and PPO configurations, the model and
optimizer state dicts, the RNG states, training progress, and (for resumable checkpoints) the
full env state. Loading uses ``torch.load(weights_only=True)``, which refuses anything that
would execute code, so a checkpoint from elsewhere cannot run code on this machine. Files are
written to a temporary file in the same directory and renamed, so a crash never leaves a
half-written checkpoint behind.

Integrity: every checkpoint carries ``sha256``, a digest of its whole content (every tensor's
dtype, shape and bytes, every other value, in key order: :func:`content_digest`), and loading
recomputes it, so flipped bytes are refused rather than evaluated. (Checkpoints written before
the digest existed load without that check.) Policies are also refused when a weight is not
finite or larger in magnitude than :data:`WEIGHT_LIMIT` (:func:`check_weights`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import pickle
import struct
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from quietsky.errors import ConfigError, QuietskyError
from quietsky.io import atomic_write_bytes

if TYPE_CHECKING:
    from quietsky.agent.config import TrainConfig

FORMAT = "quietsky-checkpoint/1"
#: Largest weight magnitude a policy may hold; trained D2MAV-A weights stay below ~10.
WEIGHT_LIMIT = 1.0e4


class CheckpointError(QuietskyError, RuntimeError):
    """A checkpoint is missing, unreadable, of another format or does not fit the run."""


def content_digest(obj: Any) -> str:
    """SHA-256 of a checkpoint's content: tensors by dtype, shape and bytes, other values by
    type and value, dicts in sorted key order."""
    h = hashlib.sha256()
    _digest(obj, h)
    return h.hexdigest()


def _digest(o: Any, h) -> None:
    if isinstance(o, dict):
        h.update(b"d%d" % len(o))
        for k in sorted(o, key=str):
            _digest(str(k), h)
            _digest(o[k], h)
    elif isinstance(o, (list, tuple)):
        h.update(b"l%d" % len(o))
        for v in o:
            _digest(v, h)
    elif isinstance(o, torch.Tensor):
        t = o.detach().cpu().contiguous().reshape(-1)
        h.update(f"t{t.dtype}{tuple(o.shape)}".encode())
        h.update(t.view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    elif isinstance(o, bool) or o is None:
        h.update(repr(o).encode())
    elif isinstance(o, int):
        h.update(b"i" + str(o).encode())
    elif isinstance(o, float):
        h.update(b"f" + struct.pack("<d", o))
    elif isinstance(o, str):
        b = o.encode()
        h.update(b"s%d:" % len(b) + b)
    elif isinstance(o, bytes):
        h.update(b"b%d:" % len(o) + o)
    else:
        h.update(f"?{type(o).__name__}:{o!r}".encode())


def save_checkpoint(path: str | Path, payload: dict[str, Any]) -> Path:
    """Write ``payload`` atomically as a checkpoint of :data:`FORMAT` with its ``sha256`` content
    digest (one in ``payload`` is replaced); returns the path."""
    body = {"format": FORMAT, **{k: v for k, v in payload.items() if k != "sha256"}}
    buf = io.BytesIO()
    torch.save({**body, "sha256": content_digest(body)}, buf)
    return atomic_write_bytes(path, buf.getvalue())


def check_weights(state: dict[str, torch.Tensor], where: str) -> None:
    """Refuse a model state with a non-finite weight or one beyond :data:`WEIGHT_LIMIT`."""
    for name, t in state.items():
        if not torch.is_floating_point(t) or not t.numel():
            continue
        if not bool(torch.isfinite(t).all()):
            raise CheckpointError(f"{where}: weight {name!r} holds non-finite values; refused")
        big = float(t.abs().max())
        if big > WEIGHT_LIMIT:
            raise CheckpointError(
                f"{where}: weight {name!r} reaches |w| = {big:.3g}, beyond {WEIGHT_LIMIT:g} "
                "(no trained policy comes close); the file is corrupt or not a policy"
            )


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint at ``path`` (``torch.load(weights_only=True)``), its format and SHA-256 digest
    checked and the digest dropped; a :class:`CheckpointError` when it is missing, unreadable, of
    another format or damaged."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except (
        pickle.UnpicklingError,
        RuntimeError,
        EOFError,
        zipfile.BadZipFile,
        ValueError,
        OSError,
        KeyError,
        AttributeError,
        TypeError,
    ) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise CheckpointError(
            f"{path}: not a readable quietsky checkpoint (corrupt, truncated, or not created by "
            f"quietsky; only plain tensors and data are accepted): {msg}"
        ) from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise CheckpointError(f"{path}: expected format {FORMAT!r}, found {found!r}")
    recorded = data.pop("sha256", None)
    if recorded is not None and recorded != content_digest(data):
        raise CheckpointError(
            f"{path}: content does not match its recorded SHA-256 (the file was damaged or "
            "edited after it was written); refused"
        )
    return data


# -- numpy <-> tensor for env state and RNG state (weights_only forbids numpy objects) ----------


def arrays_to_tensors(arrays: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """The arrays as tensors of the same dtype and shape (0-d ones included), for a checkpoint."""
    # ascontiguousarray makes 0-d arrays 1-d; keep the shape
    return {
        k: torch.from_numpy(np.ascontiguousarray(v).reshape(np.shape(v))) for k, v in arrays.items()
    }


def tensors_to_arrays(tensors: dict[str, torch.Tensor]) -> dict[str, np.ndarray]:
    """The inverse of :func:`arrays_to_tensors`: the (CPU) tensors as numpy arrays sharing their
    memory."""
    return {k: v.numpy() for k, v in tensors.items()}


def rng_state(rng: np.random.Generator) -> Mapping[str, Any]:
    """The generator's bit-generator state (plain ints and strings, so it fits a checkpoint)."""
    return rng.bit_generator.state  # plain ints and strings


def set_rng_state(rng: np.random.Generator, state: dict) -> None:
    """Restore a state of :func:`rng_state` into ``rng``, in place."""
    rng.bit_generator.state = state


# -- snapshots and resuming ----------------------------------------------------------------------
def check_snapshot_every(snapshot_every: int | None, eval_every: int) -> None:
    """Refuse (:class:`ConfigError`) a ``snapshot_every`` (updates) that is neither ``None`` nor a
    positive multiple of the preset's ``eval_every``."""
    if snapshot_every is None:
        return
    ok = isinstance(snapshot_every, int) and not isinstance(snapshot_every, bool)
    if not ok or snapshot_every < 1 or snapshot_every % eval_every:
        raise ConfigError(
            f"snapshot_every must be a positive multiple of the preset's eval_every "
            f"({eval_every}), got {snapshot_every!r}"
        )


def snapshot_path(out: Path, update: int) -> Path:
    """Where the snapshot of ``best.pt`` at update ``update`` goes:
    ``out/snapshots/best-uNNNNNN.pt``."""
    return Path(out) / "snapshots" / f"best-u{update:06d}.pt"


def snapshot(out: Path, update: int) -> None:
    """Copy ``out/best.pt``, when there is one yet, atomically to :func:`snapshot_path` of
    ``update``."""
    best = out / "best.pt"
    if best.exists():
        atomic_write_bytes(snapshot_path(out, update), best.read_bytes())


def check_resume(
    ck: dict, cfg: TrainConfig, path: Path, scenario_sha: str, allow_scenario_change: bool
) -> None:
    """Refuse (:class:`CheckpointError`) to resume from ``ck`` unless it is a train checkpoint of
    the same scenario content (``scenario_sha``; waived by ``allow_scenario_change``) and of the
    configuration ``cfg``; the message lists the env, PPO and seed differences."""
    if ck.get("kind") != "train":
        raise CheckpointError(f"{path}: a {ck.get('kind')!r} checkpoint cannot be resumed")
    saved_sha = ck.get("scenario_sha256")
    if saved_sha is not None and saved_sha != scenario_sha and not allow_scenario_change:
        raise CheckpointError(
            f"{path}: the scenario {cfg.env.scenario!r} changed since this run was checkpointed "
            f"(content SHA-256 {saved_sha[:12]}... then, {scenario_sha[:12]}... now); resuming "
            "would mix two scenarios in one policy. Restore the scenario, train into another "
            "--out, or pass --allow-scenario-change"
        )
    from quietsky.agent.config import TrainConfig

    saved = TrainConfig.from_dict(ck["config"])
    if saved != cfg:
        diff = [
            f"{part}.{k}: checkpoint {a!r}, now {b!r}"
            for part in ("env", "ppo")
            for k, a in dataclasses.asdict(getattr(saved, part)).items()
            if (b := dataclasses.asdict(getattr(cfg, part))[k]) != a
        ]
        if saved.seed != cfg.seed:
            diff.append(f"seed: checkpoint {saved.seed}, now {cfg.seed}")
        raise CheckpointError(
            f"{path}: the run's configuration differs from the checkpoint's ({'; '.join(diff)}); "
            "resume with the same arguments or use another --out"
        )
