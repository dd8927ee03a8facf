"""quietsky: quiet and safe Urban Air Mobility traffic management with multi-agent RL."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("quietsky")
except PackageNotFoundError:  # running from a source tree without an install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]

from quietsky.registry import register_with_gymnasium as _register

_register()  # gymnasium.make("quietsky/SouthAustin-v2") works after `import quietsky`
