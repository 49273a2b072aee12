"""Ray in one place: join a cluster or start a local instance (loopback only), with one BLAS/numba/torch thread
per worker, and shut it down again if this process started it. Used by the sweeps and the PPO search."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

ONE_THREAD = {v: "1" for v in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")}


class RayUnavailable(RuntimeError):
    """Ray could not be joined or started; the message says where and what to do."""


def start_ray(address: str | None, num_cpus: int | None) -> bool:
    """Join the cluster at address, or start a local instance with num_cpus (default: all cores). Returns
    whether this call started Ray; raises RayUnavailable with one clear line when the address answers nothing."""
    import ray

    if ray.is_initialized():
        return False
    common = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False,
              "runtime_env": {"env_vars": ONE_THREAD}}
    try:
        if address:
            ray.init(address=address, **common)
        else:
            ray.init(num_cpus=num_cpus or os.cpu_count(), _node_ip_address="127.0.0.1", **common)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        where = f"the Ray cluster at --address {address}" if address else "a local Ray instance"
        raise RayUnavailable(f"could not reach {where}: {first} (start one with `ray start --head`, or omit "
                             "--address for a local instance)") from exc
    return True


@contextmanager
def ray_session(address: str | None, num_cpus: int | None) -> Iterator[None]:
    """start_ray for the duration of a block; shuts Ray down afterwards only if the block started it."""
    import ray

    started = start_ray(address, num_cpus)
    try:
        yield
    finally:
        if started:
            ray.shutdown()
