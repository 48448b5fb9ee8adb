"""Many runs of one base scenario in a thread pool (the simulator releases the GIL); what is
kept of a run (its metrics) is computed in the thread that ran it, while the caller's thread
does other work."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Self

from ..scenario import Scenario
from ..simulation import SimulationResult, simulate

#: Told of each finished run: (runs done, runs in all, label, wall time of the run in s).
ProgressFn = Callable[[int, int, str, float], None]
#: What is kept of a run instead of the run itself (e.g. its metrics).
Reduce = Callable[[SimulationResult], Any]
#: A finished run: the result, the seconds its simulation took, the reduction applied in the
#: thread that ran it and (its value, or the exception it raised).
Done = tuple[SimulationResult, float, Reduce | None, tuple[Any, Exception | None]]
Outcome = Future[Done]


@dataclass(frozen=True)
class RunSpec:
    """One simulation: a name, a progress label and the overrides of the base scenario (of
    ``scenario`` where given, else of the runner's)."""

    name: str
    label: str
    overrides: Mapping[str, Any]
    scenario: Scenario | None = None


#: Submitted runs: each spec with the future of its simulation (specs describing the same
#: experiment share one future) and its reduction.
Submitted = list[tuple[RunSpec, Outcome, Reduce | None]]


def _run_one(scenario: Scenario, reduce: Reduce | None) -> Done:
    start = time.perf_counter()
    result = simulate(scenario)
    seconds = time.perf_counter() - start
    if reduce is None:
        return result, seconds, None, (None, None)
    try:
        return result, seconds, reduce, (reduce(result), None)
    except Exception as exc:  # raised again where the run is collected
        return result, seconds, reduce, (None, exc)


class Runner:
    """Runs :class:`RunSpec` s on ``scenario`` in ``jobs`` threads and numbers them as they end.

    A spec that describes the same experiment as one submitted before (equal scenarios: a run
    is a function of its scenario, bit for bit) shares that run instead of repeating it.
    Use as a context manager; :meth:`submit` starts runs, :meth:`collect` waits for them.
    A reduction given to :meth:`submit` runs in the pool's thread right after the simulation
    (where a spec shares an earlier spec's run with another reduction, in :meth:`collect`);
    reductions must not share state with one another.
    """

    def __init__(
        self, scenario: Scenario, jobs: int, total: int, progress: ProgressFn | None = None
    ) -> None:
        self._scenario = scenario
        self._pool = ThreadPoolExecutor(max_workers=max(1, jobs))
        self._done = 0
        self._total = total
        self._progress = progress
        self._started: list[tuple[Scenario, Outcome]] = []
        self._reported: set[Outcome] = set()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._pool.shutdown(wait=True, cancel_futures=exc is not None)

    def submit(self, specs: Sequence[RunSpec], reduce: Reduce | None = None) -> Submitted:
        """Start ``specs``; :meth:`collect` gives ``reduce(result)`` of each (the result itself
        without ``reduce``)."""
        return [(s, self._future(s, reduce), reduce) for s in specs]

    def _future(self, spec: RunSpec, reduce: Reduce | None) -> Outcome:
        base = self._scenario if spec.scenario is None else spec.scenario
        scenario = base.with_overrides(**spec.overrides)
        for seen, future in self._started:
            if seen == scenario:
                return future
        future = self._pool.submit(_run_one, scenario, reduce)
        self._started.append((scenario, future))
        return future

    def collect(self, submitted: Submitted) -> dict[str, Any]:
        """Wait for ``submitted``; name → the result (or its reduction), or the ValueError the
        simulation raised."""
        specs: dict[Outcome, list[tuple[RunSpec, Reduce | None]]] = {}
        for spec, future, reduce in submitted:
            specs.setdefault(future, []).append((spec, reduce))
        out: dict[str, Any] = {}
        for future in as_completed(specs):
            for spec, reduce in specs[future]:
                try:
                    result, seconds, reduced_by, (reduced, error) = future.result()
                except ValueError as exc:
                    out[spec.name] = exc
                    self._report(f"{spec.label} failed: {exc}", 0.0)
                    continue
                if reduce is None:
                    out[spec.name] = result
                elif reduce is reduced_by:
                    if error is not None:
                        raise error
                    out[spec.name] = reduced
                else:
                    out[spec.name] = reduce(result)
                if future in self._reported:
                    self._report(f"{spec.label} (the same run as an earlier one)", 0.0)
                else:
                    self._reported.add(future)
                    self._report(spec.label, seconds)
        return out

    def _report(self, label: str, seconds: float) -> None:
        self._done += 1
        if self._progress:
            self._progress(self._done, self._total, label, seconds)
