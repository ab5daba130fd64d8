"""Running a sweep on Dask distributed: one task a case, rows written as they finish.

Without a scheduler address the sweep starts an embedded ``LocalCluster`` (one worker process
a core, one thread each: the kernels are numba/numpy); with ``tcp://HOST:8786`` it runs on that
cluster's workers, wherever they are. A task gets the case as canonical JSON text and the
client's package version, and returns its result as JSON text, so nothing is pickled that
another version could misread; a worker whose installed version differs refuses the task, and
the client refuses to start on a cluster with such a worker.

A task runs a few cases that share their benchmark case (the same plant, scenario, occupant,
tone and seed: :func:`design.sweep.case.scenario_inputs`; at most ``GROUP_SIZE``), one after
the other in one worker, so that they share its identification, uncontrolled run and bound
(cached by content in the worker's process) wherever the scheduler puts the task; each case
keeps its own row, error and wall time; a task's key is ``case-`` and its first case's key.
The client writes the rows as their task finishes (:mod:`design.sweep.results`): one file per
case key, so a task that Dask reruns after its worker died cannot give a second row. At most
``window`` tasks are in flight (several per worker thread), so that a sweep of millions of
cases does not flood the scheduler, and a worker that dies takes few tasks with it. A case
that raises is a row with its ``error``; so is every case of a task whose workers died
``allowed-failures`` times (``KilledWorker``).

The sweep folder holds ``sweep.json`` (what ran: fingerprint of the case set, the package
version, the checked sweep), ``SWEEP.toml`` (the user's file as given) and ``results/``. A folder
from another sweep is refused; one from the same sweep only with ``resume``, which runs the
cases without a row.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from design.sweep.case import run_case, scenario_inputs
from design.sweep.plan import Case, Plan, make_plan
from design.sweep.results import ResultsWriter, existing_keys
from design.sweep.spec import Sweep
from seatbase.errors import InputError
from seatbase.files import atomic_write_json, atomic_write_text, read_json

MANIFEST = "sweep.json"
FORMAT = "activeseat-sweep"
CONNECT_TIMEOUT_S = 10.0
WORKER_WAIT_S = 60.0
POLL_S = 1.0
GROUP_SIZE = 8          # cases of one benchmark case run by one task, at most


class VersionMismatch(RuntimeError):
    """A worker's installed package version is not the client's."""


def installed_version() -> str:
    """The installed activeseat version ("unknown" when not installed)."""
    try:
        return metadata.version("activeseat")
    except metadata.PackageNotFoundError:
        return "unknown"


def execute_case(payload: str, client_version: str) -> str:
    """The task: run one case (canonical JSON) and return its result as JSON text.

    The result has ``metrics`` (the flat row of :func:`design.sweep.case.run_case`, empty if it
    raised), ``error`` (one line, empty if none), ``wall_s`` and ``version``. Raises
    :class:`VersionMismatch` when this worker's version is not ``client_version``.
    """
    version = installed_version()
    if version != client_version:
        raise VersionMismatch(f"worker runs activeseat {version}, the client {client_version}")
    t0 = time.perf_counter()
    try:
        metrics, error = run_case(json.loads(payload)), ""
    except Exception as exc:  # a failing case is a row with its error, not a lost sweep
        metrics, error = {}, one_line(exc)
    return json.dumps({"metrics": metrics, "error": error,
                       "wall_s": time.perf_counter() - t0, "version": version})


def execute_cases(payloads: list[str], client_version: str) -> list[str]:
    """The task: :func:`execute_case` for each case (canonical JSON), in order, in this
    worker (the cases share its caches)."""
    return [execute_case(payload, client_version) for payload in payloads]


def group_cases(cases: list[Case], size: int = GROUP_SIZE) -> list[tuple[Case, ...]]:
    """The cases in tasks: those of the same :func:`design.sweep.case.scenario_inputs`
    together, in their order of first appearance, at most ``size`` a task."""
    groups: dict[str, list[Case]] = {}
    for case in cases:
        inputs = json.dumps(scenario_inputs(json.loads(case.payload)))
        groups.setdefault(inputs, []).append(case)
    return [tuple(g[i:i + size]) for g in groups.values() for i in range(0, len(g), size)]


def one_line(exc: BaseException) -> str:
    """``Type: message`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


@dataclass(frozen=True)
class EngineOptions:
    """Where and how to run: ``scheduler`` address (None: embedded cluster of ``workers``
    processes, default one a core), ``resume``, ``progress`` bar, ``window`` (tasks in flight
    per worker thread)."""

    scheduler: str | None = None
    workers: int | None = None
    resume: bool = False
    progress: bool = True
    window: int = 4


@dataclass(frozen=True)
class SweepOutcome:
    """What a run did: cases planned, rows already there (resume), cases run, failed (rows with
    an error) and not run (interrupted), wall time (s, from the first task submitted), summed
    task wall time (s), worker threads at the start."""

    out: Path
    cases: int
    skipped: int
    ran: int
    failed: int
    not_run: int
    wall_s: float
    task_s: float
    threads: int

    @property
    def interrupted(self) -> bool:
        """True when cases were left unrun (Ctrl-C)."""
        return self.not_run > 0


def prepare_out(out: Path, sweep: Sweep, plan: Plan, resume: bool) -> set[str]:
    """Check the sweep folder (nothing is written): the keys already done. InputError for a
    folder of another sweep or version, or of this sweep without ``resume``."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file, not a folder")
    manifest_path = out / MANIFEST
    if not manifest_path.exists():
        if out.is_dir() and any(out.iterdir()):
            raise InputError(f"--out {out}: not empty and not a sweep folder (no {MANIFEST})")
        return set()
    manifest = read_json(manifest_path)
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise InputError(f"{manifest_path}: not a sweep manifest")
    if manifest.get("fingerprint") != plan.fingerprint:
        raise InputError(f"--out {out}: holds another sweep (from {manifest.get('source')}); "
                         f"choose another folder")
    done = existing_keys(out) & {c.key for c in plan.cases}
    if not resume:
        raise InputError(f"--out {out}: already holds this sweep ({len(done)} of "
                         f"{len(plan.cases)} rows): pass --resume to run the missing cases")
    if manifest.get("version") != installed_version():
        raise InputError(f"--out {out}: written by activeseat {manifest.get('version')}, this is "
                         f"{installed_version()}: rows would mix versions")
    return done


def connect(options: EngineOptions):
    """Start the embedded cluster or connect to ``options.scheduler``: (client, cluster or
    None). InputError for an unreachable scheduler (address and cause) or bad options."""
    from distributed import Client, LocalCluster

    if options.scheduler is None:
        n = options.workers or os.cpu_count() or 1
        if n < 1:
            raise InputError(f"--workers: must be >= 1, got {n}")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        return Client(cluster, set_as_default=False), cluster
    if options.workers is not None:
        raise InputError("--workers: only for the embedded cluster (the cluster at --scheduler "
                         "has its own workers)")
    try:
        client = Client(options.scheduler, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as error:
        raise InputError(f"--scheduler {options.scheduler}: cannot connect "
                         f"({one_line(error)})") from None
    try:
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        client.close()
        raise InputError(f"--scheduler {options.scheduler}: no worker joined within "
                         f"{WORKER_WAIT_S:g} s") from None
    return client, None


def check_worker_versions(client, expected: str) -> int:
    """Refuse (InputError) a cluster with a worker of another package version; returns the
    number of worker threads."""
    versions = client.run(installed_version)
    wrong = {w: v for w, v in versions.items() if v != expected}
    if wrong:
        worker, version = sorted(wrong.items())[0]
        raise InputError(f"worker {worker} runs activeseat {version}, this client {expected} "
                         f"({len(wrong)} of {len(versions)} workers differ): install the same "
                         f"version everywhere")
    return sum(client.nthreads().values())


def factor_types(sweep: Sweep, plan: Plan) -> dict[str, str]:
    """The type of each factor column ("int" for seed, "string" for text, else "float")."""
    types = {}
    for column in sweep.factor_columns:
        values = [v for c in plan.cases for k, v in c.factors if k == column and v is not None]
        types[column] = ("int" if column == "seed" else
                         "string" if values and isinstance(values[0], str) else "float")
    return types


def _row(case: Case, result: dict) -> dict:
    return {"case_key": case.key, "controller": case.controller, **dict(case.factors),
            "error": result["error"], "wall_s": result["wall_s"], "version": result["version"],
            **result["metrics"]}


def run_sweep(sweep: Sweep, out: str | Path, options: EngineOptions = EngineOptions()
              ) -> SweepOutcome:
    """Run (or resume) ``sweep`` into the folder ``out``; see the module docstring.

    Bad input (folder, scheduler, worker versions) is an InputError before anything is
    written. Ctrl-C stops submitting, keeps every row written and returns with ``not_run``.
    """
    from distributed import as_completed
    from tqdm import tqdm

    out = Path(out)
    plan = make_plan(sweep)
    done = prepare_out(out, sweep, plan, options.resume)
    todo = [c for c in plan.cases if c.key not in done]
    version = installed_version()
    client, cluster = connect(options)
    try:
        threads = check_worker_versions(client, version)
        if not (out / MANIFEST).exists():
            atomic_write_text(out / "SWEEP.toml", sweep.text)
            atomic_write_json(out / MANIFEST, {
                "format": FORMAT, "schema_version": 1, "source": sweep.source,
                "fingerprint": plan.fingerprint, "version": version, "cases": len(plan.cases),
                "factor_columns": list(sweep.factor_columns), "sweep": sweep.describe()})
        writer = ResultsWriter(out, factor_types(sweep, plan))
        in_flight: dict[str, tuple[tuple[Case, ...], object]] = {}
        queue = iter(group_cases(todo))
        completed = as_completed(loop=client.loop)
        ran = failed = 0
        task_s = 0.0
        bar = tqdm(total=len(todo), unit="case", disable=not options.progress or None,
                   desc=f"sweep ({len(done)} done before)" if done else "sweep")

        def submit(limit: int) -> None:
            while len(in_flight) < limit:
                group = next(queue, None)
                if group is None:
                    return
                future = client.submit(execute_cases, [c.payload for c in group], version,
                                       key=f"case-{group[0].key}", pure=False)
                in_flight[future.key] = (group, future)
                completed.add(future)

        t0 = time.perf_counter()
        last_poll = 0.0
        try:
            submit(max(1, options.window * threads))
            for future in completed:
                group, _ = in_flight.pop(future.key)
                for case, result in zip(group, _results(future, len(group)), strict=True):
                    writer.write(_row(case, result))
                    ran += 1
                    failed += bool(result["error"])
                    task_s += result["wall_s"] if math.isfinite(result["wall_s"]) else 0.0
                    bar.update(1)
                if time.perf_counter() - last_poll > POLL_S:
                    last_poll = time.perf_counter()
                    threads = sum(client.nthreads().values()) or threads
                    running = sum(len(v) for v in client.processing().values())
                    bar.set_postfix_str(f"failed {failed}, running {running}")
                submit(max(1, options.window * threads))
        except KeyboardInterrupt:
            client.cancel([f for _, f in in_flight.values()])
        finally:
            bar.close()
            wall = time.perf_counter() - t0
        writer.finish()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return SweepOutcome(out, len(plan.cases), len(done), ran, failed, len(todo) - ran, wall,
                        task_s, threads)


def _results(future, n: int) -> list[dict]:
    """The decoded results of a finished task (one per case); a task that did not return (its
    workers died, or an error outside the cases) gives an error result for each of its cases.
    A version mismatch stops the sweep."""
    from distributed import KilledWorker

    if future.status == "finished":
        return [json.loads(text) for text in future.result()]
    exc = future.exception()
    if isinstance(exc, VersionMismatch):
        raise InputError(f"a worker refused a case: {exc}")
    cause = ("its workers died (KilledWorker, e.g. out of memory)"
             if isinstance(exc, KilledWorker) else one_line(exc))
    return [{"metrics": {}, "error": f"the task did not return: {cause}",
             "wall_s": math.nan, "version": installed_version()} for _ in range(n)]
