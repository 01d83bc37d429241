"""The fault suite's soak: consecutive Reset + Full handover in one console session over the bus
(its web server running). It must hold: no failure that is not a scored outcome (an error
instead of a verdict), and this process's memory grows at most 50 MB after the warm-up."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from houston.core.bench import load_bench_config
from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import rss_mb

__all__ = ["SOAK_WARMUP", "soak"]

# Handovers before the soak's memory baseline: models, caches and buffers fill up first.
SOAK_WARMUP = 5


def soak(handovers: int, realtime_factor: float = 1.0) -> FaultResult:
    """`handovers` consecutive Reset + Full handover in one console session over the bus (its web
    server running; the node at `realtime_factor`, 1 as on a robot): memory growth after the
    warm-up, and any failure that is not a scored outcome (an error instead of a verdict)."""
    from houston.server.bus.local_rig import free_local_port, local_sim_rig
    from houston.server.console.app import ConsoleApp
    from houston.server.console.console_config import ConsoleConfig
    from houston.server.console.headless import HeadlessConsole
    from houston.sim.configurations import N_CONFIGURATIONS

    bus_rig = local_sim_rig(load_bench_config(), realtime_factor)
    with tempfile.TemporaryDirectory() as tmp:
        session = HeadlessConsole(bus_rig.rig, ConsoleConfig(demos=Path(tmp) / "demos"))
        app = ConsoleApp(session, port=free_local_port())
        done = errors = 0
        baseline = peak = rss_mb()
        t0 = time.monotonic()
        try:
            for i in range(handovers):
                giver = ("PSM1", "PSM2")[(i // N_CONFIGURATIONS) % 2]
                session.reset(i % N_CONFIGURATIONS, giver=giver)
                session.worker.wait_idle(120)
                session.handover()
                session.worker.wait_idle(600)
                message = session.status().message
                done += message == "handover 1/1: done"
                errors += not message.startswith("handover 1/1: ")  # a job error, not a verdict
                if i + 1 == min(SOAK_WARMUP, handovers):
                    baseline = rss_mb()
                peak = max(peak, rss_mb())
        finally:
            session.close()
            app.close()
            bus_rig.close()
    growth = peak - baseline
    return FaultResult(
        "soak",
        errors == 0 and growth <= 50.0,
        {
            "handovers": f"{done}/{handovers} succeeded",
            "errors (not scored)": str(errors),
            "memory growth after warm-up": f"{growth:.0f} MB",
            "wall": f"{(time.monotonic() - t0) / 60:.0f} min",
        },
    )
