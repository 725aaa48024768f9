"""Evaluation on Ray against the local process pool: wall time, Ray's start-up, scaling.

The episodes are the quick protocol's (every suite of protocol 3, grid and bodies) for the CA
rules. Measured on this machine, each once (the machine's noise is 10-30%):

* the local pool with 1 and 2 worker processes;
* Ray started on this machine (``ray.init``, 2 CPUs) with 2 workers, and ``ray.init`` alone;
* a two-node Ray cluster on this machine (``ray.cluster_utils.Cluster``: two raylets of 1 CPU,
  as ``ray start --head`` and ``ray start --address`` would make) with 1 and 2 workers.

Every run's records are checked equal to the local run's. The projection for N nodes of c CPUs
is ``start-up + (serial episode time) / (N * c)``: a projection from the per-episode cost, not a
measurement. Writes ``benchmarks/results/ray_evaluation.json`` and prints a table.

    python benchmarks/ray_evaluation.py
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from cellular_ants_env.evaluation.protocol import suites
from cellular_ants_env.evaluation.runner import evaluate
from cellular_ants_env.files import write_text

RESULTS = Path(__file__).resolve().parent / "results" / "ray_evaluation.json"
POLICY = "ca_rules"


def jobs() -> list[tuple[str, list[tuple[str, int]], str]]:
    # the protocol of the committed figures
    return [(s.name, list(s.episodes), s.backend) for s in suites(quick=True, version="3")]


def run_all(**kw: Any) -> tuple[float, list[dict[str, Any]]]:
    start = time.perf_counter()
    records: list[dict[str, Any]] = []
    for name, episodes, backend in jobs():
        records += evaluate(POLICY, [], episodes=episodes, backend=backend, suite=name, **kw)
    return time.perf_counter() - start, records


def main() -> int:
    import ray
    from ray.cluster_utils import Cluster

    from cellular_ants_env.evaluation.distributed import RaySession

    rows: list[dict[str, Any]] = []
    serial, reference = run_all(workers=1)
    episodes = len(reference)
    rows.append({"run": "local pool, 1 worker", "seconds": serial})
    two, records = run_all(workers=2)
    assert records == reference
    rows.append({"run": "local pool, 2 workers", "seconds": two})

    start = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    startup = time.perf_counter() - start
    with RaySession(2):
        seconds, records = run_all(workers=2, executor="ray")
    ray.shutdown()
    assert records == reference
    rows.append({"run": "Ray on this machine, 2 workers (after ray.init)", "seconds": seconds})

    for workers in (1, 2):
        cluster = Cluster()
        cluster.add_node(num_cpus=1)
        cluster.add_node(num_cpus=1)
        ray.init(address=cluster.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
        nodes = len([n for n in ray.nodes() if n["Alive"]])  # type: ignore[no-untyped-call]
        with RaySession(workers, cluster.address):
            seconds, records = run_all(workers=workers, executor="ray")
        ray.shutdown()
        cluster.shutdown()  # type: ignore[no-untyped-call]
        assert records == reference
        rows.append({"run": f"Ray cluster of {nodes} nodes x 1 CPU, {workers} worker(s)", "seconds": seconds})

    per_episode = serial / episodes
    projection = {n: startup + serial / (n * 2) for n in (1, 4, 16, 64)}
    out = {
        "episodes": episodes,
        "policy": POLICY,
        "ray_init_seconds": startup,
        "serial_seconds_per_episode": per_episode,
        "runs": rows,
        "projection_seconds_for_nodes_of_2_cpus": projection,
    }
    write_text(RESULTS, json.dumps(out, indent=1) + "\n")
    print(table(out))
    return 0


def table(out: dict[str, Any]) -> str:
    """The table of a ``ray_evaluation.json`` (the docs make theirs from the JSON with this)."""
    two = next(r["seconds"] for r in out["runs"] if r["run"] == "local pool, 2 workers")
    lines = [
        f"{out['episodes']} episodes of {out['policy']} (the quick protocol 3); "
        f"ray.init: {out['ray_init_seconds']:.1f} s",
        "",
        "| run | wall time (s) | vs local pool, 2 workers |",
        "|---|---:|---:|",
        *(f"| {r['run']} | {r['seconds']:.1f} | {r['seconds'] / two:.2f} |" for r in out["runs"]),
        "",
        "projection (not measured): "
        + ", ".join(f"{n} nodes x 2 CPUs: {s:.1f} s" for n, s in out["projection_seconds_for_nodes_of_2_cpus"].items()),
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
