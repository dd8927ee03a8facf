"""Policy names to policies (quietsky.compose.policies)."""

import pytest

from quietsky.compose import resolve_policy


def test_unknown_policy(sa_net):
    with pytest.raises(ValueError, match="unknown policy 'fly-low'"):
        resolve_policy("fly-low", sa_net)
