"""The console's settings (`ConsoleConfig`): the method first in use, where demonstrations,
registrations and trained grasp policies go, the arrow step, N_max, the bench file and weights in
use, and how Train trains."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from houston.control.grasp_train_config import GraspTrainConfig
from houston.control.methods import SHIPPED, WeightSet, method
from houston.core.errors import ConfigError
from houston.server.data_dir import default_demos_dir, user_data_dir

__all__ = ["ConsoleConfig"]


@dataclass(frozen=True)
class ConsoleConfig:
    """The method first in use (a name of `houston.control.methods.METHODS`), where labelled
    demonstrations go (default: the per-user data folder, `houston.server.data_dir`), the arrow
    step (m), N_max, the bench file in use (none: the shipped one; a registration carries its
    text over), where a registration's bench file goes, the weights first in use, where Train
    puts new grasp policies (a folder NNNN each) and how it trains them."""

    method: str = "houston"
    demos: Path = field(default_factory=default_demos_dir)
    label_step_m: float = 0.001
    n_max: int = 50
    bench: Path | None = None
    registered_bench: Path = field(default_factory=lambda: user_data_dir() / "bench_registered.toml")
    weights: WeightSet = SHIPPED
    trained_grasp: Path = field(default_factory=lambda: user_data_dir() / "grasp")
    training: GraspTrainConfig = field(default_factory=GraspTrainConfig)

    def __post_init__(self) -> None:
        method(self.method)
        if not 0 < self.label_step_m <= 0.005:
            raise ConfigError(f"console.label_step_m: must be in (0, 5 mm], got {self.label_step_m}")
