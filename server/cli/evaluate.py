"""`houston eval`: the paper's experiments in simulation into a run folder, and its report."""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Literal

import tyro

from houston.core.errors import HoustonError
from houston.server.cli.options import output_folder
from houston.server.eval.evaluate import EvalConfig, run_eval
from houston.server.eval.plan import SUITES

__all__ = ["Eval"]

# The choices as a type, from the plan's suites: theirs, all of them, or only the report.
SuiteName = Literal[(*SUITES, "all", "report", "why", "same")]  # type: ignore[valid-type]


@dataclass(frozen=True)
class Eval:
    """Run the paper's experiments in simulation into OUT (resumable: run the same command again
    after a kill) and write OUT/report.md, OUT/results.json and plots. By default the paper's
    trial counts (HOUSTON and HOUSTON verified 224, Open Loop and No Sim Data 56, Shared and
    Depth-Based 28, unseen needles 28 each, multi 5 + 5); multi and unseen run the first method
    (HOUSTON by default) and HOUSTON verified when it is among the methods.
    `houston eval report --out DIR --compare DIR2` runs nothing and rewrites DIR's report with a
    second run (another seed) beside it; `houston eval why --out DIR` runs nothing and prints,
    for every failed trial, its chain of evidence and its cause, then the causes per direction;
    `houston eval same --out DIR --compare DIR2` runs nothing and says whether the trials both
    runs hold ran identically (e.g. one with `--record none`), exit status 1 if any did not.
    `--ray auto` (or a lab cluster's HOST:PORT) runs the
    trials on a Ray cluster into the same OUT, one simulator per actor."""

    suite: tyro.conf.Positional[SuiteName]
    """which experiments, single, multi, unseen or all; report: run nothing, write the report; why: run
    nothing, print why each failed trial failed and the causes per direction; same: run nothing,
    compare the trials of --out and --compare"""
    out: Path
    """folder of the trials and the report (run again to resume)"""
    plan: Annotated[EvalConfig, tyro.conf.arg(name="")] = field(default_factory=EvalConfig)
    compare: Path | None = None
    """folder of a second run (e.g. another --seed) to show beside this one; none: no second run"""

    def __post_init__(self) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise HoustonError(f"--out {self.out} is a file; name a folder (new or of an earlier run)")
        output_folder("out", self.out)

    def _same(self) -> None:
        from houston.server.eval.report.repeat import same_trials
        from houston.server.eval.report.why import results_trials
        from houston.server.recordings.results import ResultStore

        if self.compare is None:
            raise HoustonError("eval same: name the second run with --compare DIR2")
        runs = [ResultStore(d).records() or results_trials(d) for d in (self.out, self.compare)]
        for folder, records in zip((self.out, self.compare), runs, strict=True):
            if not records:
                raise HoustonError(f"eval same: {folder} holds no finished trials")
        same = same_trials(*runs)
        if not same.common:
            raise HoustonError(f"eval same: {self.out} and {self.compare} hold no trial in common")
        for line in same.lines():
            print(line)
        if not same.all_identical:
            differing = sum(len(keys) for keys in same.differing.values())
            raise HoustonError(
                f"eval same: {differing} of {sum(same.common.values())} trials ran differently"
            )

    def run(self) -> None:
        from houston.server.eval.report import load_run, write_report
        from houston.server.recordings.results import RUN, ResultStore, read_run_json

        if self.suite == "why":
            from houston.server.eval.report.why import results_trials, why_lines

            finished = ResultStore(self.out).records() or results_trials(self.out)
            if not finished:
                raise HoustonError(f"eval why: {self.out} holds no finished trials")
            for line in why_lines(finished):
                print(line)
            return
        if self.suite == "same":
            self._same()
            return
        if self.compare is not None:
            load_run(self.compare)  # refuse a folder that holds no run before running anything
        if self.suite == "report":
            records = ResultStore(self.out).records()
            if not records or not (self.out / RUN).exists():
                raise HoustonError(
                    f"eval report: {self.out} holds no finished trials; run `houston eval` into it first"
                )
        else:
            records = run_eval(replace(self.plan, suite=self.suite), self.out)
        argv = sys.argv[1:]
        command = (
            "houston eval " + " ".join(argv[1:]) if argv[:1] == ["eval"] else f"houston eval {self.suite}"
        )
        report = write_report(self.out, records, read_run_json(self.out / RUN), command, self.compare)
        print(f"{len(records)} trials in {self.out}; report: {report}")
