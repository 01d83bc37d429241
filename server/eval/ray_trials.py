"""Trials on a Ray cluster (`houston eval --ray ADDRESS`): one simulator per actor, each trial a
task on an actor. The driver writes the results and the recordings, so a lab cluster's nodes
need no shared folder; a trial on an actor that dies (its node lost, its process killed) is run
again on another actor, so none is lost and, the results being written once per trial, none is
counted twice.

Every node needs this same HOUSTON installed (`pip install -e ".[ray]"`), and the driver needs
the cluster's token where the cluster uses token authentication (`ray get-auth-token`, or
`RAY_AUTH_TOKEN`).
"""

from __future__ import annotations

import logging
import os
import socket
import tempfile
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from houston.core.errors import ConfigError, HoustonError
from houston.core.records import write_atomically
from houston.server.eval.plan import TrialSpec

__all__ = [
    "ACTOR_CPUS",
    "REACH_TIMEOUT_S",
    "RECORDING_FIELD",
    "Finished",
    "RayTrials",
    "RayUnavailable",
    "TrialActor",
    "TrialRunner",
    "connect",
]

# Runs one trial: (spec, world, folder for its recording, which trials to record, weights) -> its record.
TrialRunner = Callable[[TrialSpec, Any, Path, Any, Any], dict[str, Any]]

ACTOR_CPUS = 1.0  # one simulator and its single-threaded networks per actor
# Ray retries a cluster address that does not answer for minutes; the driver asks once first.
REACH_TIMEOUT_S = 5.0
RECORDING_FIELD = "recording"  # the record's path of its recording, relative to the run folder

log = logging.getLogger(__name__)


class RayUnavailable(HoustonError):
    """Ray is not installed, or no cluster answers at the address."""


@dataclass(frozen=True)
class Finished:
    """One trial's record and, if it was recorded, the recording's bytes."""

    record: dict[str, Any]
    recording: bytes | None


class TrialActor:
    """One simulator on a Ray worker, reused for every trial it is given."""

    def __init__(self, runner: TrialRunner, record: str, options: Any = None, weights: Any = None) -> None:
        from houston.core.threads import one_blas_thread
        from houston.perception.onnx_session import set_default_threads
        from houston.sim.world import SimWorld

        set_default_threads(1)
        one_blas_thread()
        logging.getLogger().setLevel(logging.ERROR)
        self._runner = runner
        self._record = record
        self._weights = weights
        self._world = SimWorld(options=options)
        self._scratch = Path(tempfile.mkdtemp(prefix="houston-ray-"))

    def ready(self) -> int:
        """The actor's process id, once its simulator is built."""
        return os.getpid()

    def run(self, spec: TrialSpec) -> Finished:
        record = self._runner(spec, self._world, self._scratch, self._record, self._weights)
        recording = None
        if RECORDING_FIELD in record:
            path = self._scratch / record[RECORDING_FIELD]
            recording = path.read_bytes()
            path.unlink()
        return Finished(record, recording)


def _host_port(address: str) -> tuple[str, int] | None:
    """(host, port) of "HOST:PORT" or "ray://HOST:PORT"; None for "auto" (Ray finds it)."""
    if address == "auto":
        return None
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit():
        raise RayUnavailable(f"--ray {address}: expected auto, HOST:PORT or ray://HOST:PORT")
    return host.strip("[]"), int(port)


def connect(address: str) -> Any:
    """The `ray` module, connected to the cluster at `address` ("auto", "HOST:PORT" or
    "ray://HOST:PORT"); RayUnavailable naming the address if it cannot be."""
    try:
        import ray
    except ImportError:
        raise RayUnavailable('--ray needs Ray: pip install -e ".[ray]"') from None
    where = _host_port(address)
    if where is not None:
        try:
            socket.create_connection(where, timeout=REACH_TIMEOUT_S).close()
        except OSError as exc:
            reason = exc.strerror or exc.__class__.__name__
            raise RayUnavailable(f"--ray {address}: no Ray cluster answers there ({reason})") from None
    try:
        ray.init(address=address, logging_level=logging.ERROR, log_to_driver=False, ignore_reinit_error=True)
    except Exception as exc:  # ray raises ConnectionError, ValueError, AuthenticationError, ...
        first = str(exc).strip().split(". ")[0] if str(exc).strip() else exc.__class__.__name__
        raise RayUnavailable(f"--ray {address}: cannot join the cluster ({first})") from None
    return ray


class RayTrials:
    """Runs trials on `actors` Ray actors of the cluster at `address`; yields each finished
    trial's record (its recording written under `out`) in the order they finish; each actor's
    simulator is built with `options` (a `SimOptions`; none: the defaults) and runs the networks
    of `weights` (a `WeightSet`; none: the shipped ones)."""

    def __init__(
        self,
        address: str,
        actors: int,
        runner: TrialRunner,
        record: str,
        out: Path,
        options: Any = None,
        weights: Any = None,
    ) -> None:
        if actors < 1:
            raise ConfigError(f"eval: --workers (Ray actors) must be >= 1, got {actors}")
        self.address = address
        self.actors = actors
        self.runner = runner
        self.record = record
        self.out = Path(out)
        self.options = options
        self.weights = weights
        self.retried = 0  # trials run again because their actor died

    def results(self, todo: list[TrialSpec]) -> Iterator[dict[str, Any]]:
        """Connects to the cluster now; the records come as the returned iterator is read."""
        return self._run(connect(self.address), todo)

    def _run(self, ray: Any, todo: list[TrialSpec]) -> Iterator[dict[str, Any]]:
        from ray.exceptions import (
            ActorUnavailableError,
            NodeDiedError,
            ObjectLostError,
            RayActorError,
            RayTaskError,
            WorkerCrashedError,
        )

        lost = (RayActorError, ActorUnavailableError, WorkerCrashedError, NodeDiedError, ObjectLostError)
        remote = ray.remote(num_cpus=ACTOR_CPUS, max_restarts=-1, max_task_retries=0)(TrialActor)
        queue = deque(todo)
        # In flight: ref -> (actor, the trial it runs or None while the actor is starting).
        pending: dict[Any, tuple[Any, TrialSpec | None]] = {}
        for _ in range(min(self.actors, len(todo))):
            actor = remote.remote(self.runner, self.record, self.options, self.weights)
            pending[actor.ready.remote()] = (actor, None)
        try:
            while queue or any(spec is not None for _, spec in pending.values()):
                (ref,), _ = ray.wait(list(pending), num_returns=1)
                actor, spec = pending.pop(ref)
                try:
                    value = ray.get(ref)
                except RayTaskError as exc:  # the trial itself raised: as it would locally
                    raise exc.as_instanceof_cause() from None
                except lost as exc:
                    if spec is not None:
                        log.warning(
                            "ray: the actor running %s was lost (%s); running it again",
                            spec.key,
                            exc.__class__.__name__,
                        )
                        queue.appendleft(spec)
                        self.retried += 1
                    pending[actor.ready.remote()] = (actor, None)  # back once Ray restarts it
                    continue
                if spec is not None:
                    yield self._finish(value)
                if queue:
                    nxt = queue.popleft()
                    pending[actor.run.remote(nxt)] = (actor, nxt)
        finally:
            ray.shutdown()

    def _finish(self, finished: Finished) -> dict[str, Any]:
        record = finished.record
        if finished.recording is not None:
            write_atomically(self.out / record[RECORDING_FIELD], finished.recording)
        return record
