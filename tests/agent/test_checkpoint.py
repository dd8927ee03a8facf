"""Checkpoint integrity: content digests, refused weights, shipped-policy hashes (issue 11)."""

import pytest
import torch

from quietsky.agent.checkpoint import (
    CheckpointError,
    content_digest,
    load_checkpoint,
    save_checkpoint,
)
from quietsky.agent.policy import load_policy


def test_digest_covers_every_value():
    a = {"w": torch.zeros(3), "n": 1, "s": "x", "l": [1.0, None]}
    b = {"w": torch.zeros(3), "n": 1, "s": "x", "l": [1.0, None]}
    assert content_digest(a) == content_digest(b)
    for change in (
        {"w": torch.tensor([0.0, 0.0, 1e-30])},
        {"w": torch.zeros(3, dtype=torch.float64)},
        {"n": 2},
        {"l": [1.0, 0]},
    ):
        assert content_digest({**a, **change}) != content_digest(a), change


def test_flipped_bytes_are_refused(tiny_checkpoint, tmp_path):
    data = bytearray(tiny_checkpoint.read_bytes())
    ck = load_checkpoint(tiny_checkpoint)  # the original loads and verifies
    assert ck["kind"] == "policy"
    # flip bytes inside the largest tensor's storage (a zip member named .../data/N)
    name = max((k for k, v in ck["model"].items()), key=lambda k: ck["model"][k].numel())
    raw = ck["model"][name].numpy().tobytes()
    at = bytes(data).find(raw[:64])
    assert at > 0
    for k in range(64):
        data[at + 8 + k] ^= 0xFF
    bad = tmp_path / "flipped.pt"
    bad.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="does not match its recorded SHA-256"):
        load_checkpoint(bad)


@pytest.mark.parametrize("value,match", [(1.7e38, "reaches"), (float("nan"), "non-finite")])
def test_absurd_weights_are_refused(tiny_checkpoint, tmp_path, value, match):
    ck = load_checkpoint(tiny_checkpoint)
    name = next(iter(ck["model"]))
    ck["model"][name] = ck["model"][name].clone()
    ck["model"][name].view(-1)[0] = value
    p = tmp_path / "absurd.pt"
    save_checkpoint(p, {k: v for k, v in ck.items() if k != "format"})  # a valid digest
    with pytest.raises(CheckpointError, match=match):
        load_policy(p)


def test_shipped_policies_are_checked_against_their_index(monkeypatch, tmp_path):
    import json
    import shutil
    from importlib import resources

    import quietsky.pretrained as P
    from quietsky.errors import IntegrityError

    src = resources.files("quietsky.pretrained")
    fake = tmp_path / "pretrained"
    shutil.copytree(str(src), fake, ignore=shutil.ignore_patterns("__pycache__"))
    idx = json.loads((fake / "index.json").read_text())
    assert all(len(e["sha256"]) == 64 for e in idx["policies"].values())
    target = fake / idx["policies"]["0"]["file"]
    data = bytearray(target.read_bytes())
    data[len(data) // 2] ^= 0x01
    target.write_bytes(bytes(data))
    monkeypatch.setattr(P.resources, "files", lambda pkg: fake)
    with pytest.raises(IntegrityError, match="does not match the SHA-256 its index records"):
        P.resolve("pretrained:rho=0")
    assert P.resolve("pretrained:rho=0.5").exists()  # the others are intact
