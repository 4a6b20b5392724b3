"""Rotor faults (scenario key ``faults``): a rotor that weakens or sticks from a given step on.

A fault acts on the rotor, never on the controller: the command the controller asks for (the
logged ``rotor_command``) is unchanged.

- ``weak``: from the fault on the rotor gives ``thrust_factor`` times what its motor would give,
  ``F = thrust_factor * state`` (:func:`~ppfc_mj.world.rotors.rotor_output`), where ``state`` is
  the clamped command of an ideal rotor or the filter state of a lagged one. The motor itself
  (command, clamp, lag) runs on as before, so a half-thrust rotor's maximum is halved too. On
  the actuator route the actuator's gain ``model.actuator_gainprm[id, 0]`` becomes the factor
  (MuJoCo's force is gain times the actuator's state); on the wrench route the scene's rotor
  law applies it (:meth:`~ppfc_mj.world.scene.Scene.rotor_force_next`, the kernel's
  ``_rotors``).
- ``stuck``: the rotor's command written to MuJoCo (``data.ctrl``, the scene's ``rotor_ctrl``
  on the wrench route) is ``value`` whatever the controller asks, clamped by the rotor limits
  like any command; a lagged motor moves to it with its time constant.

The motor telemetry the controller's observers are fed (``Plant.measured_thrusts``, the
kernel's ``_applied_wrench``) reports what the rotor really gives: ``factor * state``.
Both backends apply a fault the same way, at the physics step ``round(time / dt)``, before that
step's control (:func:`ppfc_mj.sim.loop.run`), and each fault is a ``SafetyEvent("fault", ...)``
of the run; a fault is no breach and no contact (the verdict does not count it).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["RotorFault"]


@dataclass(frozen=True)
class RotorFault:
    """One fault of a run (built from ``faults[i]`` by :func:`ppfc_mj.runspec.build`).

    Attributes:
        drone, rotor: which rotor (rotor 0..3 in the mixer's order).
        step: the physics step it takes effect at, ``round(time / dt)``; time_s: ``step dt``.
        kind: ``weak`` or ``stuck``.
        thrust_factor: a weak rotor's factor (``None`` when stuck).
        value: a stuck rotor's command, N (``None`` when weak).
        detail: what the event says, e.g. ``drone1 rotor 0 at 50 % thrust``.
    """

    drone: int
    rotor: int
    step: int
    time_s: float
    kind: str
    thrust_factor: float | None
    value: float | None
    detail: str

    @staticmethod
    def describe(
        drone: int, rotor: int, kind: str, thrust_factor: float | None, value: float | None,
        lo: float = float("-inf"), hi: float = float("inf"),
    ) -> str:  # fmt: skip
        """The event's words; ``lo``, ``hi``: the rotor limits that clamp a stuck value."""
        who = f"drone{drone} rotor {rotor}"
        if kind == "weak":
            assert thrust_factor is not None
            pct = f"{100.0 * thrust_factor:.4g} % thrust"
            return f"{who} at {pct}" + (" (stopped)" if thrust_factor == 0 else "")
        assert value is not None
        clamped = min(max(value, lo), hi)
        note = f" (the rotor limits hold it at {clamped:g} N)" if clamped != value else ""
        return f"{who} stuck at {value:g} N{note}"
