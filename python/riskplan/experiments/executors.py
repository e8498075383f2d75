"""Run independent tasks (plans, Monte Carlo batches) in parallel: on local
processes (the default), on a Ray cluster, or serially.

    run = run_tasks(run_case, cases, executor="process", workers=2, on_result=save)
    run.results      # one entry per task, in task order; None where unfinished
    run.errors       # {task index: "ExceptionType: message"} for tasks that raised
    run.interrupted  # True after Ctrl-C: the workers were stopped, finished results kept

``fn`` must be a module-level function and tasks picklable. Worker
processes are *spawned* (JAX is not fork-safe) with one XLA thread each, so
``workers`` processes share the cores without oversubscription, and a
shared JAX compilation cache (``riskplan.jax_cache``: by default
``~/.cache/riskplan/jax``, off with ``RISKPLAN_JAX_CACHE=0``), so one
worker's SCP compilation serves the others and later runs; and they
ignore SIGINT: the parent alone handles Ctrl-C, stops them and returns what
finished. ``on_result(index, result)`` runs in the parent as each task ends,
so a caller can save partial results as they come.

Ray (``pip install riskplan[ray]``): ``address=None`` starts a local
instance with ``workers`` CPUs and shuts it down afterwards;
``address="auto"`` or ``"ray://host:10001"`` joins an existing cluster,
whose nodes need riskplan installed.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from riskplan.errors import RiskplanError
from riskplan.jax_cache import cache_enabled, compilation_cache_dir

EXECUTORS = ("process", "ray", "serial")
_SINGLE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


@dataclass
class TaskRun:
    results: list
    errors: dict = field(default_factory=dict)
    interrupted: bool = False

    @property
    def finished(self) -> int:
        return sum(r is not None for r in self.results)


def output_folder(out) -> Path:
    """``out`` as an existing folder (created with its parents), or a RiskplanError saying why not."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RiskplanError(f"output folder {out}: cannot create it: {e.strerror}") from None
    return out


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))


def _ignore_sigint():
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _call(payload):
    fn, index, task = payload
    try:
        return index, fn(task), ""
    except Exception as e:  # reported per task; one failed plan must not lose the batch
        return index, None, f"{type(e).__name__}: {e}"


def worker_env_vars() -> dict:
    """Environment variables of every worker: one XLA thread, the shared compilation cache."""
    old = os.environ.get("XLA_FLAGS")
    env = {"XLA_FLAGS": f"{old} {_SINGLE_THREAD_XLA}" if old else _SINGLE_THREAD_XLA}
    if cache_enabled():
        env["JAX_COMPILATION_CACHE_DIR"] = compilation_cache_dir()
    return env


@contextmanager
def _worker_environment():
    """Environment the spawned workers inherit (``worker_env_vars``), restored afterwards."""
    new = worker_env_vars()
    old = {k: os.environ.get(k) for k in new}
    os.environ.update(new)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _progress(total: int, desc: str, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="task", disable=None if enabled else True, file=sys.stderr)


def run_tasks(fn, tasks: list, executor: str = "process", workers: int | None = None, address: str | None = None,
              progress: bool = True, desc: str = "tasks", on_result=None) -> TaskRun:
    """Run ``fn(task)`` for every task; see the module docstring."""
    if executor not in EXECUTORS:
        raise RiskplanError(f"executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    if workers is not None and workers < 1:
        raise RiskplanError(f"workers: must be >= 1, got {workers}")
    if address is not None and executor != "ray":
        raise RiskplanError("address: only meaningful with executor 'ray'")
    run = TaskRun(results=[None] * len(tasks))
    if not tasks:
        return run
    workers = workers or default_workers()
    bar = _progress(len(tasks), desc, progress)

    def record(index, result, error):
        if error:
            run.errors[index] = error
        else:
            run.results[index] = result
            if on_result is not None:
                on_result(index, result)
        bar.update(1)

    try:
        if executor == "serial":
            _run_serial(fn, tasks, record)
        elif executor == "process":
            _run_processes(fn, tasks, workers, record)
        else:
            _run_ray(fn, tasks, workers, address, record)
    except KeyboardInterrupt:
        run.interrupted = True
    finally:
        bar.close()
    return run


def _run_serial(fn, tasks, record):
    for i, t in enumerate(tasks):
        record(*_call((fn, i, t)))


def _run_processes(fn, tasks, workers, record):
    ctx = multiprocessing.get_context("spawn")
    with _worker_environment():
        pool = ctx.Pool(min(workers, len(tasks)), initializer=_ignore_sigint)
    try:
        for index, result, error in pool.imap_unordered(_call, [(fn, i, t) for i, t in enumerate(tasks)]):
            record(index, result, error)
        pool.close()
    except BaseException:
        pool.terminate()
        raise
    finally:
        pool.join()


def _run_ray(fn, tasks, workers, address, record):
    try:
        import ray
    except ImportError:
        raise RiskplanError("executor 'ray' needs Ray: pip install 'riskplan[ray]'") from None
    started = False
    if not ray.is_initialized():
        kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        if address is None:
            kw.update(num_cpus=workers, runtime_env={"env_vars": worker_env_vars()})
        try:
            ray.init(address=address, **kw)
        except (ConnectionError, RuntimeError, ValueError) as e:
            raise RiskplanError(f"ray: cannot start or join a cluster at {address or 'a new local instance'}: {e}") \
                from None
        started = True
    remote = ray.remote(num_cpus=1)(_call)
    refs = [remote.remote((fn, i, t)) for i, t in enumerate(tasks)]
    pending = list(refs)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    record(*ray.get(ref))
                except ray.exceptions.RayError as e:
                    record(refs.index(ref), None, f"{type(e).__name__}: {e}")
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
