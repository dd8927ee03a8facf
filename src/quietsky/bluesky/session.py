"""One headless, in-process BlueSky (``bluesky-simulator`` 1.1.1) per process.

BlueSky keeps its traffic, clock, command stack and navigation data in process globals, so a
second simulation in the same process would silently share them (spec section 10). This module
owns the single instance: :func:`session` initialises it once (mode ``sim``, detached, in a
private work directory whose settings file fixes the time steps) and hands it out; a session in
use cannot be taken twice.

BlueSky discards command replies in detached mode and drops unknown commands silently; the
session checks every command word against BlueSky's command table before stacking it, captures
all echoed replies, and raises :class:`BlueSkyError` on an unknown command or an error reply.
Aircraft are controlled by writing the traffic arrays directly (selected altitude, vertical
speed, CAS, VNAV off), which is what the spec recommends over stacked commands.
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from quietsky.errors import QuietskyError
from quietsky.logs import captured

_ERROR_WORDS = re.compile(r"(error|not found|unknown|invalid|usage|failed|syntax)", re.I)


class BlueSkyError(QuietskyError, RuntimeError):
    """BlueSky is missing, rejected a command, or is already in use in this process."""


def require_bluesky():
    """The ``bluesky`` module (imported with its warnings and prints captured); a
    :class:`BlueSkyError` naming the extra to install when it is missing."""
    try:
        with captured("BlueSky"):  # its import warns (RTree) and prints
            import bluesky
    except ImportError:
        raise BlueSkyError(
            "the BlueSky backend needs the optional extra: pip install 'quietsky[bluesky]' "
            "(bluesky-simulator==1.1.1 with numpy<2.4)"
        ) from None
    import bluesky

    return bluesky


class BlueSkySession:
    def __init__(self, dt_s: float) -> None:
        bs = require_bluesky()
        self.bs = bs
        self.workdir = Path(tempfile.mkdtemp(prefix="quietsky-bluesky-"))
        # BlueSky's work directory (settings, logs, ~16 MB of caches) goes when the process
        # exits, also after an error or Ctrl-C (not after kill -9)
        atexit.register(shutil.rmtree, self.workdir, ignore_errors=True)
        self.dt_s = float(dt_s)
        default = Path(bs.__file__).parent / "resources" / "default.cfg"
        text = default.read_text() if default.exists() else ""
        (self.workdir / "settings.cfg").write_text(
            text + "\n# added by quietsky: every BlueSky clock at the simulation step\n"
            f"simdt = {self.dt_s}\nperformance_dt = {self.dt_s}\nfms_dt = {self.dt_s}\n"
            f"asas_dt = {self.dt_s}\nenabled_plugins = []\n"
        )
        cwd = os.getcwd()
        try:
            with captured("BlueSky"):  # "Creating directory ...", "Reading config ..."
                bs.init(
                    mode="sim",
                    detached=True,
                    workdir=str(self.workdir),
                    configfile=str(self.workdir / "settings.cfg"),
                )
        finally:
            os.chdir(cwd)
        from bluesky import stack
        from bluesky.stack import simstack

        self.stack = stack
        self._process = simstack.process
        self.replies: list[str] = []
        self._orig_echo = simstack.echo

        def echo(text="", flags=0, *args, **kwargs):
            self.replies.append(str(text))

        simstack.echo = echo
        stack.echo = echo
        self.commands = {k.upper() for k in stack.get_commands()}
        self.in_use = False
        self.command("DT", f"{self.dt_s:g}")
        self.step()
        self.check_replies(allow=("dt",))

    # -- commands ---------------------------------------------------------------------------------
    def command(self, word: str, *args: str, now: bool = False) -> None:
        """Stack one BlueSky command after checking it exists; it runs at the next step, or at
        once with ``now`` (nothing is left queued to hit a later aircraft of the same name)."""
        w = word.upper()
        if w not in self.commands:
            raise BlueSkyError(f"BlueSky has no command {word!r} (it would be dropped silently)")
        self.stack.stack(" ".join([w, *map(str, args)]))
        if now:
            self._process()

    def check_replies(self, allow: tuple[str, ...] = ()) -> list[str]:
        """Raise on any error reply since the last check; return and clear the replies."""
        replies, self.replies = self.replies, []
        for r in replies:
            low = r.lower()
            if _ERROR_WORDS.search(r) and not any(a in low for a in allow):
                raise BlueSkyError(f"BlueSky rejected a command: {r.strip()}")
        return replies

    def step(self) -> None:
        self.bs.sim.step()

    def reset(self) -> None:
        """Remove every aircraft (BlueSky's time keeps running; quietsky keeps its own clock)."""
        traf = self.bs.traf
        if traf.ntraf:
            traf.delete(np.arange(traf.ntraf))
        self.check_replies(allow=("deleted",))

    # -- traffic ---------------------------------------------------------------------------------
    def create(
        self, ids, lat, lon, hdg, route_lat, route_lon, alt_m, cas_mps, vs_mps, actype="EC35"
    ) -> None:
        """Create aircraft of BlueSky type ``actype`` on the ground at (lat, lon) heading
        ``hdg``, with their remaining waypoints, LNAV on, VNAV off, climbing at ``vs_mps`` to
        ``alt_m`` at ``cas_mps``; their vertical-speed envelope is set to +-``vs_mps``."""
        traf = self.bs.traf
        for k, acid in enumerate(ids):
            traf.cre(
                acid,
                actype=actype,
                aclat=float(lat[k]),
                aclon=float(lon[k]),
                achdg=float(hdg[k]),
                acalt=0.0,
                acspd=0.0,
            )
            for la, lo in zip(route_lat[k], route_lon[k]):
                self.command("ADDWPT", acid, f"{la:.8f}", f"{lo:.8f}", now=True)
        self.check_replies()
        idx = self.indices(ids)
        got = {str(t) for t in np.asarray(traf.perf.actype)[idx]}
        if got != {actype}:  # BlueSky flies an unknown type as another one, silently
            raise BlueSkyError(
                f"BlueSky {BLUESKY_VERSION} has no performance model for aircraft type "
                f"{actype!r} (it would fly it as {', '.join(sorted(got))}); use a type it "
                "knows (e.g. EC35, the reference's) or the built-in simulator"
            )
        traf.perf.vsmax[idx] = vs_mps
        traf.perf.vsmin[idx] = -vs_mps
        traf.swvnav[idx] = False
        traf.swvnavspd[idx] = False
        traf.selalt[idx] = alt_m
        traf.selvs[idx] = vs_mps
        traf.selspd[idx] = cas_mps

    def envelope(self, actype: str) -> dict:
        """BlueSky's envelope for ``actype`` (ceiling m, max speed m/s, max climb m/s), read
        from a probe aircraft that is deleted at once."""
        traf = self.bs.traf
        probe = "QSKYPROBE"
        traf.cre(probe, actype=actype, aclat=0.0, aclon=0.0, achdg=0.0, acalt=0.0, acspd=0.0)
        i = self.indices([probe])[0]
        out = {
            "type": str(np.asarray(traf.perf.actype)[i]),
            "ceiling_m": float(traf.perf.hmax[i]),
            "max_speed_mps": float(traf.perf.vmax[i]),
            "max_climb_mps": float(traf.perf.vsmax[i]),
            "rotorcraft": bool(np.asarray(traf.perf.lifttype)[i] == ROTOR_LIFTTYPE),
        }
        traf.delete(np.array([i]))
        self.check_replies(allow=("deleted",))
        return out

    def indices(self, ids) -> np.ndarray:
        index = {acid: i for i, acid in enumerate(self.bs.traf.id)}
        missing = [a for a in ids if a not in index]
        if missing:
            raise BlueSkyError(f"aircraft {missing[0]!r} is not in BlueSky")
        return np.array([index[a] for a in ids], dtype=np.int64)

    def delete(self, ids) -> None:
        if len(ids):
            self.bs.traf.delete(self.indices(ids))

    def set_altitude(self, ids, alt_m, vs_mps) -> None:
        idx = self.indices(ids)
        self.bs.traf.selalt[idx] = alt_m
        self.bs.traf.selvs[idx] = vs_mps

    def active_waypoint(self, idx: np.ndarray) -> np.ndarray:
        routes = self.bs.traf.ap.route
        return np.array([routes[i].iactwp for i in idx], dtype=np.int64)


BLUESKY_VERSION = "1.1.1"  # the release this backend is written and validated against
ROTOR_LIFTTYPE = 2  # OpenAP's lift type code of rotorcraft
# What BlueSky 1.1.1 flies whatever it is told (measured: tests/test_bluesky.py): rotorcraft
# accelerate at 3.5 m/s^2 (the perf model resets any other value each step), and every type
# changes vertical speed at 300 ft/min per s.
ROTOR_ACCEL_MPS2 = 3.5
VERTICAL_ACCEL_MPS2 = 1.524


def representable(envelope: dict, perf, top_layer_m: float, tas_top_mps: float) -> list[str]:
    """Why BlueSky cannot fly the scenario's aircraft as specified (empty: it can)."""
    t = perf.aircraft_type
    if envelope["type"] != t:
        return [
            f"BlueSky {BLUESKY_VERSION} has no performance model for aircraft type {t!r} "
            f"(it would fly it as {envelope['type']})"
        ]
    out = []
    if not envelope["rotorcraft"]:
        out.append(f"{t!r} is a fixed-wing type; the BlueSky backend flies rotorcraft")
    if envelope["ceiling_m"] < top_layer_m:
        out.append(
            f"{t!r}'s ceiling in BlueSky ({envelope['ceiling_m']:.0f} m) is below the top layer "
            f"({top_layer_m:.0f} m)"
        )
    if tas_top_mps > envelope["max_speed_mps"]:
        out.append(
            f"the cruise speed ({tas_top_mps:.1f} m/s TAS at the top layer) exceeds {t!r}'s "
            f"maximum in BlueSky ({envelope['max_speed_mps']:.1f} m/s)"
        )
    if abs(perf.vertical_accel_mps2 - VERTICAL_ACCEL_MPS2) > 1e-6:
        out.append(
            f"vertical_accel_mps2 = {perf.vertical_accel_mps2:g}: BlueSky changes vertical "
            f"speed at {VERTICAL_ACCEL_MPS2} m/s^2 for every type"
        )
    h = perf.horizontal_accel_mps2
    if envelope["rotorcraft"] and (h is None or abs(h - ROTOR_ACCEL_MPS2) > 1e-6):
        got = "instant (not set)" if h is None else f"{h:g} m/s^2"
        out.append(
            f"horizontal_accel_mps2 is {got}: BlueSky accelerates rotorcraft at "
            f"{ROTOR_ACCEL_MPS2} m/s^2"
        )
    return out


_SESSION: BlueSkySession | None = None


def session(dt_s: float) -> BlueSkySession:
    """The process's BlueSky; created on first use, reused afterwards (same time step only)."""
    global _SESSION
    if _SESSION is None:
        _SESSION = BlueSkySession(dt_s)
    elif abs(_SESSION.dt_s - dt_s) > 1e-9:
        raise BlueSkyError(
            f"this process's BlueSky runs with dt = {_SESSION.dt_s:g} s; a {dt_s:g} s "
            "simulation needs another process"
        )
    if _SESSION.in_use:
        raise BlueSkyError(
            "BlueSky is already in use in this process (one simulation per "
            "process; run several envs as several processes)"
        )
    return _SESSION
