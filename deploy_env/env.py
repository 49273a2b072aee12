"""The Gymnasium environment: choose the next release length and when to release it."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import sim
from sim.errors import is_real
from sim.kernels import layout as L

from .observations import HISTORY_SPACING, MAX_RATE_HISTORY, OBS_BOUND, OBS_NAMES, Snapshot, observe, rate_history
from .rewards import COSTS, reward_terms, vibration_cost
from .spaces import map_action, particles_for

MAX_DELAY = 60.0  # s: the longest wait of one decision and the longest settle (a minute of simulated time)
MIN_CONTROL_INTERVAL = 1e-3  # s: the shortest control interval (a decision per millisecond of simulated time)
RANDOMIZE_FIELDS = {  # name -> scene field it scales
    "damping": "booms.damping_ratio",
    "friction": "hub.friction_coefficient",
    "ei_scale": "booms.ei_scale",
    "hub_inertia": "hub.inertia",
}


class StepwiseDeploymentEnv(gym.Env):
    """Stepwise release of rolled-up booms around a hub, scored by the hub's vibration.

    ## Description
    Six elastic booms (optionally with a membrane) are wound around a hub and released from their tips in
    steps (the paper's Sec. 5.3). Each decision chooses how much of the remaining boom to release and how long
    to wait before releasing it; the multi-particle simulator ``sim`` integrates the dynamics in between. The
    goal is a deployment that shakes the hub as little as possible within the time budget.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``. ``a[0]`` maps linearly to the fraction of the remaining length released,
    [0, 1], rounded to whole particles with at least one; ``a[1]`` maps linearly to the delay before the
    release, [delay_min, delay_max] s. Out-of-range values are clipped; NaN or infinite values raise
    ValueError. The decision numbered ``max_releases`` releases whatever remains, whatever ``a[0]`` says.

    ## Observation Space
    ``Box(-100, 100, (15,), float32)``, scaled to order one (values clipped to the bounds):

    | index | name | meaning |
    |---|---|---|
    | 0 | hub_angle | hub rotation angle / pi |
    | 1 | hub_rate | hub angular rate / 10 rad/s |
    | 2 | hub_accel | hub angular acceleration / 1000 rad/s^2 |
    | 3 | released_fraction | released particles / releasable particles |
    | 4 | time_used | simulated time / time budget |
    | 5 | time_left | 1 - time_used, at least 0 |
    | 6 | releases_left | decisions left / max_releases |
    | 7 | tip_radius_mean | mean tip radius / boom length |
    | 8 | tip_radius_spread | standard deviation of tip radii / boom length |
    | 9 | elastic_energy | stored elastic energy / stowed elastic energy |
    | 10 | last_length_action | previous a[0] (0 at reset) |
    | 11 | last_delay_action | previous a[1] (0 at reset) |
    | 12 | step_peak_rate | largest hub rate magnitude during the previous step / 10 rad/s (0 at reset) |
    | 13 | step_rms_rate | rms hub rate during the previous step / 10 rad/s (0 at reset) |
    | 14 | episode_peak_rate | largest hub rate magnitude so far in the episode / 10 rad/s |

    With ``rate_history = n`` the observation has n more entries after these: the hub rate / 10 rad/s at 5, 10,
    ..., 5n ms before the decision (``hub_rate_lag_1`` ... ``_n``; 0 before t = 0), a short waveform of the hub from
    which a policy can read the phase and period of its oscillation, not only its state at the decision.

    The time budget is ``max_releases * delay_max + settle_time``.

    ## Control interval
    With ``control_interval = dt`` (s) the environment decides on a fixed clock instead: every step is one
    interval, and its action says whether to release now. ``a[1] > 0`` releases ``a[0]``'s fraction of the
    remaining length at this decision (then the interval runs); ``a[1] <= 0`` waits one interval. The release
    numbered ``max_releases`` releases the rest, and so does any decision at or after ``max_releases *
    delay_max`` s (the time budget's release window), so every episode ends. An episode has up to about
    ``max_releases * delay_max / dt`` steps; the policy sees the hub at every one of them, so it can release on a
    phase of the hub's oscillation. ``releases_left`` counts releases.

    ## Rewards
    Per step, ``-weight * vibration cost over the step's simulated interval - time_penalty * interval``.
    Costs (``cost``): ``rms`` integrates the hub rate squared, ``acceleration`` the hub angular acceleration
    squared, ``peak`` charges the rise of the running maximum of |hub rate| (so the return is minus the
    worst peak, the measure of the paper's Fig. 21). Every cost is additive over steps, so an episode's return
    does not depend on how its time was split. ``info`` holds every named term of ``rewards.REWARD_TERMS``
    as ``reward_<name>`` (``reward_vibration``, ``reward_time``, ``reward_divergence``); they sum to the reward.

    ## Starting State
    All booms wound on the hub at rest (the stowed spiral), hub at angle 0. A scene with ``[imperfections]``
    (the bundled ones) gets a fresh imperfection seed from ``self.np_random`` at every reset: each episode is
    another physical realisation (per-boom EI, stowage, release delays); ``reset(options={"imperfection_seed":
    s})`` takes draw s instead (``sim.ensemble``'s replica r of seed S is draw ``replica_seed(S, r)``, so an
    evaluation can use the simulator's draws). With ``randomize`` the scene's
    damping ratio, bearing friction, bending stiffness scale and hub inertia are each multiplied by a factor
    drawn uniformly from the given ranges with ``self.np_random`` at every reset.

    ## Episode End
    Terminates after the release that frees the last particle, followed by ``settle_time`` seconds of
    simulation inside that same step. Truncates when the simulator diverges: ``info["diverged"] = True``,
    ``info["error"]`` holds the message and the step's reward includes ``-divergence_penalty``.

    ## Arguments
    | argument | default | meaning |
    |---|---|---|
    | scene | "booms_rotatable_hub" | bundled scene name, TOML path or sim.Scene |
    | rate_history | 0 | lagged hub-rate samples appended to the observation (0 to 64, 5 ms apart) |
    | scene_overrides | None | dict of scene fields ("section.field" -> value) set on the scene, as `sim run --set` |
    | max_releases | 3 | decisions per episode; the last one releases the rest |
    | delay_min, delay_max | 0.1, 2.0 | delay range, s |
    | settle_time | 2.0 | simulated time after the last release, s |
    | cost | "rms" | "rms", "peak" or "acceleration" |
    | vibration_weight | 1.0 | weight of the vibration cost |
    | time_penalty | 0.0 | penalty per simulated second |
    | divergence_penalty | 100.0 | penalty when the simulator diverges |
    | stepper | "auto" | sim stepper |
    | control_interval | None | s: decide every interval, release now or wait (None: choose the next delay) |
    | randomize | None | dict name -> (low, high) factors; names: damping, friction, ei_scale, hub_inertia |
    | render_mode | None | "rgb_array" or "human" |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 4}

    def __init__(self, scene: str | sim.Scene = "booms_rotatable_hub", max_releases: int = 3,
                 delay_min: float = 0.1, delay_max: float = 2.0, settle_time: float = 2.0, cost: str = "rms",
                 vibration_weight: float = 1.0, time_penalty: float = 0.0, divergence_penalty: float = 100.0,
                 stepper: str = "auto", randomize: dict[str, tuple[float, float]] | None = None,
                 render_mode: str | None = None, scene_overrides: dict[str, Any] | None = None,
                 rate_history: int = 0, control_interval: float | None = None):
        if isinstance(max_releases, bool | np.bool_) or not isinstance(max_releases, int | np.integer) \
                or max_releases < 1:
            raise ValueError(f"max_releases = {max_releases!r}: an integer >= 1")
        if not (is_real(delay_min) and is_real(delay_max) and 0.0 <= delay_min <= delay_max):
            raise ValueError(f"delay range [{delay_min!r}, {delay_max!r}]: numbers with 0 <= delay_min <= delay_max "
                             "< inf")
        if delay_max > MAX_DELAY:
            raise ValueError(f"delay_max = {delay_max!r}: at most {MAX_DELAY:g} s (one decision's wait; a longer one "
                             "is hours of simulation and its history)")
        if not is_real(settle_time) or not 0 <= settle_time <= MAX_DELAY:
            raise ValueError(f"settle_time = {settle_time!r}: a number in [0, {MAX_DELAY:g}] s")
        for name, value in (("vibration_weight", vibration_weight), ("time_penalty", time_penalty),
                            ("divergence_penalty", divergence_penalty)):
            if not is_real(value) or value < 0:
                raise ValueError(f"{name} = {value!r}: a finite number >= 0")
        if cost not in COSTS:
            raise ValueError(f"cost = {cost!r}: one of {COSTS}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}: one of {self.metadata['render_modes']}")
        if randomize is not None and not isinstance(randomize, dict):
            raise ValueError(f"randomize = {randomize!r}: a dict of name -> (low, high)")
        randomize = dict(randomize or {})
        for name, rng in randomize.items():
            if name not in RANDOMIZE_FIELDS:
                raise ValueError(f"randomize key {name!r}: one of {sorted(RANDOMIZE_FIELDS)}")
            if not isinstance(rng, list | tuple) or len(rng) != 2 or not all(map(is_real, rng)) \
                    or not 0.0 < rng[0] <= rng[1]:
                raise ValueError(f"randomize[{name!r}] = {rng!r}: (low, high), finite, with 0 < low <= high")
        if isinstance(rate_history, bool | np.bool_) or not isinstance(rate_history, int | np.integer) \
                or not 0 <= rate_history <= MAX_RATE_HISTORY:
            raise ValueError(f"rate_history = {rate_history!r}: an integer in [0, {MAX_RATE_HISTORY}] (samples "
                             f"{HISTORY_SPACING * 1e3:g} ms apart)")
        self.rate_history = int(rate_history)
        if control_interval is not None and not (is_real(control_interval)
                                                 and MIN_CONTROL_INTERVAL <= control_interval <= delay_max):
            raise ValueError(f"control_interval = {control_interval!r}: None or a number in "
                             f"[{MIN_CONTROL_INTERVAL:g}, delay_max = {delay_max!r}] s")
        self.control_interval = None if control_interval is None else float(control_interval)
        if scene_overrides is not None and not (isinstance(scene_overrides, dict)
                                                and all(isinstance(k, str) for k in scene_overrides)):
            raise ValueError(f"scene_overrides = {scene_overrides!r}: a dict of 'section.field' -> value")
        self.base_scene = sim.load_scene(scene).replace(**{**(scene_overrides or {}), "run.stepper": stepper})
        if self.base_scene.booms.layout != "spiral":
            raise ValueError(f"scene {self.base_scene.name!r}: booms.layout = {self.base_scene.booms.layout!r} has "
                             "nothing stowed to release; the environment needs wound booms (layout 'spiral')")
        self.max_releases = int(max_releases)
        self.delay_min, self.delay_max = float(delay_min), float(delay_max)
        self.settle_time = float(settle_time)
        self.cost = cost
        self.vibration_weight = float(vibration_weight)
        self.time_penalty = float(time_penalty)
        self.divergence_penalty = float(divergence_penalty)
        self.randomize = randomize
        self.render_mode = render_mode
        self.release_window = max_releases * self.delay_max  # s: with a control interval, releases end here
        self.time_budget = self.release_window + self.settle_time
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = spaces.Box(-OBS_BOUND, OBS_BOUND, (len(OBS_NAMES) + self.rate_history,),
                                            np.float32)
        self.sim: sim.Simulator | None = None
        self.scene = self.base_scene
        self._window = None

    # ----- episode
    def _draw_scene(self, imperfection_seed: int | None = None) -> sim.Scene:
        """The episode's scene: its own imperfection draw (when the scene has tolerances; ``imperfection_seed``,
        or one from self.np_random) and the randomized parameters from self.np_random."""
        scene = self.base_scene
        if not scene.imperfections.ideal:
            draw = int(self.np_random.integers(0, 2**63 - 1))
            scene = scene.with_seed(draw if imperfection_seed is None else imperfection_seed)
        if not self.randomize:
            return scene
        overrides = {}
        for name in sorted(self.randomize):
            lo, hi = self.randomize[name]
            field = RANDOMIZE_FIELDS[name]
            sec, key = field.split(".")
            base = getattr(getattr(self.base_scene, sec), key)
            overrides[field] = float(base * self.np_random.uniform(lo, hi))
        return scene.replace(**overrides)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"reset options = {options!r}: a dict (the only option is 'imperfection_seed')")
        options = dict(options or {})
        draw = options.pop("imperfection_seed", None)
        if options:
            raise ValueError(f"reset options {sorted(options)}: the only option is 'imperfection_seed'")
        if draw is not None and (isinstance(draw, bool) or not isinstance(draw, int | np.integer)
                                 or not 0 <= draw < 2**63):
            raise ValueError(f"imperfection_seed = {draw!r}: an integer in [0, 2^63)")
        self.scene = self._draw_scene(None if draw is None else int(draw))
        self.sim = sim.Simulator(self.scene)
        self._decisions = 0
        self._ended = False
        self._peak = 0.0
        self._step_history = (0.0, 0.0)  # peak and rms |hub rate| over the previous step, rad/s
        self._last_action = np.zeros(2)
        self._n_releasable = self.sim.model.n_particles - 1
        self._e_stowed = max(self._elastic(), 1e-12)
        return self._observation(), {"sim_time": 0.0, "scene": self.scene.name}

    def _elastic(self) -> float:
        e = self.sim.total_energies()
        return float(e[L.E_AXIAL] + e[L.E_BENDING] + e[L.E_CONTACT])

    def _snapshot(self, hub_angle: float, hub_rate: float, hub_accel: float, t: float, tips: np.ndarray,
                  elastic: float) -> Snapshot:
        return Snapshot(hub_angle, hub_rate, hub_accel, t, np.linalg.norm(tips, axis=-1), elastic,
                        self.sim.free_particles / self._n_releasable, self.time_budget,
                        (self.max_releases - self._decisions) / self.max_releases, self.scene.booms.length,
                        self._e_stowed, self._last_action, *self._step_history, self._peak)

    def _history(self, t: float, times: np.ndarray | None = None, rates: np.ndarray | None = None) -> np.ndarray:
        """The rate-history entries at time t (from the simulator's recent samples unless given)."""
        if not self.rate_history:
            return np.zeros(0, np.float32)
        if times is None:
            times, rates, _ = self.sim.samples_since(t - HISTORY_SPACING * (self.rate_history + 1))
        return rate_history(t, times, rates, self.rate_history)

    def _observation(self) -> np.ndarray:
        s = self.sim
        base = observe(self._snapshot(s.hub_angle, s.hub_rate, s.hub_accel, s.t, s.tip_positions, self._elastic()))
        return np.concatenate([base, self._history(s.t)]) if self.rate_history else base

    def _advance(self, t_target: float) -> tuple[float, float]:
        """Advance and score the interval; returns (vibration cost, peak |rate| in the interval) and adds the
        interval's rates to the step's history."""
        t0 = self.sim.t
        try:
            self.sim.advance(t_target)
        finally:
            _, rate, accel = self.sim.samples_since(t0)
            self._rates.append(rate)
        c = vibration_cost(self.cost, rate, accel, self.sim.sample_interval, self._peak)
        peak = float(np.max(np.abs(rate), initial=0.0))
        self._peak = max(self._peak, peak)
        return c, peak

    def step(self, action):
        if self.sim is None:
            raise RuntimeError("call reset() before step()")
        if self._ended or self._decisions >= self.max_releases or self.sim.free_particles >= self._n_releasable:
            raise RuntimeError("the episode has ended; call reset()")
        decision = map_action(action, self.delay_min, self.delay_max)
        ticking = self.control_interval is not None
        self._last_action = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        forced = ticking and self.sim.t >= self.release_window - 1e-9  # the window is over: the rest goes now
        release = not ticking or forced or self._last_action[1] > 0.0
        t_start = self.sim.t
        self._rates: list[np.ndarray] = []
        info: dict[str, Any] = {"diverged": False, "released_particles": 0}
        cost = 0.0
        peak = 0.0
        terminated = truncated = False
        try:
            if not ticking:
                c, p = self._advance(t_start + decision.delay)
                cost += c
                peak = max(peak, p)
            if release:
                remaining = self._n_releasable - self.sim.free_particles
                self._decisions += 1
                last = self._decisions >= self.max_releases or forced
                n = remaining if last else particles_for(decision.fraction, remaining)
                requested = decision.fraction * remaining * self.sim.model.element_length
                rep = self.sim.release_particles(n)
                info["released_length"] = rep.applied_length
                info["release_rounding"] = rep.applied_length - (rep.applied_length if last else requested)
                info["released_particles"] = n
            if self.sim.free_particles >= self._n_releasable:
                c, p = self._advance(self.sim.t + self.settle_time)
                cost += c
                peak = max(peak, p)
                terminated = True
            elif ticking:
                c, p = self._advance(t_start + self.control_interval)
                cost += c
                peak = max(peak, p)
        except sim.SimulationDiverged as exc:
            truncated = True
            info["diverged"] = True
            info["error"] = str(exc)
        rates = np.concatenate(self._rates) if self._rates else np.zeros(0)
        rates = rates[np.isfinite(rates)]
        # a step that covered no sample (no delay before a release) has no history: 0, as info's peak
        self._step_history = ((float(np.abs(rates).max()), float(np.sqrt(np.mean(rates * rates))))
                              if rates.size else (0.0, 0.0))
        interval = self.sim.t - t_start
        terms = reward_terms(self.vibration_weight, cost, self.time_penalty, interval, self.divergence_penalty,
                             info["diverged"])
        info.update({f"reward_{name}": value for name, value in terms.items()})
        info.update({"dt": interval, "sim_time": self.sim.t, "peak_hub_rate": peak})
        info.setdefault("released_length", 0.0)
        info.setdefault("release_rounding", 0.0)
        self._ended = terminated or truncated
        obs = self._observation() if not truncated else self._safe_observation()
        if self.render_mode == "human":
            self.render()
        return obs, float(sum(terms.values())), bool(terminated), bool(truncated), info

    def _safe_observation(self) -> np.ndarray:
        """Observation after a divergence: the last finite sample (acceleration 0), through the same terms."""
        r = self.sim.results()
        e = r.energy[-1]
        elastic = float(e[L.E_AXIAL] + e[L.E_BENDING] + e[L.E_CONTACT])
        base = observe(self._snapshot(float(r.hub_angle[-1]), float(r.hub_rate[-1]), 0.0, float(r.t[-1]),
                                      r.tip[-1], elastic))
        if not self.rate_history:
            return base
        return np.concatenate([base, self._history(float(r.t[-1]), r.t, r.hub_rate)])

    # ----- rendering
    def render(self):
        if self.sim is None or self.render_mode is None:
            return None
        from .render import top_view_rgb

        extent = 1.05 * (self.scene.booms.length + self.scene.hub.radius)
        pos = self.sim.positions() if self.sim.diverged is None else np.zeros((1, 2, 2))
        frame = top_view_rgb(pos, self.scene.hub.radius, self.sim.hub_angle, extent,
                             f"{self.scene.name}  t = {self.sim.t:.2f} s")
        if self.render_mode == "rgb_array":
            return frame
        try:
            import matplotlib.pyplot as plt

            if self._window is None:
                self._window = plt.figure("StepwiseDeployment")
            self._window.clf()
            self._window.figimage(frame)
            plt.pause(0.001)
        except Exception:  # no display: human mode degrades to drawing nothing
            self._window = None
        return None

    def close(self):
        self._window = None
