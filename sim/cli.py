"""Command line: ``python -m sim run SCENE ...`` and ``python -m sim scenes``."""

from __future__ import annotations

import math
import signal
import sys
import tomllib
from pathlib import Path

from .cliutil import Parser, check_unique, staged_output
from .config.scene import bundled_scenes, load_scene
from .config.schedule import NAMED
from .errors import SceneError, SimulationDiverged
from .simulator import run_with_progress
from .steppers import NAMES as STEPPERS


def parse_value(text: str):
    """A ``--set`` value as a TOML value (``true``, ``0.5``, ``[0, 0, -9.81]``, ``"paper"``); a bare word that
    is not TOML stays a string (``paper``), and the scene's typed validation judges it."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _scene_from_args(args):
    overrides = {}
    if getattr(args, "particles", None) is not None:
        overrides["booms.particles"] = args.particles
    if getattr(args, "stepper", None) is not None:
        overrides["run.stepper"] = args.stepper
    if getattr(args, "ei_law", None) is not None:
        overrides["booms.ei_law"] = args.ei_law
    for item in args.set or []:
        key, sep, value = item.partition("=")
        if not sep:
            raise SceneError("--set", item, "SECTION.FIELD=VALUE")
        value = parse_value(value)
        overrides[key] = tuple(value) if isinstance(value, list) else value
    scene = load_scene(args.scene)
    if overrides:
        scene = scene.replace(**overrides)
    if args.t_end is not None:
        scene = scene.replace(**{"run.t_end": args.t_end})
    if getattr(args, "ideal", False):
        scene = scene.ideal()
    return scene


def _cmd_ensemble(args, scene, out: Path, final: Path) -> int:
    from .ensembles import Interrupted, ensemble

    try:
        ens = ensemble(scene, args.schedule, replicas=args.replicas, seed=args.seed, workers=args.workers,
                       progress=not args.quiet, batched=args.batched)
    except Interrupted as exc:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the first Ctrl-C is being honoured: keep what finished
        kept = exc.ensemble
        if kept is not None and kept.ok:
            kept.save(out)
            print(f"interrupted: kept the {len(kept.runs)} finished of {args.replicas} replicas in {final} "
                  f"(ensemble.csv, summary.json)", file=sys.stderr)
        else:
            print(f"interrupted: no replica had finished; nothing written to {final}", file=sys.stderr)
        return 130
    paths = ens.save(out)
    s = ens.summary()
    print(f"{scene.name}: {s['finished']} of {s['replicas']} replicas ({s['stepper']}, seed {s['seed']}, "
          f"{ens.workers} {'cores, batched' if args.batched else 'workers'}) in {ens.wall_time:.1f} s wall")
    for k, (m, sd, ci) in enumerate(zip(s["peak_per_step_mean"], s["peak_per_step_sd"], s["peak_per_step_ci95"],
                                        strict=True)):
        print(f"  step {k + 1} peak |hub rate|: {m:.3f} +- {sd:.3f} rad/s (95 % CI {ci[0]:.3f} .. {ci[1]:.3f})")
    ci = s["worst_peak_ci95"]
    print(f"  worst-step peak: {s['worst_peak_mean']:.3f} +- {s['worst_peak_sd']:.3f} rad/s "
          f"(95 % CI {ci[0]:.3f} .. {ci[1]:.3f}); final mean tip radius {s['final_tip_radius_mean']:.4f} m")
    if s["diverged"]:
        print(f"  {s['diverged']} replicas diverged (summary.json lists them)", file=sys.stderr)
    print("wrote " + ", ".join(str(final / Path(p).name) for p in paths))
    return 0


def _cmd_compare(args) -> int:
    from .compare import compare

    scene = _scene_from_args(args)
    sep = ";" if ";" in args.schedules else ","
    names = [x.strip() for x in args.schedules.split(sep) if x.strip()]
    check_unique("--schedules", args.schedules, names, "schedule")
    if args.baseline is not None and args.baseline not in names:
        raise SceneError("--baseline", args.baseline, f"one of --schedules {names}")
    with staged_output(args.out, "compare", args.force) as stage:
        cmp = compare(scene, names, args.baseline, args.replicas, args.seed, args.workers, progress=not args.quiet)
        paths = cmp.save(stage.dir)
        print(Path(paths[0]).read_text().split("\n\n![compare]")[0].splitlines()[0])
    for r in cmp.rows():
        d = r["diff"]
        tail = "baseline" if d is None else f"{d.mean:+.2f} [{d.lo:+.2f}, {d.hi:+.2f}] vs {cmp.baseline}"
        print(f"  {r['name']}: worst-step peak {r['worst'].text('.2f')} rad/s; {tail}")
    print("wrote " + ", ".join(str(stage.final / Path(p).name) for p in paths))
    return 0


def _cmd_run(args) -> int:
    scene = _scene_from_args(args)
    with staged_output(args.out, scene.name, args.force) as stage:
        if args.replicas is not None:
            return _cmd_ensemble(args, scene, stage.dir, stage.final)
        rc = _single_run(args, scene, stage.dir, stage.final)
        if rc != 0:  # nothing of a failed run replaces earlier results
            raise _Failed(rc)
    return rc


class _Failed(Exception):
    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


def _single_run(args, scene, out: Path, final: Path) -> int:
    from .viz.plots import plot_all

    frame_dt = args.speed / args.fps if args.animate else None
    try:
        sim, res = run_with_progress(scene, args.schedule, scene.run.t_end, not args.quiet, frame_dt)
    except SimulationDiverged as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    res.save(out)
    figs = plot_all(res, scene.hub.radius, out)
    if args.animate:
        from .viz.plots import animate

        tris = None if sim.model.membrane is None else sim.model.membrane.mesh.triangles
        figs.append(animate(sim.frames, tris, scene.hub.radius, out / "deployment.gif", scene.name, args.fps))
    s = res.summary()
    radius = sum(s["final_tip_radius_m"]) / len(s["final_tip_radius_m"])
    print(f"{scene.name}: {s['steps']} steps of {s['dt']:.3e} s in {s['wall_time_s']:.2f} s wall; "
          f"energy error {s['energy_error']:.2e}; final tip radius {radius:.4f} m")
    if "membrane" in s:
        mi = s["membrane"]
        print(f"  membrane: {mi['particles']} particles, {mi['springs']} springs, {mi['triangles']} triangles, "
              f"{mi['mass_kg'] * 1e3:.1f} g; corners at {mi['corner_radius_mean_m']:.4f} m "
              f"({mi['corner_radius_mean_m'] / mi['outer_radius_m']:.1%} of the outer radius)")
    for rep in s["schedule"]:
        print(f"  release at {rep['time']:.3f} s: {rep['requested_length'] * 1e3:.1f} mm requested, "
              f"{rep['applied_length'] * 1e3:.1f} mm applied ({rep['particles']} particles)")
    print(f"wrote {final / 'history.csv'}, {final / 'summary.json'} and figures: "
          + ", ".join(str(final / Path(p).name) for p in figs))
    return 0


def demo(out: Path) -> int:
    """The paper's two boom experiments (Tables 1-2, fixed and rotatable hub) and its membrane deployment
    (Sec. 5.2, fixed hub), figures into out/."""
    for name in ("booms_fixed_hub", "booms_rotatable_hub", "membrane_fixed_hub"):
        rc = main(["run", name, "--out", str(out / name), "--force"])
        if rc:
            return rc
    return 0


def build_parser() -> Parser:
    p = Parser(prog="python -m sim", description="Multi-particle simulator of stepwise "
                                "boom (and membrane) deployment around a hub.")
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run a scene and write history.csv, summary.json and figures")
    r.add_argument("scene", help=f"bundled name {bundled_scenes()} or a TOML path")
    r.add_argument("--schedule", help=f"a name {sorted(NAMED)}, 't:len,t:len,...' (s:m) or a schedule .toml file "
                   "(default: the scene's)")
    r.add_argument("--t-end", type=float, help="simulated time, s (default: the scene's)")
    r.add_argument("--particles", type=int, help="particles per boom (default: the scene's)")
    r.add_argument("--stepper", choices=STEPPERS, help="time stepper (default: the scene's run.stepper, auto)")
    r.add_argument("--ei-law", choices=["paper", "smooth", "constant"],
                   help="bending stiffness law (eq. 7; default: the scene's)")
    r.add_argument("--set", action="append", metavar="SECTION.FIELD=VALUE", help="override any scene field")
    r.add_argument("--ideal", action="store_true",
                   help="zero the scene's [imperfections] (the paper's symmetric geometry, for reproduction)")
    r.add_argument("--replicas", type=int, metavar="K",
                   help="run an ensemble of K imperfection draws: ensemble.csv, summary.json, hub_rate_band.png")
    r.add_argument("--seed", type=int, default=0, help="seed of the ensemble's draws")
    r.add_argument("--workers", type=int, help="processes for the ensemble (default: one per core)")
    r.add_argument("--batched", action="store_true",
                   help="run the ensemble's replicas in this process, their simulators advanced together in shared "
                        "kernel calls, one core each (--workers cores); same results")
    r.add_argument("--out", help="output folder, new or empty (default: a new out/SCENE-<time> folder)")
    r.add_argument("--force", action="store_true", help="write into a non-empty --out, replacing its result files")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--animate", action="store_true", help="also write deployment.gif (top view)")
    r.add_argument("--fps", type=int, default=20, help="frames per second of the GIF")
    r.add_argument("--speed", type=float, default=0.5,
                   help="simulated seconds per GIF second")
    c = sub.add_parser("compare", help="compare schedules on the same imperfection draws (ensembles with CIs)")
    c.add_argument("scene", help=f"bundled name {bundled_scenes()} or a TOML path")
    c.add_argument("--schedules", required=True,
                   help=f"comma-separated names {sorted(NAMED)} or schedule .toml files ('t:len' strings: use ';')")
    c.add_argument("--baseline", help="schedule the others are compared with (default: the first)")
    c.add_argument("--replicas", type=int, default=16, help="imperfection draws per schedule")
    c.add_argument("--seed", type=int, default=0, help="seed of the draws")
    c.add_argument("--workers", type=int, help="processes (default: one per core)")
    c.add_argument("--t-end", type=float, help="simulated time, s (default: the scene's)")
    c.add_argument("--set", action="append", metavar="SECTION.FIELD=VALUE", help="override any scene field")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--out", help="output folder, new or empty (default: a new out/compare-<time> folder)")
    c.add_argument("--force", action="store_true", help="write into a non-empty --out, replacing its result files")
    sub.add_parser("scenes", help="list the bundled scenes")
    d = sub.add_parser("demo", help="run the paper's boom and membrane scenes with its schedule into a folder")
    d.add_argument("--out", default="out", help="output folder")
    return p


MAX_FPS = 120
MAX_FRAMES = 5000  # frames of one GIF (a minute of simulation at the defaults is 2400)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.cmd == "scenes":
            for name in bundled_scenes():
                print(f"{name}: {load_scene(name).description}")
            return 0
        if args.cmd == "demo":
            return demo(Path(args.out))
        from .ensembles import check_workers

        check_workers(args.workers, "--workers")
        if args.replicas is not None and args.replicas < 1:
            raise SceneError("--replicas", args.replicas, "an integer >= 1")
        if args.cmd == "run" and not 1 <= args.fps <= MAX_FPS:
            raise SceneError("--fps", args.fps, f"an integer in [1, {MAX_FPS}]")
        if args.cmd == "run" and not (math.isfinite(args.speed) and args.speed > 0.0):
            raise SceneError("--speed", args.speed, "> 0 simulated seconds per GIF second")
        if args.cmd == "run" and args.animate:
            t_end = load_scene(args.scene).run.t_end if args.t_end is None else args.t_end
            if t_end * args.fps / args.speed > MAX_FRAMES:
                raise SceneError("--speed", args.speed, f"at least {t_end * args.fps / MAX_FRAMES:.3g} (t_end x fps / "
                                 f"speed = {t_end * args.fps / args.speed:.3g} frames; at most {MAX_FRAMES})")
        if getattr(args, "batched", False) and args.replicas is None:
            raise SceneError("--batched", True, "with --replicas K (it runs an ensemble's replicas together)")
        if args.cmd == "compare":
            return _cmd_compare(args)
        return _cmd_run(args)
    except _Failed as exc:
        return exc.code
    except SceneError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # an ensemble keeps its finished replicas itself (_cmd_ensemble)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        print("interrupted: nothing written (a run moves its folder into place only when it completes)",
              file=sys.stderr)
        return 130
