"""What `houston eval` runs: the paper's experiments as a list of trial specifications.

- single: the 28 configurations x both directions x K passes, for every method;
- multi: N_max = 50 handovers, 5 trials each in the Towards (id 0) and Away (id 14)
  configurations, needle visible in the left gripper at the start;
- unseen: needles 2, 3 and 4, the 28 configurations right to left x K passes, HOUSTON.

A trial's seed depends on the scene only (configuration, direction, needle, pass), so every
method meets the same scenes and the comparison is paired.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass

from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.sim.configurations import N_CONFIGURATIONS

SUITES = ("single", "multi", "unseen")
MULTI_CONFIGS = {"towards": 0, "away": 14}
MULTI_TRIALS = 5
MULTI_N_MAX = 50
UNSEEN_NEEDLES = (2, 3, 4)


@dataclass(frozen=True)
class TrialSpec:
    """One trial: suite, method, start configuration, first giver, needle, handovers wanted
    (`repeat`), pass index and scene seed."""

    suite: str
    method: str
    config_id: int
    giver: str
    needle_id: int = 1
    repeat: int = 1
    index: int = 0
    seed: int = 0

    @property
    def key(self) -> str:
        """Unique name of the trial within a run (results are keyed by it)."""
        return (
            f"{self.suite}/{self.method}/c{self.config_id:02d}/{self.giver}/n{self.needle_id}/p{self.index}"
        )

    def to_json(self) -> dict:
        return asdict(self) | {"key": self.key}


def scene_seed(base_seed: int, config_id: int, giver: str, needle_id: int, index: int) -> int:
    """Seed of a scene, the same for every method."""
    return zlib.crc32(f"{base_seed}/{config_id}/{giver}/{needle_id}/{index}".encode())


def _trial(
    suite: str, method: str, config_id: int, giver: str, needle: int, repeat: int, index: int, seed: int
):
    return TrialSpec(
        suite,
        method,
        config_id,
        giver,
        needle,
        repeat,
        index,
        scene_seed(seed, config_id, giver, needle, index),
    )


def plan(
    suite: str,
    methods: tuple[str, ...],
    passes: int = 1,
    seed: int = 0,
    configs: tuple[int, ...] | None = None,
) -> list[TrialSpec]:
    """The trials of one suite (`single`, `multi`, `unseen`) or of `all` of them; multi and
    unseen run HOUSTON (the first method given). `configs` limits single and unseen to some of
    the 28 configurations."""
    if suite == "all":
        return [t for s in SUITES for t in plan(s, methods, passes, seed, configs)]
    if suite not in SUITES:
        raise ConfigError(f"unknown suite {suite!r}; expected one of {', '.join(SUITES)} or all")
    if passes < 1 or not methods:
        raise ConfigError("eval: need --trials >= 1 and at least one method")
    configs = tuple(range(N_CONFIGURATIONS)) if configs is None else configs
    bad = [c for c in configs if not 0 <= c < N_CONFIGURATIONS]
    if bad or not configs:
        raise ConfigError(f"eval: --configs must be ids in 0..{N_CONFIGURATIONS - 1}, got {list(configs)}")
    if suite == "single":
        return [
            _trial(suite, m, c, g, 1, 1, k, seed)
            for m in methods
            for k in range(passes)
            for g in ARM_NAMES
            for c in configs
        ]
    main = methods[0]
    if suite == "multi":
        return [
            _trial(suite, main, c, ARM_NAMES[0], 1, MULTI_N_MAX, k, seed)
            for c in MULTI_CONFIGS.values()
            for k in range(MULTI_TRIALS)
        ]
    return [
        _trial(suite, main, c, ARM_NAMES[1], n, 1, k, seed)
        for n in UNSEEN_NEEDLES
        for k in range(passes)
        for c in configs
    ]
