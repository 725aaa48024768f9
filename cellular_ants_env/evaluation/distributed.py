"""Episodes as Ray tasks: ``evaluate(..., executor="ray")`` (needs the ``[ray]`` extra).

Each of ``workers`` Ray actors is one long-lived process (it imports the project and the policy's
libraries once, torch for a checkpoint) and plays episodes on request, building the policy for
each episode as the process pool does (a checkpoint is read again, a few milliseconds). Ray's
``ActorPool.map`` hands the episodes out and returns the records in the order of the jobs, so the
driver sees exactly what a local run gives, whatever the number of nodes. Only the driver writes
the episode log. An actor whose process or node dies is restarted and its episode run again
(``max_restarts``, ``max_task_retries``): an episode is a pure function of its job, so the
retried record is the one the lost run would have given.

``address=None`` starts a local Ray instance with ``workers`` CPUs (and shuts it down afterwards);
``"auto"`` or ``"ray://host:port"`` joins a running cluster (see the README's "Running on a
cluster"). Ray is imported here only: the core never needs it. A local instance is watched by
:mod:`cellular_ants_env.evaluation.reaper`: if the driver is killed, none of Ray's processes
outlive it (Ray's own agents would for a minute or more).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from cellular_ants_env.evaluation import reaper

#: One episode: ``run_episode``'s arguments.
Job = tuple[str, str, int, str, "str | None", "str | None", str]
#: Restarts of a dead actor, and retries of the task it was running (-1: no limit).
MAX_RESTARTS = -1
MAX_TASK_RETRIES = -1


class EpisodeWorker:
    """A Ray actor that plays episodes of any policy spec (one torch thread, one process)."""

    def __init__(self) -> None:
        import os

        os.environ.setdefault("OMP_NUM_THREADS", "1")
        try:
            import torch

            torch.set_num_threads(1)
        except ImportError:  # pragma: no cover - without the train extra
            pass

    def pid(self) -> int:
        import os

        return os.getpid()

    def run(self, job: Job) -> dict[str, Any]:
        from cellular_ants_env.evaluation.episode import run_episode

        return run_episode(*job)


class RaySession:
    """Ray started or joined once, and its actors, for several ``evaluate`` calls (a leaderboard)."""

    def __init__(self, workers: int, address: str | None = None) -> None:
        self.workers = max(1, workers)
        self.address = address
        self.actors: list[Any] = []
        self._started = False
        self._watchdog: Any = None

    def __enter__(self) -> RaySession:
        global _SESSION
        import ray

        if not ray.is_initialized():
            before = reaper.descendants(os.getpid()) if self.address is None else []
            try:
                ray.init(
                    address=self.address,
                    num_cpus=self.workers if self.address is None else None,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                )
            except Exception as err:  # Ray's start-up and connection failures come in many types
                first = (str(err).strip().splitlines() or [type(err).__name__])[0]
                where = f"join the Ray cluster at {self.address!r}" if self.address else "start Ray on this machine"
                raise ConnectionError(f"could not {where}: {type(err).__name__}: {first}") from None
            self._started = True
        remote = ray.remote(num_cpus=1, max_restarts=MAX_RESTARTS, max_task_retries=MAX_TASK_RETRIES)(EpisodeWorker)
        self.actors = [remote.remote() for _ in range(self.workers)]
        if self._started and self.address is None:
            # the local instance's processes, once its actors run: stopped if this driver dies
            ray.get([actor.pid.remote() for actor in self.actors])
            self._watchdog = reaper.start(before)
        _SESSION = self
        return self

    def __exit__(self, *exc: object) -> None:
        global _SESSION
        import ray

        _SESSION = None
        for actor in self.actors:
            ray.kill(actor, no_restart=True)
        self.actors = []
        if self._started:
            ray.shutdown()
            reaper.release(self._watchdog)  # stops what outlives the shutdown (Ray's agents)
            self._watchdog = None


_SESSION: RaySession | None = None


def ray_records(
    jobs: Sequence[Job],
    workers: int,
    address: str | None = None,
    on_actors: Callable[[list[Any]], None] | None = None,
) -> Iterator[dict[str, Any]]:
    """The records of ``jobs``, in order, played by ``workers`` Ray actors (those of the open
    ``RaySession`` if there is one, else a session for these jobs alone).

    ``on_actors`` is called with the actor handles before the first job (tests use it to kill one).
    """
    if _SESSION is not None:
        yield from _map(_SESSION.actors, jobs, on_actors)
        return
    with RaySession(min(workers, max(1, len(jobs))), address) as session:
        yield from _map(session.actors, jobs, on_actors)


def _map(
    actors: list[Any], jobs: Sequence[Job], on_actors: Callable[[list[Any]], None] | None
) -> Iterator[dict[str, Any]]:
    """The jobs' records in job order (Ray's ``ActorPool.map``)."""
    from ray.util.actor_pool import ActorPool

    if on_actors is not None:
        on_actors(actors)
    yield from ActorPool(actors).map(lambda actor, job: actor.run.remote(job), list(jobs))
