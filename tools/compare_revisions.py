"""Are two revisions' results bit-identical? Episodes of every baseline and shipped policy, and a
short training run's weights, with each revision's source.

    python tools/compare_revisions.py e85f800 HEAD

Each revision is checked out into a temporary ``git worktree`` and run with this interpreter
(its installed dependencies) and ``PYTHONPATH`` set to the worktree's ``src``: ``quietsky
simulate --policy P --episodes 2 --num-envs 2 --seed 7`` for every policy below (the SHA-256 of
its ``episodes.csv``) and ``quietsky train --rho 0.5 --updates 3 --seed 1`` (a SHA-256 over the
sorted tensors of ``last.pt``'s model). Prints one row per output and exits 1 if any differs.
A refactoring that promises "behaviour unchanged" shows it with this (and ``tools/fingerprint.py``).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
from pathlib import Path

POLICIES = (
    "hold-lowest",
    "always-climb",
    "random",
    "layer-by-route",
    "climb-avoid",
    "pretrained:rho=0",
    "pretrained:rho=0.2",
    "pretrained:rho=1",
    "pretrained:conditioned",
)
CLI = "import sys; from quietsky.cli import main; sys.exit(main())"


def _quietsky(src: Path, args: list[str]) -> None:
    env = dict(os.environ, PYTHONPATH=str(src))
    run = subprocess.run(
        [sys.executable, "-c", CLI, *args, "--quiet"], env=env, capture_output=True, text=True
    )
    if run.returncode:
        raise SystemExit(f"quietsky {' '.join(args)} failed with {src}:\n{run.stderr[-2000:]}")


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _weights_sha(path: Path) -> str:
    import torch

    state = torch.load(path, map_location="cpu", weights_only=False)["model"]
    h = hashlib.sha256()
    for name in sorted(state):
        h.update(name.encode())
        h.update(state[name].numpy().tobytes())
    return h.hexdigest()[:16]


def digests(src: Path, out: Path) -> dict[str, str]:
    """Output name -> digest, for the source tree ``src`` (outputs written under ``out``)."""
    found = {}
    for policy in POLICIES:
        d = out / policy.replace(":", "_").replace("=", "_")
        _quietsky(src, ["simulate", "--policy", policy, "--episodes", "2", "--num-envs", "2",
                        "--seed", "7", "--out", str(d)])  # fmt: skip
        found[f"simulate {policy}: episodes.csv"] = _sha(d / "episodes.csv")
    d = out / "train"
    _quietsky(src, ["train", "--rho", "0.5", "--updates", "3", "--seed", "1", "--out", str(d)])
    found["train --rho 0.5 --updates 3 --seed 1: weights"] = _weights_sha(d / "last.pt")
    return found


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", help="git revision (the baseline)")
    p.add_argument("after", help="git revision (the change)")
    args = p.parse_args()
    repo = Path(__file__).resolve().parents[1]
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for k, rev in enumerate((args.before, args.after)):
            tree = Path(tmp) / f"tree{k}"
            subprocess.run(["git", "-C", str(repo), "worktree", "add", "--detach", "-q",
                            str(tree), rev], check=True)  # fmt: skip
            try:
                results.append(digests(tree / "src", Path(tmp) / f"out{k}"))
            finally:
                subprocess.run(["git", "-C", str(repo), "worktree", "remove", "--force",
                                str(tree)], check=True)  # fmt: skip
    before, after = results
    width = max(map(len, before))
    print(f"{'output':<{width}}  {args.before:<16}  {args.after:<16}  same")
    for name, digest in before.items():
        same = "yes" if after[name] == digest else "NO"
        print(f"{name:<{width}}  {digest:<16}  {after[name]:<16}  {same}")
    differ = sum(after[n] != d for n, d in before.items())
    print(f"{len(before) - differ} of {len(before)} identical")
    return 1 if differ else 0


if __name__ == "__main__":
    raise SystemExit(main())
