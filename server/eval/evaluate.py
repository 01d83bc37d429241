"""`houston eval`: trials fanned out over worker processes, each with its own simulator;
results appended durably, one JSON line per finished trial, so a killed run resumes where it
stopped and no trial is lost or counted twice. With `--ray ADDRESS` the trials run on a Ray
cluster instead (`ray_trials`), into the same files (the run directory's layout:
`houston.server.recordings.results`).
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import tyro
from tqdm import tqdm

from houston.control.methods import METHOD_NAMES, METHODS, SHIPPED, MethodName, WeightSet
from houston.core.errors import ConfigError
from houston.core.records import write_atomically
from houston.server.eval.plan import TrialSpec, plan
from houston.server.recordings.results import RECORDINGS, RUN, ResultStore, read_run_json
from houston.sim.cable_error import CableErrorConfig
from houston.sim.look import Look

if TYPE_CHECKING:
    from houston.sim.world import SimOptions

__all__ = ["EvalConfig", "RecordWhat", "RunFile", "run_eval", "run_one"]

RecordWhat = Literal["failures", "all", "none"]


@dataclass(frozen=True)
class EvalConfig:
    """Suite (single, multi, unseen or all), methods (HOUSTON first), passes K per scene (none:
    the paper's counts, `plan.PAPER_SINGLE`), base seed, simulators (worker processes, or Ray
    actors), which trials to record, and the Ray cluster's address (none: a local process pool)."""

    suite: tyro.conf.Suppress[str] = "all"
    workers: int = 2
    """simulators, >= 1: worker processes here, or Ray actors with --ray"""
    methods: tuple[MethodName, ...] = METHOD_NAMES
    """methods to compare, names in the methods registry (multi, unseen: first and houston_verified)"""
    trials: int | None = None
    """passes K over the 28 configurations for every method, >= 1 (quick); none: the paper's counts"""
    seed: int = 0
    """random seed, an integer >= 0"""
    record: RecordWhat = "failures"
    """which trials to record (MCAP), failures, all or none"""
    configs: tuple[int, ...] | None = None
    """configuration ids for single and unseen, each 0..27; none: all 28"""
    ray: str | None = None
    """Ray cluster for the trials (ray extra): auto, HOST:PORT or ray://HOST:PORT; none: local processes"""
    look: Annotated[Look, tyro.conf.arg(name="")] = field(default_factory=Look)
    weights: Annotated[WeightSet, tyro.conf.arg(name="")] = field(default_factory=WeightSet)
    bench: Path | None = None
    """bench TOML the controller is given, the simulator staying the shipped one; none: the shipped"""
    cable_scale: float = 1.0
    """factor on the simulated cable-driven error, >= 0 (a robot whose cable error drifted: 1.25)"""

    def __post_init__(self) -> None:
        CableErrorConfig().scaled(self.cable_scale)  # validates it
        if self.bench is not None and not Path(self.bench).is_file():
            raise ConfigError(f"--bench {self.bench} does not exist")
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        if self.trials is not None and self.trials < 1:
            raise ConfigError(f"--trials must be >= 1, got {self.trials}")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown:
            choices = ", ".join(METHOD_NAMES)
            raise ConfigError(f"eval: unknown method(s) {unknown}; expected some of {choices}")
        if self.workers < 1:
            raise ConfigError(f"eval: --workers must be >= 1, got {self.workers}")
        if self.ray is not None and not self.ray.strip():
            raise ConfigError("eval: --ray takes a cluster address (auto, HOST:PORT or ray://HOST:PORT)")
        if self.record not in ("failures", "all", "none"):
            raise ConfigError(f"eval: --record must be failures, all or none, got {self.record!r}")
        self.trials_to_run()  # validates the suite, passes and configurations

    def trials_to_run(self) -> list[TrialSpec]:
        return plan(self.suite, self.methods, self.trials, self.seed, self.configs)

    def run_identity(self) -> dict[str, Any]:
        """What every command adding to one run directory must share: the base seed (trial keys
        name the scene, the seed makes it) and the look the cameras are drawn in (none:
        pybullet's, as runs before looks record it), the weights and the bench file the controller is
        told, and the cable error's scale where it is not the shipped one. Other suites, methods
        and passes may be added."""
        look = None if self.look.is_pybullet else {"renderer": self.look.renderer, "seed": self.look.seed}
        weights = None if self.weights == SHIPPED else self.weights.to_json()
        bench = None if self.bench is None else str(self.bench)  # runs before --bench record none
        identity: dict[str, Any] = {"seed": self.seed, "look": look, "weights": weights, "bench": bench}
        if self.cable_scale != 1.0:  # runs before --cable-scale record none
            identity["cable_scale"] = self.cable_scale
        return identity

    def sim_options(self) -> SimOptions:
        """The options every trial's simulator is built with."""
        from houston.core.bench import load_bench_config
        from houston.sim.world import SimOptions

        believed = None if self.bench is None else load_bench_config(self.bench)
        cable = CableErrorConfig().scaled(self.cable_scale)
        return SimOptions(look=self.look, believed_bench=believed, cable=cable)


class RunFile:
    """DIR/run.json: the base seed every command into DIR must share, and each command's wall
    time, trials run and workers (updated after every trial, so a killed command counts too)."""

    def __init__(self, out: Path, cfg: EvalConfig) -> None:
        self.path = Path(out) / RUN
        identity = cfg.run_identity()
        if self.path.exists():
            self.data = read_run_json(self.path)
            started = {k: self.data.get(k) for k in identity}
            if started != identity:
                raise ConfigError(
                    f"{out} holds a run made with {started}; this command asks for {identity}. "
                    "Use the same seed and look, or another --out."
                )
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.data = identity | {"sessions": []}
        self.session: dict[str, Any] = {
            "suite": cfg.suite,
            "trials": cfg.trials,  # passes per method; None: the paper's counts
            "workers": cfg.workers,
            "engine": f"ray {cfg.ray}" if cfg.ray else "local",
            "elapsed_s": 0.0,
            "trials_run": 0,
        }
        self.data["sessions"].append(self.session)
        self._t0 = time.monotonic()
        self.save()

    def account_for(self, finished: int) -> None:
        """Bring the earlier sessions up to `finished`, the trials in results.jsonl: a command
        killed between a trial's result line and this file's update left its session short."""
        earlier = self.data["sessions"][:-1]
        missing = finished - sum(s.get("trials_run", 0) for s in earlier)
        if earlier and missing > 0:
            earlier[-1]["trials_run"] = earlier[-1].get("trials_run", 0) + missing
            self.save()

    def trial_done(self) -> None:
        self.session["trials_run"] += 1
        self.save()

    def save(self) -> None:
        self.session["elapsed_s"] = round(time.monotonic() - self._t0, 1)
        write_atomically(self.path, json.dumps(self.data, indent=2) + "\n")


@dataclass
class _Worker:
    """One worker process's simulator (made once, reused for every trial it runs)."""

    out: Path
    record: RecordWhat
    world: Any = field(default=None)
    weights: WeightSet = SHIPPED


_worker: _Worker | None = None


def _init_worker(out: str, record: RecordWhat, options: SimOptions, weights: WeightSet) -> None:
    global _worker
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: one line, not one traceback each

    from houston.core.threads import one_blas_thread
    from houston.perception.onnx_session import set_default_threads
    from houston.sim.world import SimWorld

    set_default_threads(1)
    one_blas_thread()
    logging.getLogger().setLevel(logging.ERROR)
    _worker = _Worker(Path(out), record, SimWorld(options=options), weights)


def run_one(
    spec: TrialSpec, world: Any, out: Path, record: RecordWhat, weights: WeightSet | None = None
) -> dict[str, Any]:
    """Run one trial in `world` with `weights`' networks (none: the shipped ones) and return its
    result record (writing its recording if due)."""
    from houston.server.eval.trial import run_trial
    from houston.server.recordings.writer import TrialRecorder

    t0 = time.perf_counter()
    recorder = TrialRecorder() if record != "none" else None
    outcome = run_trial(
        world,
        spec.config_id,
        spec.giver,
        spec.method,
        spec.needle_id,
        spec.seed,
        spec.repeat,
        recorder,
        weights or SHIPPED,
    )
    result = spec.to_json() | outcome.to_json() | {"wall_s": round(time.perf_counter() - t0, 2)}
    if recorder is not None and (record == "all" or not outcome.success):
        name = f"{RECORDINGS}/{spec.key.replace('/', '_')}.mcap"
        recorder.write(out / name, verdict=result)
        result["recording"] = name
    return result


def _run_in_worker(spec: TrialSpec) -> dict[str, Any]:
    assert _worker is not None
    return run_one(spec, _worker.world, _worker.out, _worker.record, _worker.weights)


def _results(todo: list[TrialSpec], cfg: EvalConfig, out: Path) -> Iterator[dict[str, Any]]:
    """The finished trials' records as they come; on Ray, connected before this returns (so a
    cluster that is not there is reported before any progress is shown)."""
    if cfg.ray is not None:
        from houston.server.eval.ray_trials import RayTrials

        trials = RayTrials(cfg.ray, cfg.workers, run_one, cfg.record, out, cfg.sim_options(), cfg.weights)
        return trials.results(todo)
    return _local_results(todo, cfg, out)


def _local_results(todo: list[TrialSpec], cfg: EvalConfig, out: Path) -> Iterator[dict[str, Any]]:
    if cfg.workers == 1:
        _init_worker(str(out), cfg.record, cfg.sim_options(), cfg.weights)
        yield from map(_run_in_worker, todo)
        return
    context = mp.get_context("spawn")
    setup = (str(out), cfg.record, cfg.sim_options(), cfg.weights)
    with context.Pool(cfg.workers, _init_worker, setup) as pool:
        yield from pool.imap_unordered(_run_in_worker, todo)


def run_eval(cfg: EvalConfig, out: Path, progress: bool = True) -> list[dict[str, Any]]:
    """Run (or resume) the trials of `cfg` into `out`; returns every finished record."""
    out = Path(out)
    run = RunFile(out, cfg)
    store = ResultStore(out)
    done = store.done_keys()
    run.account_for(len(done))
    todo = [t for t in cfg.trials_to_run() if t.key not in done]
    finished = store.records()
    successes = sum(bool(r["success"]) for r in finished)
    results = _results(todo, cfg, out)
    bar = tqdm(
        total=len(todo) + len(done),
        initial=len(done),
        desc=f"eval {cfg.suite}",
        unit="trial",
        disable=not progress,
    )
    for result in results:
        store.append(result)
        run.trial_done()
        successes += bool(result["success"])
        bar.update()
        bar.set_postfix_str(f"success {successes}/{bar.n}")
    bar.close()
    return store.records()
