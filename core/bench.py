"""The bench configuration (arm mounts, cameras, world) as typed dataclasses read from TOML.

Every value is checked where it is built; a bad one raises `ConfigError` naming the field.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import look_at_R, make_T, rpy_to_R

__all__ = [
    "ARM_NAMES",
    "DEFAULT_BENCH_FILE",
    "SIDES",
    "ArmMount",
    "BenchConfig",
    "CameraConfig",
    "WorldConfig",
    "arm_on_side",
    "arm_side",
    "load_bench_config",
    "other_arm",
    "parse_bench_config",
    "read_bench_text",
]

DEFAULT_BENCH_FILE = "bench.toml"
ARM_NAMES = ("PSM1", "PSM2")
# Where each arm stands, as the operator faces the bench (the stereo camera's view).
SIDES = ("left", "right")


def arm_side(name: str) -> str:
    """The side the arm `name` stands on: PSM1 left, PSM2 right."""
    if name not in ARM_NAMES:
        raise ConfigError(f"no arm {name!r}; expected one of {', '.join(ARM_NAMES)}")
    return SIDES[ARM_NAMES.index(name)]


def arm_on_side(side: str) -> str:
    """The arm standing on `side` (left or right)."""
    if side not in SIDES:
        raise ConfigError(f"no side {side!r}; expected left or right")
    return ARM_NAMES[SIDES.index(side)]


def other_arm(name: str) -> str:
    """The arm of the pair that is not `name`."""
    if name not in ARM_NAMES:
        raise ConfigError(f"no arm {name!r}; expected one of {', '.join(ARM_NAMES)}")
    return ARM_NAMES[1 - ARM_NAMES.index(name)]


def _vec(where: str, value: Any, n: int) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: expected {n} numbers, got {value!r}") from None
    if len(out) != n or not all(np.isfinite(out)):
        raise ConfigError(f"{where}: expected {n} finite numbers, got {value!r}")
    return out


def _positive(where: str, value: float) -> None:
    if not (isinstance(value, int | float) and np.isfinite(value) and value > 0):
        raise ConfigError(f"{where}: must be a positive number, got {value!r}")


@dataclass(frozen=True)
class WorldConfig:
    """Table and physics: workspace centre and the box tool tips must stay in (m, world), table
    size (m), time step (s)."""

    workspace_center_m: tuple[float, float, float] = (0.0, 0.0, 0.045)
    workspace_min_m: tuple[float, float, float] = (-0.15, -0.15, 0.0)
    workspace_max_m: tuple[float, float, float] = (0.15, 0.15, 0.16)
    table_size_m: tuple[float, float] = (0.5, 0.5)
    physics_dt_s: float = 1 / 240
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "workspace_center_m", _vec("world.workspace_center_m", self.workspace_center_m, 3)
        )
        object.__setattr__(self, "table_size_m", _vec("world.table_size_m", self.table_size_m, 2))
        for name in ("workspace_min_m", "workspace_max_m"):
            object.__setattr__(self, name, _vec(f"world.{name}", getattr(self, name), 3))
        if not all(lo < hi for lo, hi in zip(self.workspace_min_m, self.workspace_max_m, strict=True)):
            raise ConfigError("world.workspace_min_m: must be below workspace_max_m on every axis")
        _positive("world.physics_dt_s", self.physics_dt_s)
        _positive("world.gravity_m_s2", self.gravity_m_s2)
        if min(self.table_size_m) <= 0:
            raise ConfigError("world.table_size_m: sizes must be positive")


@dataclass(frozen=True)
class ArmMount:
    """Where one PSM's base frame sits in the world, and its home joints (6,)."""

    name: str
    base_position_m: tuple[float, float, float]
    base_rpy_rad: tuple[float, float, float]
    home_jp: tuple[float, ...]

    def __post_init__(self) -> None:
        where = f"arms.{self.name}"
        object.__setattr__(self, "base_position_m", _vec(f"{where}.base_position_m", self.base_position_m, 3))
        object.__setattr__(self, "base_rpy_rad", _vec(f"{where}.base_rpy_rad", self.base_rpy_rad, 3))
        object.__setattr__(self, "home_jp", _vec(f"{where}.home_jp", self.home_jp, 6))

    @property
    def T_world_base(self) -> np.ndarray:
        """(4, 4) pose of the PSM base frame in the world."""
        return make_T(rpy_to_R(np.array(self.base_rpy_rad)), np.array(self.base_position_m))


@dataclass(frozen=True)
class CameraConfig:
    """A pinhole camera: optical-frame pose by eye/target/up (m), image size (px), focal (px).

    `baseline_m` > 0 makes it a rectified stereo pair whose right camera sits `baseline_m`
    along the left camera's x axis. `frame_rate_hz` is how often it delivers a frame (both
    cameras of a pair at once); a look waits one frame interval, 1 / frame_rate_hz
    (`houston.core.clock`). 30 Hz when the bench does not say: the rate the dVRK setup's
    cameras stream at.
    """

    name: str
    position_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    up: tuple[float, float, float]
    width: int
    height: int
    fx: float
    fy: float
    near_m: float = 0.02
    far_m: float = 2.0
    baseline_m: float = 0.0
    frame_rate_hz: float = 30.0

    def __post_init__(self) -> None:
        where = f"cameras.{self.name}"
        for name in ("position_m", "look_at_m", "up"):
            object.__setattr__(self, name, _vec(f"{where}.{name}", getattr(self, name), 3))
        for name in ("width", "height"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ConfigError(f"{where}.{name}: must be a positive integer, got {value!r}")
        for name in ("fx", "fy", "near_m", "far_m", "frame_rate_hz"):
            _positive(f"{where}.{name}", getattr(self, name))
        if self.far_m <= self.near_m:
            raise ConfigError(f"{where}.far_m: must exceed near_m")
        if not (np.isfinite(self.baseline_m) and self.baseline_m >= 0):
            raise ConfigError(f"{where}.baseline_m: must be >= 0, got {self.baseline_m!r}")
        try:
            look_at_R(np.array(self.position_m), np.array(self.look_at_m), np.array(self.up))
        except ValueError as exc:
            raise ConfigError(f"{where}: {exc}") from None

    @property
    def T_world_camera(self) -> np.ndarray:
        """(4, 4) pose of the (left) optical frame in the world."""
        eye = np.array(self.position_m)
        return make_T(look_at_R(eye, np.array(self.look_at_m), np.array(self.up)), eye)

    def scaled(self, scale: float) -> CameraConfig:
        """The same camera with image size and focal lengths multiplied by `scale`."""
        _positive("scale", scale)
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(
            width=max(1, round(self.width * scale)),
            height=max(1, round(self.height * scale)),
            fx=self.fx * scale,
            fy=self.fy * scale,
        )
        return CameraConfig(**values)


@dataclass(frozen=True)
class BenchConfig:
    """The whole bench: world, the two arm mounts and the stereo and overhead cameras."""

    world: WorldConfig
    arms: tuple[ArmMount, ArmMount]
    stereo: CameraConfig
    overhead: CameraConfig

    def __post_init__(self) -> None:
        if tuple(a.name for a in self.arms) != ARM_NAMES:
            raise ConfigError(f"arms: expected {ARM_NAMES}, got {tuple(a.name for a in self.arms)}")
        if self.stereo.baseline_m <= 0:
            raise ConfigError("cameras.stereo.baseline_m: must be positive for a stereo pair")

    def arm(self, name: str) -> ArmMount:
        """The mount of arm `name` (PSM1 or PSM2)."""
        for mount in self.arms:
            if mount.name == name:
                return mount
        raise ConfigError(f"unknown arm {name!r}; expected one of {ARM_NAMES}")

    def with_camera_scale(self, scale: float) -> BenchConfig:
        """The same bench with both cameras' resolutions multiplied by `scale` (for fast tests)."""
        return BenchConfig(self.world, self.arms, self.stereo.scaled(scale), self.overhead.scaled(scale))


def _section(data: dict[str, Any], key: str, where: str) -> dict[str, Any]:
    value = data.get(key)
    if not isinstance(value, dict):
        raise ConfigError(f"{where}{key}: missing section")
    return value


def _build(cls: type, where: str, values: dict[str, Any], **extra: Any) -> Any:
    known = {f.name for f in fields(cls)} - set(extra)
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown field(s) {', '.join(unknown)}")
    try:
        return cls(**values, **extra)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def parse_bench_config(data: dict[str, Any]) -> BenchConfig:
    """Build a BenchConfig from a parsed TOML document."""
    world = _build(WorldConfig, "world", data.get("world", {}))
    arms_section = _section(data, "arms", "")
    arms = tuple(_build(ArmMount, f"arms.{n}", _section(arms_section, n, "arms."), name=n) for n in ARM_NAMES)
    cameras = _section(data, "cameras", "")
    stereo = _build(CameraConfig, "cameras.stereo", _section(cameras, "stereo", "cameras."), name="stereo")
    overhead = _build(
        CameraConfig, "cameras.overhead", _section(cameras, "overhead", "cameras."), name="overhead"
    )
    unknown = sorted(set(data) - {"world", "arms", "cameras"})
    if unknown:
        raise ConfigError(f"unknown section(s) {', '.join(unknown)}")
    return BenchConfig(world, arms, stereo, overhead)


def read_bench_text(path: str | Path | None = None) -> str:
    """The text of the bench TOML at `path` (the shipped bench.toml when None)."""
    try:
        if path is None:
            return resources.files("houston.core").joinpath(DEFAULT_BENCH_FILE).read_text()
        return Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read bench config {path}: {exc.strerror or exc}") from None


def load_bench_config(path: str | Path | None = None) -> BenchConfig:
    """Read the bench TOML at `path` (the shipped bench.toml when None)."""
    text = read_bench_text(path)
    name = DEFAULT_BENCH_FILE if path is None else str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{name}: not valid TOML: {exc}") from None
    try:
        return parse_bench_config(data)
    except ConfigError as exc:
        raise ConfigError(f"{name}: {exc}") from None
