"""lanefree from Python: load scenarios, run them as the CLI does, step a
simulation, control vehicles from outside, read every parameter.

    import lanefree
    sc = lanefree.load("scenarios/etoile-20.toml", {"simulation.seed": 3})
    summary = lanefree.run(sc, out="runs/e20-s3")     # the CLI's run directory
    sim = lanefree.Simulation(sc); sim.step(100); sim.state()["v"]

The module is built by the project's CMake into build/python (see docs/python.md);
Python finds it with PYTHONPATH=build/python.
"""

import json
import math

from . import _lanefree
from ._lanefree import ScenarioError, Scenario  # noqa: F401  (re-exported)

__version__ = _lanefree.__version__

__all__ = ["load", "parse", "run", "Simulation", "Scenario", "ScenarioError", "parameters",
           "override_strings", "state_frame", "trips_frame"]


def _toml_value(key, value):
    """A Python value as the TOML text of a --set override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(key, v) for v in value) + "]"
    raise TypeError(f"override {key!r}: expected a number, a bool, a string or a list, "
                    f"got {type(value).__name__}")


def override_strings(overrides):
    """{"speed.v_star": 10} -> ["speed.v_star=10"], the CLI's --set strings
    (a list of such strings is passed through)."""
    if overrides is None:
        return []
    if isinstance(overrides, dict):
        return [f"{k}={_toml_value(k, v)}" for k, v in overrides.items()]
    return [str(o) for o in overrides]


def load(path, overrides=None):
    """The scenario of a TOML file, with overrides {dotted.key: value} checked as
    the CLI's --set; a bad value raises ScenarioError (a ValueError) naming the key."""
    return _lanefree._load(str(path), override_strings(overrides))


def parse(text, overrides=None, name="<string>"):
    """The scenario of TOML text; `name` stands for the file in messages."""
    return _lanefree._parse(text, name, override_strings(overrides))


def run(scenario, out=None, trajectories=True, replay=True, overrides=None):
    """Run a scenario (a Scenario or a path) to completion and write its run
    directory, as `lanefree run` does (the same files, byte for byte; default
    out: runs/<name>). Returns summary.json as a dict, with `run_dir` and the
    one-line verdict under audit.line."""
    if not isinstance(scenario, Scenario):
        scenario = load(scenario, overrides)
    elif overrides:
        raise ValueError("run: overrides go with a path; give them to load() for a Scenario")
    return _lanefree._run(scenario, "" if out is None else str(out), bool(trajectories),
                          bool(replay))


def parameters():
    """Every parameter: a list of {key, type, unit, range, default, derived, meaning}
    (the registry `lanefree params --json` prints)."""
    return _lanefree._parameters()


class Simulation(_lanefree.Simulation):
    """A simulation to advance step by step.

    step(n) advances n steps; time, steps, finished; state() the vehicles on the
    network now as numpy arrays (id, x, y, theta, v, F, delta, phase, ...);
    last_rows() the last step's rows; trips() and audit() as records;
    set_command(id, F, delta) replaces the controllers' command of one vehicle
    for the next step (the audit judges it as any other)."""

    def __init__(self, scenario, overrides=None):
        if not isinstance(scenario, Scenario):
            scenario = load(scenario, overrides)
        super().__init__(scenario)
        self.scenario = scenario

    def set_commands(self, commands):
        """{id: (F, delta)} for the next step."""
        for vid, (F, delta) in commands.items():
            self.set_command(int(vid), float(F), float(delta))


def state_frame(sim):
    """The state as a pandas DataFrame (one row a vehicle)."""
    import pandas as pd
    return pd.DataFrame(sim.state())


def trips_frame(sim):
    """The trips as a pandas DataFrame (one row a trip)."""
    import pandas as pd
    return pd.DataFrame.from_records(sim.trips())
