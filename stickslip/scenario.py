"""Scenario files: a whole experiment as data (TOML), validated before anything runs.

    [robot]       urdf = "arm.urdf" | name = "ur5" | mjcf = "arm.xml";  gravity = [0, 0, -9.81]
                  package_dirs = ["../src"]   (folders of package:// meshes, docs/viewer.md)
                  fixed_base = false;  lock = ["finger_joint"] | { finger_joint = 0.01 }
                  effort_limits = "urdf" | [87, 87, 12] | { joint1 = 87, default = 12 }
                  position_limits = "warn" | "stop"   (hard stops, docs/robots.md)
    [friction]    model = "coulomb_viscous";  a = 0.5;  b = [0.1, 0.2]; ...
    [controller]  type = "pd_gravity";  kp = 40;  kv = 30;  nominal_masses = [...]
                  gravity = "estimated";  gravity_estimation = { resolution = 1e-4 }
    [reference]   type = "setpoint";  q = [0, 0]
    [initial]     q = [1.0, 0.65];  v = [0, 0]
    [simulation]  duration = 5;  method = "event";  dt = 1e-3; ...

Every table and key is checked: unknown ones are errors that name the closest valid
choice, per-joint lists must have the robot's ``nv`` values, numbers must be finite.
Any per-joint value may be a table by joint name instead of a list,
``kp = { shoulder_pan_joint = 400, default = 100 }`` (:func:`~.params.named_joint_values`).
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .controllers import CONTROLLERS, Controller, make_controller
from .exceptions import ParameterError, ScenarioError, StickslipError, UnknownNameError
from .friction import FRICTION_MODELS, Friction, make_friction
from .params import Param, joint_vector, name_joint_tables
from .reference import REFERENCES, Reference
from .results import Trajectory
from .results.io import tomllib
from .robot import Robot
from .robot.catalog import with_package_dirs
from .robot.limits import effort_limit
from .simulation import ClosedLoop, SimulationOptions, simulate
from .simulation.plan import check_stops

if TYPE_CHECKING:
    from .results import BatchTrajectory

TOP_LEVEL_KEYS = {"title": str, "description": str}
FIXED_TABLES = {
    "robot": ("urdf", "name", "mjcf", "gravity", "package_dirs", "fixed_base", "lock",
              "effort_limits", "position_limits"),
    "initial": ("q", "v"),
    "simulation": tuple(f.name for f in fields(SimulationOptions)),
}
TABLES = ("robot", "friction", "controller", "reference", "initial", "simulation")
CONTROLLER_MODEL_KEYS = ("nominal_robot", "nominal_masses")
GRAVITY_SOURCES = ("model", "estimated")
MAX_POSITION = 1e6  # [rad or m] largest |initial.q| (a float64 angle keeps ~1e-10 rad there)
ROBOT_SOURCES = ("urdf", "name", "mjcf")


@dataclass
class Scenario:
    """A validated experiment, ready to run.

    Attributes:
        data: the scenario's tables as given (plain Python values).
        robot, friction, controller, reference: the built objects (bound to the robot).
        q0, v0: initial state, shape (nv,).
        options: simulation options.
        source: the file it was read from, if any (relative paths are taken from its folder).
        text: the file's text, while the scenario is unchanged from it.
        effort_limit: the actuators' effort limits ``[robot] effort_limits``, (nv,), inf
            where none; None: the torque does not saturate.
    """

    data: dict
    robot: Robot
    friction: Friction
    controller: Controller
    reference: Reference
    q0: Any
    v0: Any
    options: SimulationOptions
    source: Path | None = None
    text: str | None = None
    estimates: dict = field(default_factory=dict, repr=False)
    effort_limit: np.ndarray | None = None

    # ------------------------------------------------------------ loading
    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> Scenario:
        """Read and validate a scenario file."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8-sig")  # a BOM from Windows editors is fine
        except FileNotFoundError:
            raise ScenarioError(f"scenario file not found: {path}") from None
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"{path}: cannot read: {exc}") from None
        try:
            data = loads_toml(text, str(path))
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"{path}: malformed TOML: {exc}") from None
        scenario = cls.from_dict(data, base_dir=path.resolve().parent, source=path)
        scenario.text = text
        return scenario

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base_dir: str | os.PathLike | None = None,
                  source: Path | None = None, *, batched: bool = False,
                  estimates: dict | None = None) -> Scenario:
        """Validate and build a scenario from its tables (``base_dir`` anchors relative paths).

        Nothing is simulated here: a ``gravity = "estimated"`` controller gets an
        estimate that is measured when a run first needs it
        (:class:`~stickslip.identification.on_demand.OnDemandEstimate`).

        ``batched`` admits per-copy parameters of shape ``(B, nv)`` (for :meth:`run_batch`);
        a scenario file describes one arm and may not have them. ``estimates`` is the
        cache of gravity estimates shared with the scenarios derived from this one.
        """
        estimates = {} if estimates is None else estimates
        where = str(source) if source is not None else "scenario"
        if not isinstance(data, Mapping):
            raise ScenarioError(f"{where}: a scenario is a table of tables ([robot], "
                                f"[friction], ...), got {type(data).__name__} {data!r:.80}")
        data = copy.deepcopy(dict(data))
        base = Path(base_dir) if base_dir is not None else Path.cwd()
        _check_layout(data, where)
        section = "robot"
        try:
            robot = _build_robot(data.get("robot", {}), base, where)
            effort = _effort_limit(data.get("robot", {}), robot)
            section = "friction"
            friction = _build_friction(data.get("friction", {}), robot, batched)
            section = "controller"
            controller = _build_controller(data.get("controller", {}), robot, base, friction,
                                           batched)
            _set_gravity(controller, data, robot, friction, base, estimates)
            section = "reference"
            reference = _build_reference(data.get("reference", {}), robot)
            section = "initial"
            init = data.get("initial", {})
            q0 = joint_vector("initial", "q", init.get("q", 0.0), robot.nv, robot.joint_names)
            v0 = joint_vector("initial", "v", init.get("v", 0.0), robot.nv, robot.joint_names)
            section = "simulation"
            options = SimulationOptions(**data.get("simulation", {}))
            section = "initial"
            _check_state(q0, v0, options, robot)
            section = "robot"
            try:
                check_stops(ClosedLoop(robot, friction, controller, reference), q0, options)
            except ParameterError as exc:
                raise ScenarioError(str(exc)) from None
        except StickslipError as exc:
            raise _with_context(exc, f"{where}: [{section}]") from None
        except TypeError as exc:  # e.g. a table where a number was expected
            raise ScenarioError(f"{where}: [{section}]: {exc}") from None
        scenario = cls(data, robot, friction, controller, reference, q0, v0, options, source)
        scenario.estimates, scenario.effort_limit = estimates, effort
        return scenario

    # ------------------------------------------------------------ running
    @property
    def loop(self) -> ClosedLoop:
        return ClosedLoop(self.robot, self.friction, self.controller, self.reference,
                          self.effort_limit)

    def run(self, observers: Sequence = (), **overrides: Any) -> Trajectory:
        """Simulate; keyword arguments override ``[simulation]`` options (``method="timestep"``)."""
        options = self.options.with_(**overrides) if overrides else self.options
        return simulate(self.loop, self.q0, self.v0, options, observers)

    def run_batch(self, q0: Any = None, v0: Any = None, params: Mapping[str, Any] | None = None,
                  threads: int = 1, record_torques: bool = True,
                  **overrides: Any) -> BatchTrajectory:
        """Simulate B copies at once with the ``timestep`` method (see
        :mod:`stickslip.simulation.batch`).

        Args:
            q0, v0: initial states, (B, nv), or (nv,) / None (the scenario's) for all.
            params: per-copy values of ``[friction]`` / ``[controller]`` parameters by
                dotted key, each (B,) (one value per copy, every joint) or (B, nv),
                e.g. ``{"controller.kp": kp, "friction.a": a}``.
            threads: threads for Pinocchio's ``abaInParallel`` / ``rneaInParallel``.
            record_torques: also record ``tau`` and ``tau_friction`` (False: the state
                only, NaN there, and no ``G`` to compute for them).
            **overrides: ``[simulation]`` options (``duration``, ``dt``, ``output_dt``).

        Returns:
            A :class:`~stickslip.results.batch_trajectory.BatchTrajectory` (leading batch axis).
            The run uses ``method = "timestep"`` whatever the scenario's method.
        """
        from .simulation.batch import simulate_batch

        nv, names = self.robot.nv, self.robot.joint_names
        changes = _batch_params(params or {}, nv)
        sizes = {len(v) for v in changes.values()}
        states = {}
        for key, value, default in (("q0", q0, self.q0), ("v0", v0, self.v0)):
            arr = np.array(default if value is None else value, dtype=float)
            if arr.ndim == 2:
                sizes.add(arr.shape[0])
            elif arr.ndim != 1:
                raise ScenarioError(f"run_batch: '{key}' must be (B, nv) or (nv,), got shape "
                                    f"{arr.shape}")
            if arr.shape[-1] != nv or not np.all(np.isfinite(arr)):
                raise ScenarioError(f"run_batch: '{key}' needs {nv} finite values per copy "
                                    f"({', '.join(names)}), got shape {arr.shape}")
            states[key] = arr
        if len(sizes) != 1:
            raise ScenarioError("run_batch: the batch size is " + (
                "not given: pass q0 or v0 of shape (B, nv), or params arrays" if not sizes
                else f"ambiguous: q0, v0 and params have lengths {sorted(sizes)}"))
        B = sizes.pop()
        if B < 1:
            raise ScenarioError("run_batch: the batch is empty")
        q0b, v0b = (np.broadcast_to(states[k], (B, nv)).copy() for k in ("q0", "v0"))
        scenario = self.with_values(changes, batched=True) if changes else self
        if overrides.get("method", "timestep") != "timestep":
            raise ScenarioError(f"run_batch simulates with method = 'timestep', not "
                                f"{overrides['method']!r}")
        options = scenario.options.with_(**{**overrides, "method": "timestep"})
        return simulate_batch(scenario.loop, q0b, v0b, options, threads=threads,
                              params={k: np.asarray(v) for k, v in (params or {}).items()},
                              record_torques=record_torques)

    def with_values(self, changes: Mapping[str, Any], *, batched: bool = False) -> Scenario:
        """A new scenario with dotted keys replaced, e.g. ``{"controller.alpha": 1e4}``.

        A value of ``None`` removes the key (TOML has no null), e.g. to drop a
        parameter the new ``controller.type`` does not take. ``batched`` admits per-copy
        ``(B, nv)`` values (see :meth:`from_dict`).
        """
        data = copy.deepcopy(self.data)
        for dotted, value in changes.items():
            table, _, key = dotted.partition(".")
            if not key:
                raise ScenarioError(f"override '{dotted}': use table.key, e.g. controller.kp")
            if table not in TABLES:
                raise UnknownNameError("scenario table", table, TABLES)
            if value is None:
                data.get(table, {}).pop(key, None)
            else:
                data.setdefault(table, {})[key] = value
        base = self.source.resolve().parent if self.source else None
        return Scenario.from_dict(data, base_dir=base, source=self.source, batched=batched,
                                  estimates=self.estimates)

    def to_toml(self) -> str:
        """The scenario as TOML: the original file's text if unchanged, else its tables."""
        return self.text if self.text is not None else dumps_toml(self.data)


def _batch_params(params: Mapping[str, Any], nv: int) -> dict[str, np.ndarray]:
    """Per-copy parameter arrays as (B, 1) or (B, nv), keyed for :meth:`Scenario.with_values`."""
    out = {}
    for dotted, value in params.items():
        table, _, key = str(dotted).partition(".")
        if table not in ("friction", "controller") or not key:
            raise ScenarioError(f"run_batch: params key '{dotted}': per-copy values are "
                                "possible for [friction] and [controller] parameters "
                                "(e.g. 'controller.kp')")
        if key in ("model", "type") + CONTROLLER_MODEL_KEYS:
            raise ScenarioError(f"run_batch: params key '{dotted}' cannot vary per copy")
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError):
            raise ScenarioError(f"run_batch: params '{dotted}' must be numbers") from None
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2 or arr.shape[1] not in (1, nv):
            raise ScenarioError(f"run_batch: params '{dotted}' must be (B,) or (B, {nv}), "
                                f"got shape {np.shape(value)}")
        out[dotted] = arr
    return out


# ---------------------------------------------------------------- builders
def _check_layout(data: dict, where: str) -> None:
    for key, value in data.items():
        if key in TOP_LEVEL_KEYS:
            if not isinstance(value, TOP_LEVEL_KEYS[key]):
                raise ScenarioError(f"{where}: '{key}' must be a string")
            continue
        if key not in TABLES:
            raise _with_context(UnknownNameError("table", f"[{key}]" if isinstance(value, dict)
                                                 else key, [f"[{t}]" for t in TABLES]
                                                 + list(TOP_LEVEL_KEYS)), where)
        if not isinstance(value, dict):
            raise ScenarioError(f"{where}: '{key}' must be a table [{key}], got {value!r}")
    for table, keys in FIXED_TABLES.items():
        for key in data.get(table, {}):
            if key not in keys:
                raise _with_context(UnknownNameError(f"key in [{table}]", key, keys), where)


def _build_robot(table: dict, base: Path, where: str) -> Robot:
    given = [k for k in ROBOT_SOURCES if k in table]
    if len(given) != 1:
        raise ScenarioError("give exactly one of 'urdf' (a path), 'name' (a robots/ stem or "
                            "example-robot-data name) or 'mjcf' (a MuJoCo XML path)"
                            + (f", not {' and '.join(given)}" if given else ""))
    spec = table[given[0]]
    if not isinstance(spec, str):
        raise ScenarioError(f"'{given[0]}' must be a string, got {spec!r}")
    dirs = table.get("package_dirs", [])
    if isinstance(dirs, str):
        dirs = [dirs]
    if not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
        raise ScenarioError(f"'package_dirs' must be a list of folders, got {dirs!r:.80}")
    fixed_base = table.get("fixed_base", False)
    if not isinstance(fixed_base, bool):
        raise ScenarioError(f"'fixed_base' must be true or false, got {fixed_base!r}")
    options = dict(gravity=table.get("gravity"), base_dir=base, fixed_base=fixed_base,
                   lock=table.get("lock"))
    if given[0] == "mjcf":
        robot = Robot.from_mjcf(spec, **options)
    else:
        robot = Robot.load(spec, **options)
    robot.set_position_limits(table.get("position_limits", "warn"))
    if dirs:  # relative to the scenario's folder, searched before the URDF's own
        robot.source = with_package_dirs(robot.source, dirs, base)
    return robot


def _effort_limit(table: dict, robot: Robot) -> np.ndarray | None:
    """``effort_limits`` (:func:`~stickslip.robot.limits.effort_limit`), None if not given."""
    if "effort_limits" not in table:
        return None
    try:
        return effort_limit(robot, table["effort_limits"])
    except (ParameterError, UnknownNameError) as exc:
        raise ScenarioError(str(exc)) from None  # (the message names the key)


def _build_friction(table: dict, robot: Robot, batched: bool = False) -> Friction:
    params = dict(table)
    model = params.pop("model", "none")
    if not isinstance(model, str):
        raise ScenarioError(f"'model' must be a string, got {model!r}")
    if model not in FRICTION_MODELS:
        raise UnknownNameError("friction model", model, FRICTION_MODELS)
    _check_keys(f"key in [friction] of model '{model}':", params,
                FRICTION_MODELS[model].params, ("model",))
    params = name_joint_tables(f"friction '{model}'", params, FRICTION_MODELS[model].params,
                               robot.joint_names)
    friction = make_friction(model, robot, **params)
    if not batched:
        _check_not_batched(f"friction '{model}'", friction.values)
    return friction


def _build_controller(table: dict, robot: Robot, base: Path, friction: Friction,
                      batched: bool = False) -> Controller:
    params = dict(table)
    kind = params.pop("type", "pd_gravity")
    if not isinstance(kind, str):
        raise ScenarioError(f"'type' must be a string, got {kind!r}")
    if kind not in CONTROLLERS:
        raise UnknownNameError("controller type", kind, CONTROLLERS)
    _check_keys(f"key in [controller] of type '{kind}':", params, CONTROLLERS[kind].params,
                ("type", "gravity", "gravity_estimation") + CONTROLLER_MODEL_KEYS)
    model_keys = {k: params.pop(k) for k in CONTROLLER_MODEL_KEYS if k in params}
    for key in ("gravity", "gravity_estimation"):  # read by _set_gravity
        params.pop(key, None)
    params = name_joint_tables(f"controller '{kind}'", params, CONTROLLERS[kind].params,
                               robot.joint_names)
    if params.get("friction") == "plant" and any(
            p.name == "friction" for p in CONTROLLERS[kind].params):
        params["friction"] = friction  # the controller believes the plant's own model
    controller = make_controller(kind, **params)
    if not batched:
        _check_not_batched(f"controller '{kind}'", controller.values)
    controller.bind(robot, model=nominal_model(robot, model_keys, base))
    return controller


def _set_gravity(controller: Controller, data: dict, robot: Robot, friction: Friction,
                 base: Path, estimates: dict) -> None:
    """``gravity = "estimated"``: the controller compensates Appendix A's estimate, built
    on first use and shared by every scenario with the same robot, friction, nominal
    model and estimation settings."""
    table = data.get("controller", {})
    gravity = table.get("gravity", "model")
    estimation = table.get("gravity_estimation")
    if gravity not in GRAVITY_SOURCES:
        raise UnknownNameError("'gravity' source", gravity, GRAVITY_SOURCES)
    if estimation is not None and gravity != "estimated":
        raise ScenarioError("'gravity_estimation' is given but 'gravity' is not \"estimated\"")
    if gravity == "model":
        return
    if not controller.uses_gravity:
        users = sorted(k for k, c in CONTROLLERS.items() if c.uses_gravity)
        raise ScenarioError(f"controller '{controller.name}' has no gravity term, so 'gravity' "
                            f"does not apply; it does to {', '.join(users)}")
    if estimation is None:
        estimation = {}
    if not isinstance(estimation, dict):
        raise ScenarioError(f"'gravity_estimation' must be a table, got {estimation!r}")
    from .identification.on_demand import OnDemandEstimate

    inputs = [data.get("robot", {}), data.get("friction", {}), str(base),
              {k: table[k] for k in CONTROLLER_MODEL_KEYS if k in table}, estimation]
    key = json.dumps(inputs, sort_keys=True, default=repr)
    controller.gravity_model = OnDemandEstimate(robot, friction, controller.model, estimation,
                                                key, estimates)


def _check_keys(what: str, params: Mapping[str, Any], specs: Sequence[Param],
                table_keys: Sequence[str]) -> None:
    """Every key is one of the model's parameters or one of the table's own keys."""
    valid = [p.name for p in specs] + list(table_keys)
    for key in params:
        if key not in valid:
            raise UnknownNameError(what, key, valid)


def _check_not_batched(owner: str, values: Mapping[str, Any]) -> None:
    """A scenario runs one arm: per-joint values are a number or a flat list, never nested."""
    for name, value in values.items():
        if isinstance(value, np.ndarray) and value.ndim > 1:
            raise ParameterError(
                f"{owner}: '{name}' must be one number or a list with one number per joint, "
                f"got a nested list of shape {value.shape}")


def nominal_model(robot: Robot, keys: Mapping[str, Any], base: Path | None = None) -> Robot | None:
    """The controller's model: another URDF (``nominal_robot``) and/or other joint masses."""
    if not keys:
        return None
    model = robot
    if "nominal_robot" in keys:
        spec = keys["nominal_robot"]
        if not isinstance(spec, str):
            raise ScenarioError(f"'nominal_robot' must be a string, got {spec!r}")
        model = Robot.load(spec, gravity=robot.gravity, base_dir=base,  # the plant's joints
                           fixed_base=robot.fixed_base is not None,
                           lock=robot.locked_joints or None)
        if model.nv != robot.nv:
            raise ScenarioError(f"'nominal_robot' {spec!r} has nv = {model.nv}, the plant has "
                                f"nv = {robot.nv}")
    if "nominal_masses" in keys:
        masses = joint_vector("controller", "nominal_masses", keys["nominal_masses"], robot.nv,
                              robot.joint_names)
        model = model.with_joint_masses(masses)
    return model


def _check_state(q0: np.ndarray, v0: np.ndarray, options: SimulationOptions,
                 robot: Robot) -> None:
    """An initial state the dynamics can compute with: ``|q| <= MAX_POSITION`` (beyond, a
    float64 angle has lost its digits and gains times errors overflow) and ``|v| <=
    max_velocity`` (else the run would count as diverged before its first step)."""
    for key, values, limit, why in (
            ("q", q0, MAX_POSITION, "the largest joint position stickslip computes with"),
            ("v", v0, options.max_velocity, "[simulation] max_velocity")):
        worst = int(np.argmax(np.abs(values)))
        if abs(values[worst]) > limit:
            raise ScenarioError(f"'{key}' of joint '{robot.joint_names[worst]}' is "
                                f"{values[worst]:g}, beyond {limit:g} ({why})")


def _build_reference(table: dict, robot: Robot) -> Reference:
    params = dict(table)
    kind = params.pop("type", "setpoint")
    cls = REFERENCES.get(kind) if isinstance(kind, str) else None
    if cls is None:
        raise UnknownNameError("reference type", kind, REFERENCES)
    _check_keys(f"key in [reference] of type '{kind}':", params, cls.params, ("type",))
    params = name_joint_tables(f"reference '{kind}'", params, cls.params, robot.joint_names)
    return cls(robot.nv, robot.joint_names, **params)


def _with_context(exc: StickslipError, where: str) -> StickslipError:
    exc.args = (f"{where}: {exc}",) + exc.args[1:]
    return exc


# --------------------------------------------------------------- TOML input
def loads_toml(text: str, where: str) -> dict:
    """``tomllib.loads``, with values nested too deeply to parse a :class:`ScenarioError`.

    Raises:
        tomllib.TOMLDecodeError: malformed TOML.
        ScenarioError: arrays or tables nested too deeply (``RecursionError`` inside
            the parser), naming ``where`` the text came from.
    """
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(f"{where}: values nested too deeply to parse (arrays or tables "
                            "inside each other hundreds of levels deep)") from None


# -------------------------------------------------------------- TOML output
def dumps_toml(data: Mapping[str, Any]) -> str:
    """Minimal TOML writer for scenario data (scalars, strings, lists, one level of tables)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, values in data.items():
        if isinstance(values, dict):
            lines += ["", f"[{table}]"]
            lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):  # JSON's escapes (\n, \", \uXXXX) are valid TOML; DEL is not
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    if hasattr(value, "tolist"):
        return _toml_value(value.tolist())
    if isinstance(value, float):
        if value != value:
            return "nan"
        if value in (float("inf"), float("-inf")):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return str(value)
