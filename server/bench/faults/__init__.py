"""`houston bench faults`: how the system holds up under faults and bad input, as a table.

Cases (each returns one row: passed or not, and its figures):
- bus fuzz: malformed samples on every command and query key of a simulator node;
- kill -9 of `houston eval` at random moments, then resume: no trial lost or counted twice;
- kill -9 of `houston collect` mid-write: no label lost or torn, the dataset loads;
- kill -9 of `houston console` while a browser labels with the arrows: no label it showed is
  lost, none torn, the dataset loads;
- kill -9 of the simulator node during a console handover: arms shown lost, Stop, the node
  started again, Reset;
- the console's websocket: two browsers contending, undecodable messages and a flood, a
  browser that leaves; share links refused; no traceback on stderr;
- security: every process `houston console` starts listens on loopback only (from /proc/net);
- bad input to every command (`bad_input`, its rows in `bad_input_cases`): exit status 2, one
  line naming the problem, no traceback;
- soak: consecutive handovers in one console session over the bus, memory growth.

One module per case (`bench_faults` runs them in this order); the process helpers they share are
in `houston.server.bench.processes`, the settings and a case's row in `fault_case`.
"""

from __future__ import annotations

from houston.server.bench.fault_case import FaultConfig, FaultResult
from houston.server.bench.faults.bad_input import bad_input_case
from houston.server.bench.faults.fuzz_bus import fuzz_bus
from houston.server.bench.faults.kill_collect import kill_collect
from houston.server.bench.faults.kill_eval import kill_eval
from houston.server.bench.faults.kill_labeller import kill_labeller
from houston.server.bench.faults.kill_node import kill_node_under_console
from houston.server.bench.faults.loopback import loopback_only
from houston.server.bench.faults.soak import soak
from houston.server.bench.faults.websocket_abuse import websocket_abuse

__all__ = ["bench_faults", "faults_markdown"]


def bench_faults(config: FaultConfig) -> list[FaultResult]:
    """Every case, in order."""

    return [
        fuzz_bus(config.fuzz_per_key, config.seed),
        kill_eval(config.eval_kills, config.seed),
        kill_collect(config.collect_kills, config.seed),
        *([kill_labeller(config.labeller_kills, config.seed)] if config.labeller_kills else []),
        websocket_abuse(config.flood_messages),
        kill_node_under_console(),
        loopback_only(),
        bad_input_case(),
        *([soak(config.soak_handovers)] if config.soak_handovers else []),
    ]


def faults_markdown(results: list[FaultResult]) -> list[str]:
    """The table: case, held or not, figures."""
    lines = ["| case | held | figures |", "|---|---|---|"]
    for r in results:
        figures = "; ".join(f"{k}: {v}" for k, v in r.figures.items())
        lines.append(f"| {r.name} | {'yes' if r.passed else '**no**'} | {figures} |")
    return lines
