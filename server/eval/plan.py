"""What `houston eval` runs: the paper's experiments as a list of trial specifications.

By default the paper's protocol (`houston.server.eval.paper`: `PAPER_SINGLE`, `PAPER_UNSEEN`,
`MULTI_TRIALS`, Section V and Tables I-II of the paper), and at least its counts.

Multi and unseen run the first method given and every verified method given (`Method.verified`:
`houston_verified` beside the paper's HOUSTON), each its own lines in Tables I and II.

`passes` overrides the passes (K for every method and every unseen needle; the directions stay
the paper's) for quick runs. A trial's seed depends on the scene only (configuration,
direction, needle, pass), so every method meets the same scenes and the comparison is paired;
the trials are ordered pass by pass, so a run stopped early holds whole paired passes.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass

from houston.control.methods import METHODS
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.server.eval.paper import (
    MULTI_CONFIGS,
    MULTI_N_MAX,
    MULTI_TRIALS,
    PAPER_SINGLE,
    PAPER_UNSEEN,
    UNSEEN_NEEDLES,
    Protocol,
)
from houston.sim.configurations import N_CONFIGURATIONS

__all__ = ["OTHER_METHOD", "SUITES", "TrialSpec", "chain_methods", "plan", "protocol", "scene_seed"]

SUITES = ("single", "multi", "unseen")
# A method the paper did not run: one pass, both directions.
OTHER_METHOD = Protocol(1)


def protocol(method: str, passes: int | None = None) -> Protocol:
    """The paper's protocol of a single-handover method, with `passes` overriding its passes."""
    paper = PAPER_SINGLE.get(method, OTHER_METHOD)
    return paper if passes is None else Protocol(passes, paper.givers)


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


def chain_methods(methods: tuple[str, ...]) -> tuple[str, ...]:
    """The methods multi and unseen run: the first given, then every verified one given."""
    verified = [m for m in methods if m in METHODS and METHODS[m].verified]
    return tuple(dict.fromkeys([methods[0], *verified]))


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
    passes: int | None = None,
    seed: int = 0,
    configs: tuple[int, ...] | None = None,
) -> list[TrialSpec]:
    """The trials of one suite (`single`, `multi`, `unseen`) or of `all` of them: the paper's
    protocol, or `passes` passes for every method (and unseen needle) if given; multi and
    unseen run HOUSTON (the first method given). `configs` limits single and unseen to some of
    the 28 configurations."""
    if suite == "all":
        return [t for s in SUITES for t in plan(s, methods, passes, seed, configs)]
    if suite not in SUITES:
        raise ConfigError(f"unknown suite {suite!r}; expected one of {', '.join(SUITES)} or all")
    if (passes is not None and passes < 1) or not methods:
        raise ConfigError("eval: need --trials >= 1 and at least one method")
    configs = tuple(range(N_CONFIGURATIONS)) if configs is None else configs
    bad = [c for c in configs if not 0 <= c < N_CONFIGURATIONS]
    if bad or not configs:
        raise ConfigError(f"eval: --configs must be ids in 0..{N_CONFIGURATIONS - 1}, got {list(configs)}")
    if suite == "single":
        runs = {m: protocol(m, passes) for m in methods}
        return [
            _trial(suite, m, c, g, 1, 1, k, seed)
            for k in range(max(p.passes for p in runs.values()))
            for m, p in runs.items()
            if k < p.passes
            for g in p.givers
            for c in configs
        ]
    mains = chain_methods(methods)
    if suite == "multi":
        return [
            _trial(suite, main, c, ARM_NAMES[0], 1, MULTI_N_MAX, k, seed)
            for main in mains
            for c in MULTI_CONFIGS.values()
            for k in range(MULTI_TRIALS)
        ]
    unseen = PAPER_UNSEEN if passes is None else Protocol(passes, PAPER_UNSEEN.givers)
    return [
        _trial(suite, main, c, g, n, 1, k, seed)
        for main in mains
        for k in range(unseen.passes)
        for n in UNSEEN_NEEDLES
        for g in unseen.givers
        for c in configs
    ]
