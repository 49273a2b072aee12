"""A coarse copy of the bundled scene for tests of training, search and tuning mechanics."""

from pathlib import Path

import pytest

from agents.config import env_kwargs
from sim.config.scene import SCENE_DIR


def write_coarse_scene(directory: Path, particles: int = 8) -> str:
    """booms_rotatable_hub with ``particles`` per boom, written to ``directory``; its path. The same model at a
    quarter of the resolution runs about 10x faster (a longer stable step on fewer particles). For tests whose
    outcome is a mechanism (saving, resuming, replaying, tuning), not a number of the physics."""
    text = (SCENE_DIR / "booms_rotatable_hub.toml").read_text()
    assert text.count("particles = 32") == 1
    path = directory / "coarse_booms.toml"
    path.write_text(text.replace("particles = 32", f"particles = {particles}"))
    return str(path)


@pytest.fixture(scope="session")
def coarse_scene(tmp_path_factory) -> str:
    """Path of the coarse scene (8 particles per boom)."""
    return write_coarse_scene(tmp_path_factory.mktemp("scene"))


@pytest.fixture(scope="session")
def coarse_env(coarse_scene) -> dict:
    """The test environment (settle 0.3 s) on the coarse scene."""
    return env_kwargs(coarse_scene, settle_time=0.3)


@pytest.fixture(scope="module")
def local_ray():
    """A local Ray instance of 2 CPUs on the loopback, one numba/OpenMP thread per worker, for a test module."""
    import ray

    ray.init(num_cpus=2, _node_ip_address="127.0.0.1", include_dashboard=False, log_to_driver=False,
             configure_logging=False, runtime_env={"env_vars": {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}})
    yield
    ray.shutdown()


@pytest.fixture
def sb3_temp(tmp_path, monkeypatch):
    """An empty temp directory for the test (tempfile's), where stable-baselines3 would make its log folders."""
    import tempfile

    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    return temp
