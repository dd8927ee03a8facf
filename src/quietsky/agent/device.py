"""The torch device of a run, checked before any work starts."""

from __future__ import annotations

from quietsky.errors import ConfigError


def check_device(device: str):
    """``torch.device(device)`` if this machine has it, else a :class:`ConfigError` that says
    what exists (``cpu``; ``cuda``/``cuda:N`` when torch sees N GPUs)."""
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise ConfigError(
            f"--device {device!r} is not a torch device; expected cpu, cuda or cuda:N"
        ) from None
    if dev.type == "cpu":
        return dev
    if dev.type != "cuda":
        raise ConfigError(f"--device {device!r}: only cpu and cuda devices are supported")
    n = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if n == 0:
        raise ConfigError(f"--device {device!r} asked for, but torch sees no CUDA GPU here")
    if dev.index is not None and dev.index >= n:
        raise ConfigError(f"--device {device!r}: torch sees {n} GPU(s), cuda:0 to cuda:{n - 1}")
    return dev
