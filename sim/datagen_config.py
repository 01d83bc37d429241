"""What `houston datagen` is asked for (`DatagenConfig`: set sizes, window, seed, randomised share),
checked where it is made; the CLI takes it as it is. Light: the CLI reads it before pybullet loads."""

from __future__ import annotations

from dataclasses import dataclass

import tyro

from houston.core.errors import ConfigError

__all__ = ["DatagenConfig"]


@dataclass(frozen=True)
class DatagenConfig:
    """Sizes of the three sets, the window (px), the seed, and the share (0..1) of in-gripper
    pairs drawn in a domain-randomised appearance (`random_pybullet_appearance`) rather than the
    bench's."""

    floating: int = 2000
    """floating-needle stereo pairs, >= 0"""
    in_gripper: int = 200
    """in-gripper needle stereo pairs, >= 0"""
    empty: int = 200
    """bench stereo pairs without a needle (windows on the jaws), >= 0"""
    seed: int = 0
    """random seed, an integer >= 0"""
    in_gripper_randomised: float = 0.5
    """share of in-gripper pairs in a randomised appearance (drape, light, tools), 0..1"""
    window_width: tyro.conf.Suppress[int] = 320
    window_height: tyro.conf.Suppress[int] = 240

    def __post_init__(self) -> None:
        for option, value in (
            ("floating", self.floating),
            ("in-gripper", self.in_gripper),
            ("empty", self.empty),
            ("seed", self.seed),
        ):
            if value < 0:
                raise ConfigError(f"--{option} must be >= 0, got {value}")
        if not 0.0 <= self.in_gripper_randomised <= 1.0:
            raise ConfigError(
                f"--in-gripper-randomised must be a share within 0..1, got {self.in_gripper_randomised}"
            )
        if not (32 <= self.window_width <= 1280 and 32 <= self.window_height <= 720):
            raise ConfigError("datagen: window must be within 32x32 .. 1280x720 px")
