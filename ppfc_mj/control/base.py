"""The controller interface and the registry that ``controller.kind`` selects from.

A controller sees only what drones can measure and share (:class:`Measurement`, over the
topology) and their desired states (:class:`Desired`); it never sees the plant's truth. It is
built from a :class:`ControllerContext` (the built scenario's topology, funnel, nominal model
and control period) and its own parameter record, and each control step the closed loop calls
:meth:`Controller.compute` (desired wrench), allocates the wrench to the rotors, and calls
:meth:`Controller.commit` with the wrench the rotors really produced.

A shipped controller is a package ``ppfc_mj/control/<kind>/``: a :class:`Controller` subclass
registered with :func:`register_controller` under its ``kind``, plus its name in the scenario
schema's ``BUILTIN_CONTROLLERS``. A user's controller needs neither: ``controller.kind:
package.module:ClassName`` names it, and :func:`controller_class` imports ``package.module``
from ``sys.path`` (install the package, or put its folder on ``PYTHONPATH``; the scenario
file's folder is not searched). Either runs on the numpy path as it is; it may also bring a
compiled step (:meth:`Controller.compiled`, see :class:`CompiledController`) for
``controller.backend: numba``. Every controller logs the telemetry of
:data:`REQUIRED_TELEMETRY` (``docs/api.md``, "Your own controller").
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar, TypeVar

import numpy as np

from ppfc_mj.control.laws.coupling import FormationCoupling
from ppfc_mj.control.laws.funnel import Funnel
from ppfc_mj.control.laws.position import limit_thrust_vector, thrust_vector_bounds
from ppfc_mj.control.safety import SAFETY_SERIES, SafetyFilter, SafetyParams
from ppfc_mj.control.topology import Topology
from ppfc_mj.errors import PpfcError
from ppfc_mj.registry import Registry

__all__ = [
    "Measurement",
    "Desired",
    "ControllerContext",
    "NominalModel",
    "Controller",
    "CompiledController",
    "CONTROLLERS",
    "register_controller",
    "controller_class",
    "controller_kinds",
    "has_compiled_step",
    "ControllerLookupError",
    "REQUIRED_TELEMETRY",
    "required_telemetry_fields",
    "logged_telemetry",
    "logged_values",
]

REQUIRED_TELEMETRY = ("formation_error", "funnel", "iota", "euler_desired", "euler_command")
"""Telemetry every controller logs, ``(n, 3)`` each: ``E = H X_tilde`` (m), the scenario's funnel
``rho(t)`` (m), ``iota = E / rho`` (unclamped; a breach at ``|iota| >= 1``), the roll, pitch and
yaw its attitude loop tracks and the roll, pitch (and yaw reference) its position loop asks for
(rad). The loop, the metrics and the recordings read them."""


def required_telemetry_fields(fields: type[IntEnum], **own: IntEnum) -> dict[str, IntEnum]:
    """A compiled step's telemetry map (:attr:`CompiledController.telemetry`): each name of
    :data:`REQUIRED_TELEMETRY` to the float field of ``fields`` named like it in capitals
    (``formation_error`` -> ``FORMATION_ERROR``), then the controller's ``own`` series."""
    return {**{name: fields[name.upper()] for name in REQUIRED_TELEMETRY}, **own}


@dataclass
class Measurement:
    """What the drones' sensors report at one control step, and what they received.

    Attributes:
        position, velocity: ``(n, 3)`` world frame, m and m/s.
        euler, euler_rate: ``(n, 3)`` ZYX Euler angles (rad) and their rates (rad/s).
        rotation: ``(n, 3, 3)`` body -> world rotation consistent with ``euler``.
        received: ``(n, 9)`` with distributed coupling (``controller.coupling: distributed``,
            implied by ``communication``): drone ``i``'s sums ``sum_{j != i} h_ij m_ij`` over
            the neighbour messages it holds, ``m_j = [X_tilde_j, X_tilde_dot_j, a_j]``
            (tracking error ``X - X_d`` m, its rate m/s, the last coupled acceleration m/s^2;
            :mod:`ppfc_mj.world.comm`); ``None`` with inverse coupling.
    """

    position: np.ndarray
    velocity: np.ndarray
    euler: np.ndarray
    euler_rate: np.ndarray
    rotation: np.ndarray
    received: np.ndarray | None = None


@dataclass
class Desired:
    """Each drone's desired state: the leader reference plus the drone's formation offset.

    Attributes:
        position, velocity, accel: ``(n, 3)`` ``X_id``, ``X_id_dot``, ``X_id_ddot``.
        yaw, yaw_rate, yaw_accel: ``(n,)`` ``psi_d`` and its derivatives.
    """

    position: np.ndarray
    velocity: np.ndarray
    accel: np.ndarray
    yaw: np.ndarray
    yaw_rate: np.ndarray
    yaw_accel: np.ndarray


@dataclass(frozen=True)
class ControllerContext:
    """What every controller is built from: the formation and the drones' nominal model.

    Attributes:
        topology: who hears whom (``H = Lap + B``).
        funnel: the prescribed performance funnel of the formation error.
        mass: ``(n,)`` nominal masses, kg; inertia: ``(n, 3)`` nominal principal inertias.
        gravity: m/s^2; dt: control period, s.
        safety: the safety filter's parameters (``safety_filter.kind: cbf``), or ``None``.
    """

    topology: Topology
    funnel: Funnel
    mass: np.ndarray
    inertia: np.ndarray
    gravity: float
    dt: float
    safety: SafetyParams | None = None

    @property
    def n_drones(self) -> int:
        return self.topology.n_drones


class NominalModel:
    """What every shipped controller keeps of its :class:`ControllerContext` (a mixin; a
    controller of your own may use it too)."""

    def adopt(
        self,
        context: ControllerContext,
        coupling: str,
        min_vertical_thrust: float,
        max_tilt_deg: float,
    ) -> None:
        """Set ``context``, ``n_drones``, ``topology``, ``funnel``, ``formation`` (the
        :class:`~ppfc_mj.control.laws.coupling.FormationCoupling` of ``coupling``: ``inverse``
        or ``distributed``), the nominal ``mass`` ``(n,)`` and ``inertia`` ``(n, 3)``,
        ``gravity``, ``dt``, ``lift`` (``[0, 0, g]``) and the flyable thrust vector's bounds
        ``min_uz`` ``(n,)`` N and ``max_tan`` (``thrust_vector_bounds``)."""
        n = context.n_drones
        self.context, self.n_drones = context, n
        self.topology, self.funnel = context.topology, context.funnel
        topo = self.topology
        self.formation = FormationCoupling(topo.coupling, topo.coupling_inv, coupling)
        self.mass = np.asarray(context.mass, dtype=float).reshape(n)
        self.inertia = np.asarray(context.inertia, dtype=float).reshape(n, 3)
        self.gravity, self.dt = float(context.gravity), float(context.dt)
        self.lift = np.array([0.0, 0.0, self.gravity])
        self.min_uz, self.max_tan = thrust_vector_bounds(
            min_vertical_thrust, max_tilt_deg, self.mass, self.gravity
        )
        self.safety = None if context.safety is None else self.safety_buffers()

    def safety_buffers(self) -> SafetyFilter:
        """The safety filter's buffers (those of a run without it where the context has none)."""
        return SafetyFilter(self.context.safety, self.mass, self.min_uz, self.max_tan,
                            self.gravity)  # fmt: skip

    def safe_thrust_vector(
        self, ux: np.ndarray, uy: np.ndarray, uz: np.ndarray, meas: Measurement
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The flyable thrust vector ``u`` ``(n,)`` x3 through the safety filter (where the run
        has it) and limited again where it changed: ``(u_x, u_y, u_z, du_z)``, ``du_z`` the
        filter's change of the vertical part (N; the PPF thrust adds it to its raw ``u_z``)."""
        if self.safety is None:
            return ux, uy, uz, np.zeros_like(uz)
        dx, dy, dz = self.safety.apply(ux, uy, uz, meas.position, meas.velocity)
        acted = (dx != 0.0) | (dy != 0.0) | (dz != 0.0)
        lx, ly, lz = limit_thrust_vector(ux + dx, uy + dy, uz + dz, self.min_uz, self.max_tan)
        return np.where(acted, lx, ux), np.where(acted, ly, uy), np.where(acted, lz, uz), dz


@dataclass(frozen=True)
class CompiledController:
    """A controller's compiled step, for the compiled backend (``ppfc_mj.sim.compiled``).

    Attributes:
        pack: ``pack(controller) -> Layout``: the controller's buffers, filled from the numpy
            controller's parameters and state (so both backends start from the same objects).
        compute: a :func:`~ppfc_mj.lawkit.compiled_part`
            ``compute(t, x_d, v_d, a_d, yaw_d, pos, vel, euler, rate, rot, received, wrench,
            cf, ci)``: desired ``(n, 3)`` position, velocity, acceleration and ``(n, 3)``
            ``[psi_d, psi_d_dot, psi_d_ddot]``, the measurement, ``received`` ``(n, 9)`` (what
            :attr:`Measurement.received` holds; zeros with inverse coupling), the ``(n, 4)``
            wrench to write; ``cf``, ``ci`` the controller's buffers.
        commit: ``commit(applied, rot, cf, ci)`` with the ``(n, 4)`` applied wrench.
        telemetry: series name -> the float field holding it, ``(n, k)``.
        breach: the int field holding the ``(n, 3)`` funnel-breach flags of the last step.
        coupled: the float field holding the ``(n, 3)`` coupled acceleration ``X_tilde_ddot``
            of the last step, which the channel sends as ``a_i`` (:mod:`ppfc_mj.world.comm`);
            ``None``: the controller sends zeros.
        safety: the layout's ``SAFE_PAR`` field, the first of the safety filter's
            (:data:`~ppfc_mj.control.safety.SAFETY_FIELDS`), whose series a filtered run logs;
            ``None``: the step has no filter.
        parts, profile: the names of the step's own parts and the float field
            ``[on, cycles of each part...]`` where its compute and commit count them with
            :func:`~ppfc_mj.jitkit.lap` (``ppfc-mj bench --profile``; names starting with
            ``compute`` or ``commit``); ``None``: not split.
    """

    pack: Callable[[Any], Any]
    compute: Callable[..., None]
    commit: Callable[..., None]
    telemetry: Mapping[str, IntEnum]
    breach: IntEnum
    coupled: IntEnum | None = None
    safety: IntEnum | None = None
    parts: tuple[str, ...] = ()
    profile: IntEnum | None = None

    def logged(self, filtered: bool) -> dict[str, IntEnum]:
        """Series name -> field of what a run logs: :attr:`telemetry`, and the filter's series
        where the run is ``filtered``."""
        out = dict(self.telemetry)
        if filtered and self.safety is not None:
            fields = type(self.safety)
            out.update({name: fields[name.upper()] for name in SAFETY_SERIES})
        return out


class Controller(ABC):
    """Interface of a formation controller for ``n`` drones (see the module docstring).

    Attributes:
        kind: the ``controller.kind`` it is registered under.
        telemetry_widths: telemetry series name -> values per drone (logged every log step).
        breach: ``(n, 3)`` True where the last :meth:`compute` found ``|E| >= rho``.
        coupled_accel: optional, ``(n, 3)`` m/s^2: each drone's coupled acceleration
            ``X_tilde_ddot`` of the last :meth:`compute`, which the drones send their
            neighbours with distributed coupling (``a_i`` of :mod:`ppfc_mj.world.comm`); a
            controller without it sends zeros.
    """

    kind: ClassVar[str] = ""
    telemetry_widths: ClassVar[Mapping[str, int]] = {}
    breach: np.ndarray

    @abstractmethod
    def __init__(self, context: ControllerContext, params: Any) -> None: ...

    @classmethod
    @abstractmethod
    def params_from(cls, config: Mapping[str, Any]) -> Any:
        """The parameter record from the scenario's ``controller`` block as a plain mapping."""

    @abstractmethod
    def reset(self) -> None:
        """Forget the state: the next :meth:`compute` is the first of a run."""

    @abstractmethod
    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        """The desired wrench ``[U1, tau_x, tau_y, tau_z]`` ``(n, 4)`` at time ``t``."""

    @abstractmethod
    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        """Advance the internal state with the ``(n, 4)`` wrench the rotors produced."""

    @abstractmethod
    def telemetry(self) -> Mapping[str, np.ndarray]:
        """The current telemetry, ``(n, k)`` per name of :attr:`telemetry_widths`."""

    @classmethod
    def compiled(cls) -> CompiledController | None:
        """The compiled step, or ``None`` (the controller then runs on the numpy path only)."""
        return None


def _load_all() -> None:
    """Import every controller package of :mod:`ppfc_mj.control` (each registers itself)."""
    import importlib
    import pkgutil

    import ppfc_mj.control as pkg

    for info in pkgutil.iter_modules(pkg.__path__):
        if info.ispkg and info.name != "laws":
            importlib.import_module(f"{pkg.__name__}.{info.name}")


CONTROLLERS: Registry[Controller] = Registry("controller kind", _load_all)
"""The controllers by ``controller.kind``."""

_C = TypeVar("_C", bound=type[Controller])


def register_controller(kind: str) -> Callable[[_C], _C]:
    """Class decorator: make a :class:`Controller` selectable as ``controller.kind: KIND``."""

    def add(cls: _C) -> _C:
        cls.kind = kind
        return CONTROLLERS.register(kind)(cls)

    return add


def controller_kinds() -> tuple[str, ...]:
    return tuple(CONTROLLERS.entries())


class ControllerLookupError(PpfcError, LookupError):
    """``controller.kind`` names no usable controller (one line saying why)."""


def controller_class(kind: str) -> type[Controller]:
    """The controller of ``kind``: a registered name, or ``package.module:ClassName``.

    ``module:Class`` imports ``module`` (from ``sys.path``, as Python's ``import`` would) and
    takes its ``Class``, which must be a concrete :class:`Controller` subclass.

    Raises:
        ControllerLookupError: an unknown name; for ``module:Class`` no such module, an
            exception while importing it (named), no such class, or a class that is not a
            concrete :class:`Controller`.
    """
    if ":" not in kind:
        try:
            return CONTROLLERS[kind]
        except KeyError as exc:
            raise ControllerLookupError(exc.args[0]) from None
    return _user_class(kind)


def _user_class(kind: str) -> type[Controller]:
    import difflib
    import importlib
    import inspect

    module_name, _, class_name = kind.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        missing = exc.name or ""
        if missing and (module_name == missing or module_name.startswith(missing + ".")):
            raise ControllerLookupError(
                f"{kind}: no module named '{missing}' on the Python path (install its package, "
                "or set PYTHONPATH to the folder that holds it; the scenario file's folder is "
                "not searched)"
            ) from None
        raise ControllerLookupError(_import_failed(kind, module_name, exc)) from None
    except Exception as exc:  # the user's module raised while importing: name it
        raise ControllerLookupError(_import_failed(kind, module_name, exc)) from None
    where = getattr(module, "__file__", None) or module_name
    cls = getattr(module, class_name, None)
    if cls is None:
        found = [n for n, v in vars(module).items() if _is_controller(v) and not n.startswith("_")]
        close = difflib.get_close_matches(class_name, found, n=1, cutoff=0.5)
        if close:
            hint = f"did you mean '{close[0]}'?"
        else:
            hint = f"its controllers: {', '.join(found)}" if found else "it defines no controller"
        raise ControllerLookupError(
            f"{kind}: module '{module_name}' ({where}) has no '{class_name}'; {hint}"
        )
    if not _is_controller(cls):
        name = "class" if isinstance(cls, type) else type(cls).__name__
        what = f"{'an' if name[0] in 'aeiou' else 'a'} {name}"
        raise ControllerLookupError(
            f"{kind}: is {what}, not a subclass of ppfc_mj.control.base.Controller"
        )
    if inspect.isabstract(cls):
        missing_methods = ", ".join(sorted(cls.__abstractmethods__))
        raise ControllerLookupError(f"{kind}: does not implement {missing_methods}")
    return cls


def _is_controller(value: Any) -> bool:
    return isinstance(value, type) and issubclass(value, Controller) and value is not Controller


def _import_failed(kind: str, module_name: str, exc: BaseException) -> str:
    first = (str(exc).strip().splitlines() or [""])[0]
    return f"{kind}: importing module '{module_name}' raised {type(exc).__name__}: {first}"


def logged_telemetry(controller: Controller) -> dict[str, int]:
    """Series name -> values per drone of what ``controller`` logs: its class's
    :attr:`Controller.telemetry_widths`, and the safety filter's series where it has the
    filter (``controller.safety``, :class:`NominalModel`)."""
    widths = dict(type(controller).telemetry_widths)
    if getattr(controller, "safety", None) is not None:
        widths.update({name: 1 for name in SAFETY_SERIES})
    return widths


def logged_values(controller: Controller) -> Mapping[str, np.ndarray]:
    """The values of :func:`logged_telemetry` now."""
    sf = getattr(controller, "safety", None)
    values = controller.telemetry()
    return values if sf is None else {**values, **sf.telemetry()}


def has_compiled_step(cls: type[Controller]) -> bool:
    """Whether ``cls`` brings a compiled step (overrides :meth:`Controller.compiled`); decided
    without importing the step (which may load numba)."""
    return getattr(cls.compiled, "__func__", None) is not Controller.compiled.__func__
