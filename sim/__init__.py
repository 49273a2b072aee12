"""Multi-particle simulator of boom-deployed membranes and a rotatable hub (numpy + numba, standalone)."""

from .config.scene import Scene, bundled_scenes, load_scene
from .config.schedule import NAMED as NAMED_SCHEDULES
from .config.schedule import ReleaseReport, Schedule, parse_schedule
from .ensembles import Ensemble, ensemble
from .errors import SceneError, SimulationDiverged
from .model.assemble import Model, build_model
from .results import Results
from .simulator import Simulator, simulate

__all__ = [
    "Ensemble",
    "NAMED_SCHEDULES",
    "Model",
    "ReleaseReport",
    "Results",
    "Scene",
    "SceneError",
    "Schedule",
    "SimulationDiverged",
    "Simulator",
    "build_model",
    "bundled_scenes",
    "ensemble",
    "load_scene",
    "parse_schedule",
    "simulate",
]
