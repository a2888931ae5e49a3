"""Where the simulation loop's time goes, per system: the loop of simulate() (fig7_from_right,
replay off: build_diagram, then Simulator.AdvanceTo in simulate()'s steps) run under cProfile in a
child process, with the camera frames in the worker (the default) and in the simulation's process
(where the camera chain's systems run too), each beside the same loop run without the profiler.

The profile's own time of every function is charged to the system whose callback it ran in: a
function of the drake_srs package called by pydrake (Drake's framework calling a system back, at
an output port's Eval or an event) starts a callback, and the callback belongs to the public
class of drake_srs.systems whose source lines hold it; what it calls (the perception, control and
kinematics functions, numpy, port Evals of Drake's own systems) is charged to it unless it is
itself such a callback; a system's time is shown in two parts, its Python and its calls into
Drake (the Drake systems upstream of a port it evaluates: the render for Sr4000Emulator). Code
of drake_srs outside those classes gets an "other: <file>" row, so that no callback drops out of
the table whatever its name; the time in no callback (the plant's step, SceneGraph, Drake's
framework: C++) is "the rest". The profiler's own cost per call is
measured first (an empty Python function and a builtin, with and without it) and taken off,
and the corrected loop is printed beside the unprofiled one. Also: the cumulative time of each
public function of drake_srs.perception, drake_srs.control and drake_srs.kinematics inside the
loop, and the top functions by own and cumulative time.

    python bench/simulation_profile.py [--out bench/results] [--quick]
"""

from __future__ import annotations

import cProfile
import inspect
import io
import os
import pstats
import time
from pathlib import Path

import harness

NAME = "simulation_profile"
SCENARIO = "fig7_from_right"
CAMERA_MODES = (True, False)
"""The camera frames in the worker (the default), then in the simulation's process."""
QUICK_OVERRIDES = ["duration_s=1.0"]
TIMEOUT_S = 600
REST = "the rest: plant step, SceneGraph, framework (C++)"
RECURSION = "unattributed (recursion)"
MATH_PACKAGES = ("drake_srs.perception", "drake_srs.control", "drake_srs.kinematics")
COMPONENTS = {
    "CameraModule": "camera module", "TofCamera": "camera module", "Sr4000Emulator": "camera module",
    "JumpEdgeFilter": "camera module", "SelfFilter": "camera module", "CubeWorldBuilder": "camera module",
    "ObstacleExtractor": "camera module", "ObstacleHold": "camera module",
    "TrajectoryGenerator": "robot module", "ArmAngleController": "robot module", "AnalyticIk": "robot module",
    "ObstacleMotion": "obstacle motion",
}
"""The component of each public system; any other row is "other"."""
CALIBRATION_CALLS = 200_000


# --- the profiler's cost per call ---------------------------------------------------------------

def _nothing():
    pass


def _python_calls(n):
    for _ in range(n):
        _nothing()


def _builtin_calls(n):
    empty = ()
    for _ in range(n):
        len(empty)


def profiler_cost_s(n: int = CALIBRATION_CALLS) -> dict:
    """Seconds the profiler adds per call of a Python function and of a builtin (the best of three
    with and without it)."""
    cost = {}
    for kind, loop in (("python", _python_calls), ("builtin", _builtin_calls)):
        plain, profiled = [], []
        for _ in range(3):
            start = time.perf_counter()
            loop(n)
            plain.append(time.perf_counter() - start)
            profiler = cProfile.Profile()
            start = time.perf_counter()
            profiler.runcall(loop, n)
            profiled.append(time.perf_counter() - start)
        cost[kind] = max(0.0, (min(profiled) - min(plain)) / n)
    return cost


# --- charging the profile to systems --------------------------------------------------------------

def public_systems(present: set[str] | None = None) -> dict[str, list[tuple[int, int, str]]]:
    """file -> [(first line, last line, row)] of the classes drake_srs.systems exports and of
    the drake_srs classes they inherit from; a base's row names every exported class that
    inherits it ("CameraModule / ObstacleHold"), narrowed to those in `present` (the class
    names in the diagrams profiled) where that leaves any."""
    import drake_srs.systems as systems

    names = getattr(systems, "__all__", None) or [n for n in vars(systems) if not n.startswith("_")]
    users: dict = {}
    for name in names:
        value = getattr(systems, name)
        if isinstance(value, type) and value.__module__.startswith("drake_srs"):
            for cls in value.__mro__:
                if cls.__module__.startswith("drake_srs"):
                    users.setdefault(cls, set()).add(name)
    spans: dict = {}
    for cls, classes in users.items():
        lines, first = inspect.getsourcelines(cls)
        shown = (classes & present if present else set()) or classes
        spans.setdefault(os.path.realpath(inspect.getsourcefile(cls)), []).append(
            (first, first + len(lines) - 1, " / ".join(sorted(shown))))
    return spans


def class_names(diagram) -> set[str]:
    """The class names of every system in a diagram and in its sub-diagrams."""
    from pydrake.systems.framework import Diagram

    names = set()
    for system in diagram.GetSystems():
        names.add(type(system).__name__)
        if isinstance(system, Diagram):
            names |= class_names(system)
    return names


class Charges:
    """The own time of a cProfile's functions charged to systems (see the module's docstring)."""

    def __init__(self, stats: pstats.Stats, cost_per_call: dict, present: set[str] | None = None):
        import drake_srs

        self.stats = stats.stats  # (file, line, name) -> (cc, nc, tottime, cumtime, {caller: (cc, nc, tt, ct)})
        self.package = Path(drake_srs.__file__).resolve().parent
        self.spans = public_systems(present)
        self.cost = cost_per_call
        self.memo: dict = {}
        self.visiting: set = set()

    def in_package(self, key) -> bool:
        return key[0] != "~" and Path(key[0]).resolve().is_relative_to(self.package)

    def framework(self, caller) -> bool:
        """Drake's framework (a pydrake builtin or Python file): a drake_srs function it calls is
        a callback."""
        return "pydrake" in (caller[2] if caller[0] == "~" else caller[0])

    def label(self, key) -> str:
        path = os.path.realpath(key[0])
        holding = [(last - first, row) for first, last, row in self.spans.get(path, ()) if first <= key[1] <= last]
        return min(holding)[1] if holding else f"other: {Path(path).relative_to(self.package)}"

    def via(self, key, caller) -> dict:
        """Where the time of `key`, when called by `caller`, is charged: {row: fraction}."""
        if self.in_package(key) and self.framework(caller):
            return {self.label(key): 1.0}
        upward = self.upward(caller)
        if self.in_package(key) and REST in upward:  # called by neither a system nor the framework
            upward = {**upward, self.label(key): upward.get(self.label(key), 0.0) + upward.pop(REST)}
        return upward

    def upward(self, key) -> dict:
        """Where time spent in `key` is charged, from its callers weighted by their cumulative time."""
        if key in self.memo:
            return self.memo[key]
        if key in self.visiting:
            return {RECURSION: 1.0}
        self.visiting.add(key)
        result = self.split(key, weight=3)
        self.visiting.discard(key)
        self.memo[key] = result
        return result

    def split(self, key, weight: int) -> dict:
        callers = self.stats[key][4] if key in self.stats else {}
        if not callers:
            return {self.label(key): 1.0} if self.in_package(key) else {REST: 1.0}
        weights = {caller: edge[weight] for caller, edge in callers.items()}
        if sum(weights.values()) <= 0.0:
            weights = {caller: edge[1] for caller, edge in callers.items()}
        total = sum(weights.values()) or 1.0
        result: dict = {}
        for caller, w in weights.items():
            for row, fraction in self.via(key, caller).items():
                result[row] = result.get(row, 0.0) + fraction * w / total
        return result

    def rows(self) -> tuple[dict, dict]:
        """{(row, part): seconds} of the profile's own time less the profiler's cost per call, part
        "drake" for the time in Drake's calls (a port's Eval: the Drake systems upstream, such as
        the render) and "python" for the rest, and {row: callbacks} (the framework's calls of
        the row's functions)."""
        seconds, calls = {}, {}
        for key, (_, nc, own, _, callers) in self.stats.items():
            corrected = own - nc * self.cost["builtin" if key[0] == "~" else "python"]
            part = "drake" if self.framework(key) else "python"
            for row, fraction in self.split(key, weight=2).items():
                seconds[row, part] = seconds.get((row, part), 0.0) + fraction * corrected
            if self.in_package(key):
                entries = sum(edge[1] for caller, edge in callers.items() if self.framework(caller))
                if entries or not callers:
                    calls[self.label(key)] = calls.get(self.label(key), 0) + (entries or nc)
        return seconds, calls


def public_functions(stats: pstats.Stats, loop_s: float) -> list[dict]:
    """Calls and cumulative seconds (under the profiler) of each public function of the math
    packages that ran in the loop; they nest (robot_module_step holds controller_tick)."""
    import importlib

    where = {}
    for package in MATH_PACKAGES:
        module = importlib.import_module(package)
        for name in getattr(module, "__all__", ()):
            function = inspect.unwrap(getattr(module, name))
            if inspect.isfunction(function):
                code = function.__code__
                where[(code.co_filename, code.co_firstlineno, code.co_name)] = f"{package}.{name}"
    rows = []
    for key, name in where.items():
        if key in stats.stats:
            _, calls, _, cumulative, _ = stats.stats[key]
            rows.append({"function": name, "calls": int(calls), "cumulative_s": float(cumulative),
                         "share": float(cumulative / loop_s), "us_per_call": 1e6 * cumulative / max(1, calls)})
    return sorted(rows, key=lambda r: r["cumulative_s"], reverse=True)


def component_of(row: str) -> str:
    """COMPONENTS' component of a row ("A / B": A's and B's, if they agree), else "other"."""
    if row == REST:
        return REST
    components = {COMPONENTS.get(name, "other") for name in row.split(" / ")}
    return components.pop() if len(components) == 1 else "other"


# --- the child process ----------------------------------------------------------------------------

def loop_in_child(scenario: str, camera_worker: bool, profile: bool, overrides: list[str]) -> dict:
    """In the child process: build the diagram, then the loop of simulate(), profiled or not."""
    from pydrake.systems.analysis import Simulator

    from drake_srs.diagram import build_diagram
    from drake_srs.scenario import load_scenario

    cost = profiler_cost_s() if profile else None
    loaded = load_scenario(scenario, overrides)
    built = build_diagram(loaded, camera="worker" if camera_worker else "in_process")
    present = class_names(built.diagram)
    scene = getattr(built.camera_frames, "scene", None)  # the in-process frame source's camera scene
    if scene is not None:
        present |= class_names(scene.diagram)
    try:
        simulator = Simulator(built.diagram)
        simulator.Initialize()
        profiler = cProfile.Profile() if profile else None
        if profiler is not None:
            profiler.enable()
        loop_s = harness.advance_as_simulate(simulator, loaded.duration_s)
        if profiler is not None:
            profiler.disable()
    finally:
        built.camera_frames.close()
    result = {"scenario": scenario, "camera_worker": camera_worker, "duration_s": loaded.duration_s,
              "loop_s": loop_s}
    if profiler is None:
        return result
    stats = pstats.Stats(profiler, stream=io.StringIO())
    seconds, calls = Charges(stats, cost, present).rows()
    corrected_s = sum(seconds.values())
    systems = []
    for row in {row for row, _ in seconds}:
        python_s, drake_s = seconds.get((row, "python"), 0.0), seconds.get((row, "drake"), 0.0)
        systems.append({"system": row, "component": component_of(row),
                        "calls": calls.get(row, 0), "python_s": python_s, "drake_s": drake_s,
                        "seconds": python_s + drake_s, "share": (python_s + drake_s) / corrected_s,
                        "us_per_call": 1e6 * (python_s + drake_s) / calls[row] if calls.get(row) else None})
    systems.sort(key=lambda r: r["seconds"], reverse=True)
    components: dict = {"other": 0.0}  # always shown: what no public system holds
    for row in systems:
        components[row["component"]] = components.get(row["component"], 0.0) + row["seconds"]
    return {**result, "profiler_cost_per_call_us": {k: 1e6 * v for k, v in cost.items()},
            "calls_profiled": int(sum(v[1] for v in stats.stats.values())),
            "loop_s_corrected": corrected_s,
            "components": [{"component": name, "seconds": s, "share": s / corrected_s}
                           for name, s in sorted(components.items(), key=lambda kv: kv[1], reverse=True)],
            "systems": systems,
            "public_functions": public_functions(stats, loop_s),
            "top_own": harness.top_costs(profiler),
            "top_cumulative": harness.top_costs(profiler, n=25, key="cumulative_s")}


# --- the bench -----------------------------------------------------------------------------------

def camera_label(camera_worker: bool) -> str:
    return "camera frames in the worker" if camera_worker else "camera frames in this process"


def print_profile(plain: dict, profiled: dict) -> None:
    label = camera_label(profiled["camera_worker"])
    cost = profiled["profiler_cost_per_call_us"]
    print(f"\n{SCENARIO}, replay off, {label}, {profiled['duration_s']:.0f} s simulated: the loop took "
          f"{plain['loop_s']:.2f} s without the profiler (realtime factor {plain['duration_s'] / plain['loop_s']:.2f}), "
          f"{profiled['loop_s']:.2f} s under cProfile, {profiled['loop_s_corrected']:.2f} s less its cost "
          f"({cost['python']:.2f} µs a Python call, {cost['builtin']:.2f} µs a builtin, "
          f"{profiled['calls_profiled']} calls)")
    harness.print_table(f"Where the loop goes ({label}), per component (profiled, less the profiler's cost)", [
        (c["component"], f"{c['seconds']:.2f}", f"{100 * c['share']:.1f} %") for c in profiled["components"]],
        ("component", "s", "share of loop"))
    harness.print_table("... per system: its callbacks and all they call that is not a callback (Python; Drake's "
                        "calls, e.g. a port's Eval)", [
        (r["system"], r["calls"], f"{r['python_s']:.3f}", f"{r['drake_s']:.3f}", f"{r['seconds']:.3f}",
         f"{100 * r['share']:.1f} %", "" if r["us_per_call"] is None else f"{r['us_per_call']:.0f}")
        for r in profiled["systems"] if abs(r["share"]) >= 0.001],
        ("system", "callbacks", "Python s", "Drake s", "s", "share of loop", "µs per callback"))
    harness.print_table("Public functions of drake_srs.perception / control / kinematics in the loop "
                        "(cumulative, under cProfile; they nest)", [
        (r["function"], r["calls"], f"{r['cumulative_s']:.3f}", f"{100 * r['share']:.1f} %", f"{r['us_per_call']:.0f}")
        for r in profiled["public_functions"]], ("function", "calls", "s", "share of profiled loop", "µs per call"))
    harness.print_profile(f"cProfile ({label}), top own time", profiled["top_own"], "loop")


def run(out_dir: str) -> dict:
    bench = harness.BenchRun(NAME)
    overrides = QUICK_OVERRIDES if harness.quick() else []
    results = {"scenario": SCENARIO, "overrides": overrides, "loops": []}
    for camera_worker in CAMERA_MODES:
        print(f"\nprofiling the loop ({camera_label(camera_worker)}): two child processes ...", flush=True)
        plain, profiled = (harness.run_child(NAME, "loop_in_child", TIMEOUT_S, scenario=SCENARIO,
                                             camera_worker=camera_worker, profile=profile, overrides=overrides)
                           for profile in (False, True))
        print_profile(plain, profiled)
        results["loops"].append({"camera_worker": camera_worker, "loop_s_unprofiled": plain["loop_s"],
                                 "realtime_factor_unprofiled": plain["duration_s"] / plain["loop_s"], **profiled})
    return bench.finish(out_dir, results)


def main(argv=None):
    harness.main(run, __doc__, argv)


if __name__ == "__main__":
    main()
