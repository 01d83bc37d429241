"""Where the wire really is, found by the receiver's own jaws and encoders (`find_wire`).

The LND's jaws closing on the 0.8 mm wire stop a few degrees open; closing beside it they reach
the closed angle (-20 deg). So a close tells, through the jaw encoder, whether the wire lay
between the jaws. Open jaws of angle theta catch a wire crossing them `depth` along the jaws
from the hinge, at an angle beta to their hinge axis, when it passes within
`X sin(beta) + depth tan(theta / 2) cos(beta)` of their axis (X: half the jaws' width plus the
wire's radius). Sent across the wire from where perception put it (the controller's own
open-loop grasp), the receiver closes, reads the jaw, opens and moves on: a scan finds a close
that stops on the wire, then a bisection each side finds the two edges of the window of closes
that do. The window is symmetric about the wire, so its middle is where the wire is in the
encoders' frame (where the measured jaws were when they stopped on it), and its width says how
deep in the jaws the wire lay, which the encoders' height alone cannot.

The encoders' error changes with the arm's height (the cable error follows the insertion): the
window found at two depths along the jaws, as far apart as the jaws allow, gives the wire's
place across as a line over the control point's height (`WireFix.slope`), carried to the heights
of the demonstrations' placements, a centimetre above. Every approach comes from one side in
each joint (`houston.control.takeup`) and down the shaft from above, so the cables' play is the
same at every close.

The giver keeps the needle throughout: a close on the wire the giver holds moves nothing, and the
receiver opens again at once; the caller checks the giver's jaw afterwards. Nothing here reads
anything but the receiver's encoders, its jaw and the clock; the starting pose comes from
perception. World frame, metres, radians; the clock's seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from houston.control.grasp_check import GraspCheckConfig
from houston.control.grasp_geometry import across_wire_horizontal
from houston.control.takeup import TakeUpArm, TakeUpConfig
from houston.core.clock import Clock
from houston.core.errors import ConfigError
from houston.core.interfaces import Arm
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.core.transforms import make_T

__all__ = ["ProbeClose", "WireFix", "WireProbeConfig", "WireSight", "find_wire"]

_REFUSED = "the arm refused a probe or the probes ran out"


@dataclass(frozen=True)
class WireProbeConfig:
    """How the receiver probes for the wire (m, rad).

    `opening_rad`: the jaws' opening at each close (above the angle that lets go of a wire);
    `stopped_rad`: a measured angle at or above it after a close means the jaws stopped on the
    wire (the hold check's); `wire_radius_m`: the wire's (the needle's spec); `depths_m`: how deep
    along the jaws the first closes aim the perceived wire, tried in turn until a scan finds it
    (the arm's height error reaches +-4.5 mm); `scan_step_m`, `scan_steps`: the first scan's
    spacing across the wire and its steps each way; `second_depths_m`: the true depths along the
    jaws (near the hinge, near the tips, then less far) at which the second window is looked
    for, the farthest from the first window's first, until one is found; `min_separation_m`: how
    far apart the two windows' depths must be;
    `tolerance_m`: how finely each edge is bisected; `lift_m`: how far each approach comes down
    the shaft onto its close (clear of the wire); `max_probes`: the most closes before giving up;
    `timeout_s`: robot seconds a motion may take; `takeup`: each approach's back-off."""

    opening_rad: float = float(np.deg2rad(40.0))
    stopped_rad: float = GraspCheckConfig().min_held_angle_rad
    wire_radius_m: float = 0.0004
    depths_m: tuple[float, ...] = (0.0065, 0.0035, 0.0095)
    scan_step_m: float = 0.003
    scan_steps: int = 3
    second_depths_m: tuple[float, ...] = (0.0025, 0.0088, 0.0075, 0.0035)
    min_separation_m: float = 0.003
    tolerance_m: float = 0.0002
    lift_m: float = 0.008
    max_probes: int = 40
    timeout_s: float = 5.0
    takeup: TakeUpConfig = field(default_factory=TakeUpConfig)

    def __post_init__(self) -> None:
        if not LND_JAW.closed_rad < self.stopped_rad < 0.2 < self.opening_rad <= LND_JAW.upper_rad:
            raise ConfigError(
                "wire_probe: need closed angle < stopped_rad < 0.2 rad < opening_rad <= the jaw's upper limit"
            )
        for depth in (*self.depths_m, *self.second_depths_m):
            if not 0 < depth < LND_JAW.length_m:
                raise ConfigError(
                    f"wire_probe: depths must lie within the jaws (0..{LND_JAW.length_m} m), got {depth}"
                )
        if not self.depths_m or not self.second_depths_m:
            raise ConfigError("wire_probe: need at least one first depth and one second depth")
        if not 0 < self.tolerance_m < self.scan_step_m <= 0.01:
            raise ConfigError("wire_probe: need 0 < tolerance_m < scan_step_m <= 0.01")
        if not 0 < self.wire_radius_m < 0.002 or not 0 <= self.min_separation_m < LND_JAW.length_m:
            raise ConfigError(
                "wire_probe: need wire_radius_m within 0..0.002 and min_separation_m within the jaws"
            )
        if self.scan_steps < 0 or self.max_probes < 3 or not 0 <= self.lift_m <= 0.02:
            raise ConfigError("wire_probe: need scan_steps >= 0, max_probes >= 3 and lift_m within 0..0.02")

    def half_window_m(self, depth_m: float, beta_rad: float) -> float:
        """Half the width (m) of the window of closes that catch a wire `depth_m` along the jaws,
        crossing them at `beta_rad` to their hinge axis."""
        reach = LND_JAW.width_m / 2 + self.wire_radius_m
        b = abs(beta_rad)
        return reach * np.sin(b) + depth_m * np.tan(self.opening_rad / 2) * np.cos(b)

    def depth_of(self, width_m: float, beta_rad: float) -> float:
        """The depth (m) along the jaws at which a window `width_m` wide was found (the inverse
        of `half_window_m`)."""
        reach = LND_JAW.width_m / 2 + self.wire_radius_m
        b = abs(beta_rad)
        return max(width_m / 2 - reach * np.sin(b), 0.0) / (np.tan(self.opening_rad / 2) * np.cos(b))


@dataclass(frozen=True)
class ProbeClose:
    """One close: where across the wire it was sent (`u_m`, m from the probe's origin along its
    across direction), where the encoders put the jaws' axis there (`measured_u_m`) and the
    control point's height (`height_m`), and whether the jaws stopped on the wire."""

    u_m: float
    measured_u_m: float
    height_m: float
    stopped: bool


@dataclass(frozen=True)
class WireSight:
    """The window of closes that stop on the wire at one height of the arm: its middle across
    the wire (`centre_m`, the encoders' frame, from the origin), its width, the depth along the
    jaws at which the wire lay (from the width), the control point's height there (encoders),
    all m."""

    centre_m: float
    width_m: float
    depth_m: float
    height_m: float


@dataclass(frozen=True)
class WireFix:
    """What the probing found: whether it found the wire, why not, the closes it took and the
    clock's seconds they took; the perceived grasp point the coordinates start from (`origin`,
    world, (3,)), the horizontal direction across the wire they run along (`across`, (3,)); the
    windows found, and the wire's place across as a line over the control point's height
    (`centre_m` at `height_m`, m; `slope`, m across per m of height)."""

    found: bool
    reason: str
    probes: int
    seconds: float
    origin: np.ndarray
    across: np.ndarray
    sights: tuple[WireSight, ...] = ()
    centre_m: float = float("nan")
    height_m: float = float("nan")
    slope: float = 0.0

    def wire_u_m(self, height_m: float) -> float:
        """Where the encoders see the wire across (m from the origin) with the control point at
        `height_m` (m)."""
        return self.centre_m + self.slope * (height_m - self.height_m)

    def across_offset_m(self, T_world_tool: np.ndarray) -> float:
        """How far (m) the measured grip point of jaws at `T_world_tool` (4, 4, encoders) lies
        across the wire from it, + along `across`."""
        u = float((LND_JAW.grip_point(T_world_tool) - self.origin) @ self.across)
        return u - self.wire_u_m(float(T_world_tool[2, 3]))

    def offset(self, T_world_tool: np.ndarray) -> np.ndarray:
        """The jaws' offset from the wire (world, m, (3,)) as the encoders see it: across the wire
        only (along it and in height the probing says nothing)."""
        return self.across_offset_m(T_world_tool) * self.across

    def over_wire(self, T_world_tool: np.ndarray) -> np.ndarray:
        """`T_world_tool` (4, 4) moved across the wire so that its grip point is over it."""
        return make_T(p=-self.offset(T_world_tool)) @ T_world_tool


class _Prober:
    """The closes of one probing: the arm's approaches, the jaw and the count."""

    def __init__(
        self,
        arm: Arm,
        kinematics: PsmKinematics,
        T_jaws: np.ndarray,
        across: np.ndarray,
        beta_rad: float,
        cfg: WireProbeConfig,
    ) -> None:
        self.arm = TakeUpArm(arm, kinematics, cfg.takeup.with_lift(cfg.lift_m))
        self.T_jaws, self.across, self.beta, self.cfg = T_jaws, across, beta_rad, cfg
        self.origin = LND_JAW.grip_point(T_jaws)
        self.probes = 0

    def pose(self, u_m: float, depth_m: float) -> np.ndarray:
        """The perceived grasp moved `u_m` across the wire and along its approach so that the
        perceived wire lies `depth_m` along the jaws."""
        down = np.array([0.0, 0.0, LND_JAW.grip_depth_m - depth_m])
        return make_T(p=u_m * self.across) @ self.T_jaws @ make_T(p=down)

    def close(self, u_m: float, depth_m: float) -> ProbeClose | None:
        """Close the jaws `u_m` across with the perceived wire `depth_m` along them, read the jaw
        and open them; None if the arm refused the pose or the probes ran out."""
        arm, cfg = self.arm, self.cfg
        if self.probes >= cfg.max_probes or not arm.move_cp(self.pose(u_m, depth_m)).accepted:
            return None
        arm.wait(cfg.timeout_s)
        self.probes += 1
        T = arm.measured_cp()
        axis = T[:3, 3] + T[:3, 2] * depth_m
        arm.jaw_move(LND_JAW.closed_rad)
        arm.wait(cfg.timeout_s)
        stopped = arm.jaw_measured() >= cfg.stopped_rad
        arm.jaw_move(cfg.opening_rad)
        arm.wait(cfg.timeout_s)
        return ProbeClose(u_m, float((axis - self.origin) @ self.across), float(T[2, 3]), stopped)

    def edge(self, inside: ProbeClose, outside: ProbeClose, depth_m: float) -> float | None:
        """Bisect between a close that stopped on the wire and one that did not, down to the
        tolerance; the measured place of the edge (m across), None if the probes ran out."""
        while abs(outside.u_m - inside.u_m) > self.cfg.tolerance_m:
            middle = self.close((inside.u_m + outside.u_m) / 2, depth_m)
            if middle is None:
                return None
            inside, outside = (middle, outside) if middle.stopped else (inside, middle)
        return (inside.measured_u_m + outside.measured_u_m) / 2

    def window(
        self, guess_m: float, depth_m: float, step_m: float, steps: int
    ) -> tuple[WireSight | None, str]:
        """Scan from `guess_m` across, `step_m` apart and `steps` each way, for a close that
        stops on the wire, then bisect both edges; the window (its depth from its width) or None
        and why."""
        cfg = self.cfg
        closes: list[ProbeClose] = []
        hit = None
        for k in range(2 * steps + 1):
            c = self.close(guess_m + step_m * ((k + 1) // 2) * (1 if k % 2 else -1), depth_m)
            if c is None:
                return None, _REFUSED
            closes.append(c)
            if c.stopped:
                hit = c
                break
        if hit is None:
            return None, f"no close stopped on the wire within {steps * step_m * 1e3:.1f} mm"
        widest = 2 * cfg.half_window_m(LND_JAW.length_m, self.beta)
        edges = []
        for side in (1.0, -1.0):
            beyond = [c for c in closes if not c.stopped and (c.u_m - hit.u_m) * side > 0]
            outside = min(beyond, key=lambda c: abs(c.u_m - hit.u_m), default=None)
            inside = hit
            while outside is None:
                c = self.close(inside.u_m + side * step_m, depth_m)
                if c is None:
                    return None, _REFUSED
                if not c.stopped:
                    outside = c
                elif abs(c.u_m - hit.u_m) > widest:
                    return None, "the jaws stop on something wider than they can catch"
                else:
                    inside = c
            edge = self.edge(inside, outside, depth_m)
            if edge is None:
                return None, _REFUSED
            edges.append(edge)
        right, left = edges
        width = max(right - left, 0.0)
        return WireSight((right + left) / 2, width, cfg.depth_of(width, self.beta), hit.height_m), ""


def _line(sights: list[WireSight]) -> tuple[float, float, float]:
    """The line through the windows' middles over height: (centre at the mean height, mean
    height, slope); slope 0 from one window or from windows at one height."""
    h = np.array([s.height_m for s in sights])
    c = np.array([s.centre_m for s in sights])
    h0, c0 = float(h.mean()), float(c.mean())
    spread = float(np.sum((h - h0) ** 2))
    slope = float(np.sum((h - h0) * (c - c0)) / spread) if spread > 1e-12 else 0.0
    return c0, h0, slope


def find_wire(
    arm: Arm,
    kinematics: PsmKinematics,
    T_jaws: np.ndarray,
    tangent: np.ndarray,
    clock: Clock,
    cfg: WireProbeConfig | None = None,
) -> WireFix:
    """Probe for the wire from the perceived grasp `T_jaws` (T_world_tool (4, 4): its grip point
    on the perceived wire, the jaws closing across it, turned about the approach as they will be
    placed) whose direction perception gives as `tangent` (world, (3,)); `clock` counts the
    seconds. The receiver's jaws end open at the last close."""
    cfg = cfg or WireProbeConfig()
    across = across_wire_horizontal(tangent)
    x = T_jaws[:3, 0]
    beta = float(np.arcsin(np.clip(abs(float(x @ across)), 0.0, 1.0)))
    prober = _Prober(arm, kinematics, T_jaws, across, beta, cfg)
    start = clock.now_s()

    def result(reason: str, sights: list[WireSight]) -> WireFix:
        seconds = clock.now_s() - start
        if reason:
            return WireFix(False, reason, prober.probes, seconds, prober.origin, across, tuple(sights))
        c0, h0, slope = _line(sights)
        return WireFix(True, "", prober.probes, seconds, prober.origin, across, tuple(sights), c0, h0, slope)

    arm.jaw_move(cfg.opening_rad)
    arm.wait(cfg.timeout_s)
    first, reason, aimed = None, "", cfg.depths_m[0]
    for aimed in cfg.depths_m:
        first, reason = prober.window(0.0, aimed, cfg.scan_step_m, cfg.scan_steps)
        if first is not None or reason == _REFUSED:
            break
    if first is None:
        return result(reason, [])
    targets = sorted(cfg.second_depths_m, key=lambda d: -abs(d - first.depth_m))
    reason = "the jaws cannot reach two depths far enough apart"
    for target in targets:
        if abs(target - first.depth_m) < cfg.min_separation_m:
            continue
        # Moving the jaws up by d puts the wire d deeper between them; the scan spans as far as
        # the first one did, in steps the narrower window cannot slip through.
        step = min(cfg.scan_step_m, 1.5 * cfg.half_window_m(target, beta))
        steps = int(np.ceil(cfg.scan_steps * cfg.scan_step_m / step))
        second, why = prober.window(first.centre_m, aimed + target - first.depth_m, step, steps)
        if second is not None:
            return result("", [first, second])
        reason = f"at {target * 1e3:.1f} mm along the jaws: {why}"
        if why == _REFUSED:
            break
    return result(reason, [first])
