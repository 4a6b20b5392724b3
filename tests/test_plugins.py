"""The plug-in points: a controller, a reference kind and a truth effect plug in without any
change to the closed loop, and every kind the schema offers has its implementation."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ppfc_mj import load_scenario
from ppfc_mj.control import base as control_base
from ppfc_mj.control.base import Controller, ControllerContext, Desired, Measurement
from ppfc_mj.reference import Reference, path_kinds, yaw_kinds
from ppfc_mj.reference.yaw import ConstantYaw
from ppfc_mj.runspec import build
from ppfc_mj.scenario.schema import BUILTIN_CONTROLLERS, PATH_CONFIGS, YAW_CONFIGS
from ppfc_mj.sim.loop import run
from ppfc_mj.world.effects import TruthEffect, effect_kinds

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _kinds(configs) -> set[str]:
    return {c.model_fields["kind"].annotation.__args__[0] for c in configs}


def test_every_schema_kind_has_its_implementation_and_back() -> None:
    assert _kinds(PATH_CONFIGS) == set(path_kinds())
    assert _kinds(YAW_CONFIGS) == set(yaw_kinds())
    assert set(BUILTIN_CONTROLLERS) <= set(control_base.controller_kinds())  # + tests' own
    from ppfc_mj.scenario.schema import SensorConfig
    from ppfc_mj.world.sensors import sensor_kinds

    assert set(SensorConfig.model_fields["kind"].annotation.__args__) == set(sensor_kinds())
    # The schema's fields are the implementation's parameters, one to one.
    for config in (*PATH_CONFIGS, *YAW_CONFIGS):
        kind = _kinds([config]).pop()
        impl = {**path_kinds(), **yaw_kinds()}[kind]
        fields = {f.name for f in dataclasses.fields(impl)}
        assert set(config.model_fields) - {"kind"} == fields, kind


def test_every_truth_effect_builds_from_the_papers_truth_block() -> None:
    """The paper's truth block configures the drag and the disturbance; the wind is off unless
    ``truth.wind`` is given."""
    from ppfc_mj.scenario.schema import TruthConfig
    from ppfc_mj.world.effects import RunFacts

    truth = TruthConfig().model_dump()
    assert set(effect_kinds()) == {"drag", "disturbance", "wind"}
    kinds = effect_kinds()
    for name in ("drag", "disturbance"):
        assert kinds[name].from_truth(truth, np.ones(2), np.ones((2, 3))) is not None
    assert kinds["wind"].from_truth(truth, np.ones(2), np.ones((2, 3))) is None
    facts = RunFacts(1e-3, 0, np.zeros((2, 3)))
    windy = {**truth, "wind": TruthConfig(wind={}).model_dump()["wind"]}
    assert kinds["wind"].from_run(windy, np.ones(2), np.ones((2, 3)), facts) is not None


# --- a controller that is one class ----------------------------------------------------------


class HoverPD(Controller):
    """A plain PD hover controller on the numpy path (no compiled step)."""

    telemetry_widths = {"iota": 3}

    def __init__(self, context: ControllerContext, params: Any) -> None:
        self.ctx = context
        self.breach = np.zeros((context.n_drones, 3), dtype=bool)
        self.iota = np.zeros((context.n_drones, 3))

    @classmethod
    def params_from(cls, config: Any) -> None:
        return None

    def reset(self) -> None:
        pass

    def compute(self, t: float, meas: Measurement, desired: Desired) -> np.ndarray:
        c = self.ctx
        accel_z = -4.0 * (meas.position[:, 2] - desired.position[:, 2]) - 3.0 * meas.velocity[:, 2]
        u1 = c.mass * (c.gravity + accel_z) / np.cos(meas.euler[:, 0]) / np.cos(meas.euler[:, 1])
        torque = c.inertia * (-20.0 * meas.euler - 8.0 * meas.euler_rate)
        return np.column_stack([u1, torque])

    def commit(self, applied_wrench: np.ndarray, meas: Measurement) -> None:
        pass

    def telemetry(self) -> dict[str, np.ndarray]:
        return {"iota": self.iota}


@pytest.fixture
def hover_spec(monkeypatch):
    monkeypatch.setitem(control_base.CONTROLLERS._items, "hover_pd", HoverPD)
    s = load_scenario(
        SCENARIOS / "paper_safe.yaml",
        [
            "duration=1",
            "reference.path={kind: hover, position: [0, 0, 1]}",
            "controller.backend=numpy",
        ],
    )
    drones = tuple(
        d.model_copy(update={"position": (*d.offset[:2], 1.0), "attitude_deg": (5.0, 0.0, 0.0)})
        for d in s.drones
    )
    s = s.model_copy(update={"drones": drones})
    return dataclasses.replace(build(s), controller_kind="hover_pd")


def test_a_registered_controller_flies_on_the_numpy_path(hover_spec) -> None:
    result = run(hover_spec)
    assert result.status == "completed"
    assert set(result.series) >= {"position", "rotor_thrust", "iota"}
    assert np.abs(result.euler[-1]).max() < np.deg2rad(1.0)  # the 5 degree roll is gone
    assert np.abs(result.position[-1, :, 2] - 1.0).max() < 0.05


def test_a_controller_without_a_compiled_step_names_the_other_backend(hover_spec) -> None:
    scenario = hover_spec.scenario
    numba = scenario.model_copy(
        update={"controller": scenario.controller.model_copy(update={"backend": "numba"})}
    )
    with pytest.raises(ValueError, match="has no compiled step: use controller.backend: numpy"):
        run(dataclasses.replace(hover_spec, scenario=numba))


# --- a reference kind and a truth effect: both backends, no change to the kernel ---------------


@dataclasses.dataclass(frozen=True)
class Figure8:
    """A lemniscate at 1 m height, a kind the kernel has never heard of."""

    size: float = 1.5
    rate: float = 0.8

    def __call__(self, t: np.ndarray):
        a, w = self.size, self.rate
        s, c = np.sin(w * t), np.cos(w * t)
        s2, c2 = np.sin(2 * w * t), np.cos(2 * w * t)
        pos = np.stack([a * s, a / 2 * s2, np.ones_like(t)], axis=1)
        vel = np.stack([a * w * c, a * w * c2, np.zeros_like(t)], axis=1)
        acc = np.stack([-a * w * w * s, -2 * a * w * w * s2, np.zeros_like(t)], axis=1)
        return pos, vel, acc


class SideWind(TruthEffect):
    """A steady push along +y that grows linearly: per-drone exogenous force."""

    def __init__(self, n: int) -> None:
        self.gain = 0.05 * (1.0 + np.arange(n))  # N/s, different for every drone

    @classmethod
    def from_truth(cls, truth, mass, inertia):  # pragma: no cover - built directly here
        return None

    def exogenous(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, self.gain.size, 6))
        out[:, :, 1] = t[:, None] * self.gain[None, :]
        return out


def test_a_new_reference_kind_and_effect_run_alike_on_both_backends() -> None:
    runs = {}
    for backend in ("numpy", "numba"):
        s = load_scenario(SCENARIOS / "paper_safe.yaml",
                          ["duration=1.5", f"controller.backend={backend}"])  # fmt: skip
        spec = build(s)
        spec = dataclasses.replace(
            spec,
            reference=Reference(Figure8(), ConstantYaw(0.2)),
            effects=(*spec.effects, SideWind(spec.n_drones)),
        )
        runs[backend] = run(spec)
    a, b = runs["numpy"], runs["numba"]
    assert a.status == b.status and a.steps == b.steps
    assert np.abs(a.position - b.position).max() < 1e-9
    np.testing.assert_allclose(a.desired_position, b.desired_position, atol=1e-12)
    # The reference is the figure eight, the effect pushes every drone along +y.
    t = a.t[-1]
    np.testing.assert_allclose(a.desired_position[-1, 0], Figure8()(np.array([t]))[0][0])
    push = a.d_true_position[-1, :, 1] - a.d_true_position[-1, 0, 1]
    assert np.all(np.diff(push) > 0)


class HoverPDWithContract(HoverPD):
    """HoverPD logging the telemetry every controller must log (``docs/api.md``)."""

    telemetry_widths = {k: 3 for k in ("formation_error", "funnel", "iota", "euler_desired",
                                       "euler_command")}  # fmt: skip

    def telemetry(self) -> dict[str, np.ndarray]:
        return {k: self.iota for k in self.telemetry_widths}


def test_the_summary_of_a_controller_without_observers_or_networks(hover_spec, monkeypatch):
    from ppfc_mj.analysis.metrics import summarize

    monkeypatch.setitem(control_base.CONTROLLERS._items, "hover_pd", HoverPDWithContract)
    summary = summarize(run(hover_spec))
    assert summary["status"] == "completed" and summary["controller"] == "hover_pd"
    assert summary["observer_error_position"] is None
    assert summary["network_output_max"] == {"position_ms2": None, "attitude_rads2": None}
    assert summary["mse_attitude_rad2"] is not None
