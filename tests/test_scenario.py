"""Scenario loading through the Python API: every bad input is one ``ScenarioError``.

Each bad scenario is ``scenarios/paper.yaml`` with one change, built programmatically, so a case
reads as "paper.yaml, but ``drones[2].platform.mass`` is -1". Every case checks that
``ppfc_mj.load_scenario`` raises exactly :class:`ppfc_mj.ScenarioError` (not a pydantic
``ValidationError``, ``KeyError``, ``TypeError`` ...), that it carries the file and the key path,
and that its message is the one line ``FILE: KEY.PATH: reason`` the CLI prints.
``tests/test_cli_input.py`` runs a subset of the same inputs through the real command.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml

import ppfc_mj
from ppfc_mj import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml"))
PAPER = ROOT / "scenarios" / "paper.yaml"

Builder = Callable[[Path], Path]  # writes the bad input under a tmp dir, returns what to load


def paper() -> dict[str, Any]:
    return yaml.safe_load(PAPER.read_text(encoding="utf-8"))


def _steps(key_path: str) -> list[str | int]:
    """``drones[2].platform.mass`` -> ``["drones", 2, "platform", "mass"]``."""
    steps: list[str | int] = []
    for part in key_path.split("."):
        name, *indices = re.split(r"\[(\d+)\]", part)
        steps.append(name)
        steps.extend(int(i) for i in indices if i != "")
    return steps


def set_key(data: dict[str, Any], key_path: str, value: Any) -> None:
    """Set ``key_path`` in raw scenario data, creating mappings on the way."""
    *parents, last = _steps(key_path)
    node: Any = data
    for step in parents:
        node = node[step] if isinstance(step, int) or step in node else node.setdefault(step, {})
    node[last] = value


def edited(*changes: tuple[str, Any] | Callable[[dict[str, Any]], None]) -> Builder:
    """paper.yaml with ``(key_path, value)`` changes (or callables editing the dict) applied."""

    def build(tmp: Path) -> Path:
        data = copy.deepcopy(paper())
        for change in changes:
            if callable(change):
                change(data)
            else:
                set_key(data, *change)
        path = tmp / "bad.yaml"
        path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
        return path

    return build


def text(content: str | bytes, name: str = "bad.yaml") -> Builder:
    def build(tmp: Path) -> Path:
        path = tmp / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content.format(tmp=tmp), encoding="utf-8")
        return path

    return build


def paper_text_with(old: str, new: str) -> Builder:
    """paper.yaml's own text with one textual replacement (to keep comments, tags, layout)."""
    source = PAPER.read_text(encoding="utf-8")
    assert old in source

    def build(tmp: Path) -> Path:
        path = tmp / "bad.yaml"
        path.write_text(source.replace(old, new.format(tmp=tmp), 1), encoding="utf-8")
        return path

    return build


def missing(tmp: Path) -> Path:
    return tmp / "no_such_scenario.yaml"


def directory(tmp: Path) -> Path:
    (tmp / "a_folder.yaml").mkdir()
    return tmp / "a_folder.yaml"


def drop(*key_path: str) -> Callable[[dict[str, Any]], None]:
    def change(data: dict[str, Any]) -> None:
        *parents, last = key_path
        node = data
        for k in parents:
            node = node[k]
        del node[last]

    return change


# A tag that would create a file if YAML tags were ever executed.
PYTHON_TAG = '!!python/object/apply:os.system ["touch {tmp}/TAG_WAS_EXECUTED"]'
WAYPOINTS = {"kind": "waypoints", "points": [[0, 2, 0], [1, 2, 1], [2, 2, 2]], "times": [0, 5, 10]}

# (id, builder, key path named, fragment of the reason)
# fmt: off
BAD_INPUTS: list[tuple[str, Builder, str, str]] = [
    # --- the file itself
    ("missing_file", missing, "", "no such file"),
    ("directory", directory, "", "is a directory"),
    ("empty_file", text(""), "", "empty"),
    ("whitespace_only_file", text("\n   \n# only a comment\n"), "", "empty"),
    ("not_utf8", text(b"name: \xff\xfe\n"), "", "cannot be read"),
    ("yaml_syntax_error", text("name: x\ndrones: [1, 2\n"), "", "YAML syntax error at line"),
    ("yaml_tab_indent", text("name: x\n\tdrones: 1\n"), "", "YAML syntax error at line 2"),
    ("top_level_list", text("- name: paper\n- duration: 1\n"), "", "must hold a mapping"),
    ("top_level_scalar", text("42\n"), "", "must hold a mapping"),
    ("python_tag_apply", paper_text_with("description: >-", f"description: {PYTHON_TAG}\nx: >-"),
     "description", "could not determine a constructor for the tag"),
    ("python_tag_in_list", paper_text_with("[1, 1, 0, 1]", "[1, !!python/name:os.system , 0, 1]"),
     "topology.pinning[1]", "could not determine a constructor"),
    # --- unknown and missing keys
    ("unknown_top_key", edited(("duraton", 10)), "duraton", "did you mean 'duration'?"),
    ("unknown_nested_key", edited(("funnel.rho_0", 3)), "funnel.rho_0", "did you mean 'rho0'?"),
    ("unknown_drone_key", edited(("drones[1].positon", [0, 0, 0])), "drones[1].positon",
     "did you mean 'position'?"),
    ("unknown_edge_key", edited(("topology.edges", [{"receiver": 1, "sender": 2, "wieght": 1}])),
     "topology.edges[0].wieght", "did you mean 'weight'?"),
    ("missing_drones", edited(drop("drones")), "drones", "required key is missing"),
    ("missing_pinning", edited(drop("topology", "pinning")), "topology.pinning",
     "required key is missing"),
    ("empty_drones", edited(("drones", [])), "drones", "at least 1"),
    # --- wrong types, NaN, inf
    ("duration_string", edited(("duration", "long")), "duration", "valid number"),
    ("mass_bool", edited(("platform.mass", True)), "platform.mass", "not true/false"),
    ("inertia_bool", edited(("platform.inertia", True)), "platform.inertia", "or a list [x, y, z]"),
    ("seed_bool", edited(("seed", True)), "seed", "not true/false"),
    ("platform_scalar", edited(("platform", 3)), "platform", "must be a mapping"),
    ("drones_string", edited(("drones", "four")), "drones", "valid list"),
    ("seed_fraction", edited(("seed", 1.5)), "seed", "valid integer"),
    ("name_number", edited(("name", 123)), "name", "valid string"),
    ("duration_nan", edited(("duration", math.nan)), "duration", "finite"),
    ("mass_inf", edited(("platform.mass", math.inf)), "platform.mass", "finite"),
    ("velocity_nan", edited(("drones[0].velocity", [math.nan, 0, 0])), "drones[0].velocity[0]",
     "finite"),
    ("floor_collisions_maybe", edited(("physics.floor_collisions", "maybe")),
     "physics.floor_collisions", "valid boolean"),
    # --- vec3 with the wrong count
    ("position_two_entries", edited(("drones[1].position", [1.7, 1.7])), "drones[1].position",
     "3 numbers [x, y, z], got 2"),
    ("offset_four_entries", edited(("drones[0].offset", [0, 0, 0, 0])), "drones[0].offset",
     "3 numbers [x, y, z], got 4"),
    ("inertia_two_entries", edited(("platform.inertia", [1.25, 1.25])), "platform.inertia",
     "3 numbers"),
    # --- out of range
    ("timestep_too_big", edited(("physics.timestep", 0.1)), "physics.timestep", "0.01"),
    ("duration_too_long", edited(("duration", 1e5)), "duration", "3600"),
    ("duration_zero", edited(("duration", 0)), "duration", "greater than 0"),
    ("seed_negative", edited(("seed", -1)), "seed", "greater than or equal to 0"),
    ("gravity_zero", edited(("physics.gravity", 0)), "physics.gravity", "greater than 0"),
    ("noise_negative", edited(("sensors.position_noise", -0.1)), "sensors.position_noise",
     "greater than or equal to 0"),
    ("gain_zero", edited(("controller.kp1", [0, 2, 1])), "controller.kp1", "> 0"),
    ("n_nodes_zero", edited(("controller.network.n_nodes", 0)), "controller.network.n_nodes",
     "greater than or equal to 1"),
    ("safety_distance_negative", edited(("safety.distance", -0.25)), "safety.distance",
     "greater than 0"),
    ("rotor_route_unknown", edited(("physics.rotor_route", "magic")), "physics.rotor_route",
     "'actuators' or 'wrench'"),
    # --- physically meaningless platforms
    ("inertia_triangle", edited(("platform.inertia", [1.0, 1.0, 3.0])), "platform.inertia",
     "triangle inequality"),
    ("mass_zero", edited(("platform.mass", 0)), "platform.mass", "> 0"),
    ("mass_negative", edited(("platform.mass", -1.0)), "platform.mass", "> 0"),
    ("thrust_min_ge_max", edited(("platform.thrust_min", 6.0), ("platform.thrust_max", 6.0)),
     "platform.thrust_min", "below thrust_max"),
    ("thrust_max_cannot_lift", edited(("platform.thrust_min", 0.0), ("platform.thrust_max", 2.0)),
     "platform.thrust_max", "cannot lift"),
    ("arm_zero", edited(("platform.arm_length", 0.0)), "platform.arm_length", "> 0"),
    ("arm_negative", edited(("platform.arm_length", -0.1)), "platform.arm_length", "> 0"),
    ("rotor_radius_negative", edited(("platform.rotor_radius", -0.01)), "platform.rotor_radius",
     "> 0"),
    ("rotors_overlap", edited(("platform.rotor_radius", 0.09)), "platform.rotor_radius",
     "overlap"),
    ("motor_lag_negative", edited(("platform.motor_time_constant", -0.01)),
     "platform.motor_time_constant", ">= 0"),
    ("yaw_coefficient_zero", edited(("platform.yaw_coefficient", 0)), "platform.yaw_coefficient",
     "> 0"),
    ("drone_override_mass", edited(("drones[2].platform", {"mass": -1.0})),
     "drones[2].platform.mass", "> 0"),
    ("drone_override_inertia", edited(("drones[1].platform", {"inertia": [1, 1, 5]})),
     "drones[1].platform.inertia", "triangle inequality"),
    ("drone_override_unknown_key", edited(("drones[3].platform", {"mas": 1.0})),
     "drones[3].platform.mas", "did you mean 'mass'?"),
    # --- rates
    ("control_rate_not_dividing", edited(("physics.control_rate", 300)), "physics.control_rate",
     "divided by a whole number"),
    ("control_rate_above_physics", edited(("physics.control_rate", 2000)),
     "physics.control_rate", "divided by a whole number"),
    ("logging_rate_not_dividing", edited(("logging.rate", 300)), "logging.rate",
     "divided by a whole number"),
    ("command_filter_too_fast", edited(("controller.command_filter.natural_frequency", 900)),
     "controller.command_filter.natural_frequency", "stable filter"),
    # --- topology
    ("pinning_count", edited(("topology.pinning", [1, 1, 0])), "topology.pinning",
     "3 entries for 4 drones"),
    ("pinning_negative", edited(("topology.pinning", [1, -1, 0, 1])), "topology.pinning[1]",
     "greater than or equal to 0"),
    ("edge_to_nonexistent_drone", edited(("topology.edges", [{"receiver": 1, "sender": 7}])),
     "topology.edges[0].sender", "drone 7 does not exist"),
    ("edge_receiver_nonexistent", edited(("topology.edges", [{"receiver": 4, "sender": 1}])),
     "topology.edges[0].receiver", "drone 4 does not exist"),
    ("edge_self_loop", edited(("topology.edges", [{"receiver": 1, "sender": 1}])),
     "topology.edges[0]", "own neighbour"),
    ("edge_weight_zero", edited(("topology.edges", [{"receiver": 1, "sender": 2, "weight": 0}])),
     "topology.edges[0].weight", "greater than 0"),
    ("unreachable_topology", edited(("topology.pinning", [1, 0, 0, 0]), ("topology.edges", [])),
     "topology", "no path from a pinned drone to drone1, drone2, drone3"),
    # --- reference
    ("reference_kind_unknown", edited(("reference.path.kind", "spiral")), "reference.path.kind",
     "'spiral'"),
    ("reference_kind_missing", edited(("reference.path", {"radius": 2.0})), "reference.path",
     "needs a 'kind' key"),
    ("yaw_kind_unknown", edited(("reference.yaw.kind", "wobble")), "reference.yaw.kind",
     "'wobble'"),
    ("helix_unknown_key", edited(("reference.path.radiuss", 2.0)), "reference.path.radiuss",
     "did you mean 'radius'?"),
    ("waypoints_times_count", edited(("reference.path", {**WAYPOINTS, "times": [0, 5]})),
     "reference.path.times", "2 entries for 3 points"),
    ("waypoints_not_increasing", edited(("reference.path", {**WAYPOINTS, "times": [0, 5, 5]})),
     "reference.path.times", "strictly increasing"),
    ("waypoints_one_point", edited(("reference.path", {**WAYPOINTS, "points": [[0, 2, 0]],
     "times": [0]})), "reference.path.points", "at least 2"),
    # --- funnel
    ("rho_inf_above_rho0", edited(("funnel.rho_inf", 3.0)), "funnel.rho_inf", "exceed rho0"),
    ("initial_error_outside_funnel", edited(("funnel.rho0", 1.0)), "funnel.rho0",
     "|E(0)| = 2.150 m >= rho0 = 1 m"),
    # The paper's own rho0 = 2: the leader starts exactly on the funnel, |E(0)| = rho0 fails.
    ("initial_error_on_funnel", edited(("funnel.rho0", 2.0)), "funnel.rho0", ">= rho0 = 2 m"),
    ("rho0_negative_axis", edited(("funnel.rho0", [2.5, -1.0, 2.5])), "funnel.rho0", "> 0"),
    ("decay_zero", edited(("funnel.decay", 0)), "funnel.decay", "> 0"),
    ("rho0_nan", edited(("funnel.rho0", math.nan)), "funnel.rho0[0]", "finite"),
    # --- expectations and safety
    ("expect_unknown_metric", edited(("expect.min_dist", {"max": 0.3})), "expect.min_dist",
     "did you mean 'min_distance_m'?"),
    ("expect_safe_3", edited(("expect.safe", 3)), "expect.safe", "true or false"),
    ("expect_bound_scalar", edited(("expect.min_distance_m", 0.3)), "expect.min_distance_m",
     "must be a bound"),
    ("expect_bound_unknown_key", edited(("expect.min_distance_m", {"maxx": 0.3})),
     "expect.min_distance_m.maxx", "unknown key 'maxx'"),
    ("expect_bound_nan", edited(("expect.min_distance_m", {"max": math.nan})),
     "expect.min_distance_m.max", "finite"),
    ("expect_bound_min_above_max", edited(("expect.min_distance_m", {"min": 0.3, "max": 0.2})),
     "expect.min_distance_m", "min (0.3) is above max (0.2)"),
    ("expect_not_mapping", edited(("expect", ["safe"])), "expect", "valid dictionary"),
    ("required_certificate_fails", edited(("safety.require_certificate", True)),
     "safety.require_certificate", "certificate fails"),
]

BAD_OVERRIDES: list[tuple[str, list[str], str, str]] = [
    ("set_unknown_key", ["funnel.rho00=3.0"], "funnel.rho00", "did you mean 'rho0'?"),
    ("set_unknown_section", ["funnell.rho0=3.0"], "funnell", "did you mean 'funnel'?"),
    ("set_without_equals", ["funnel.rho0"], "funnel.rho0", "key.path=value"),
    ("set_no_such_drone", ["drones[9].position=[0, 0, 0]"], "drones[9]", "no such list entry"),
    ("set_unparsable_value", ["funnel.rho0=[1,"], "funnel.rho0", "cannot parse the value"),
    ("set_bad_key_name", ["funnel.9x=1"], "funnel.9x", "not a key name"),
    ("set_into_a_number", ["duration.x=3"], "duration.x", "not a mapping"),
    ("set_wrong_type", ["funnel.rho_inf=wide"], "funnel.rho_inf", "a number (the same on x"),
    ("set_bool_for_number", ["platform.mass=true"], "platform.mass", "not true/false"),
    ("set_rho0_too_small", ["funnel.rho0=1.0"], "funnel.rho0", "|E(0)|"),
    ("set_drone_mass", ["drones[2].platform.mass=-1"], "drones[2].platform.mass", "> 0"),
    ("set_python_tag", ['description=!!python/object/apply:os.system ["touch {tmp}/SET_RAN"]'],
     "description", "cannot parse the value"),
]
# fmt: on


def _check_error(exc: pytest.ExceptionInfo, file: Path, key_path: str, fragment: str) -> None:
    err = exc.value
    assert exc.type is ScenarioError, f"{exc.type.__name__} instead of ScenarioError: {err}"
    assert err.file == str(file)
    assert err.key_path == key_path, str(err)
    assert fragment in err.reason, str(err)
    message = str(err)
    assert "\n" not in message and "\r" not in message
    assert message == (f"{file}: {key_path}: {err.reason}" if key_path else f"{file}: {err.reason}")
    assert err.__cause__ is None  # raised `from None`: no pydantic chain behind it
    assert "Traceback" not in message and "pydantic" not in message


@pytest.mark.parametrize(
    ("build", "key_path", "fragment"),
    [pytest.param(b, k, f, id=i) for i, b, k, f in BAD_INPUTS],
)
def test_bad_input_raises_scenario_error(tmp_path, build, key_path, fragment):
    path = build(tmp_path)
    with pytest.raises(Exception) as exc:  # noqa: B017 -- the exact type is asserted below
        ppfc_mj.load_scenario(path)
    _check_error(exc, path, key_path, fragment)
    assert not (tmp_path / "TAG_WAS_EXECUTED").exists()


@pytest.mark.parametrize(
    ("overrides", "key_path", "fragment"),
    [pytest.param(o, k, f, id=i) for i, o, k, f in BAD_OVERRIDES],
)
def test_bad_override_raises_scenario_error(tmp_path, overrides, key_path, fragment):
    overrides = [o.format(tmp=tmp_path) for o in overrides]
    with pytest.raises(Exception) as exc:  # noqa: B017 -- the exact type is asserted below
        ppfc_mj.load_scenario(PAPER, overrides)
    _check_error(exc, PAPER, key_path, fragment)
    assert not (tmp_path / "SET_RAN").exists()


def test_at_least_40_distinct_bad_inputs():
    ids = [c[0] for c in BAD_INPUTS] + [c[0] for c in BAD_OVERRIDES]
    assert len(set(ids)) == len(ids) >= 40
    assert len({c[2] for c in BAD_INPUTS}) >= 30  # distinct key paths named


def test_python_tag_is_never_executed(tmp_path):
    marker = tmp_path / "TAG_WAS_EXECUTED"
    path = tmp_path / "tagged.yaml"
    path.write_text(f'name: !!python/object/apply:os.system ["touch {marker}"]\n')
    with pytest.raises(ScenarioError) as exc:
        ppfc_mj.load_scenario(path)
    assert exc.value.key_path == "name"
    assert not marker.exists()


def test_scenario_yaml_is_only_read_with_safe_load():
    import yaml

    from ppfc_mj.scenario.load import StrictSafeLoader

    assert issubclass(StrictSafeLoader, yaml.SafeLoader)
    unsafe = ("yaml.load_all(", "full_load", "unsafe_load", "yaml.Loader",
              "UnsafeLoader", "FullLoader")  # fmt: skip
    for source in sorted((ROOT / "ppfc_mj").rglob("*.py")):
        for n, line in enumerate(source.read_text(encoding="utf-8").splitlines(), 1):
            assert not any(u in line for u in unsafe), f"{source}:{n}: {line}"
            if "yaml.load(" in line:  # only ever with the SafeLoader subclass
                assert "Loader=StrictSafeLoader" in line, f"{source}:{n}: {line}"


def test_duplicate_keys_are_rejected(tmp_path):
    text = PAPER.read_text(encoding="utf-8") + "\nfunnel: {rho0: 3.0}\n"
    path = tmp_path / "dup.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ppfc_mj.ScenarioError) as exc:
        ppfc_mj.load_scenario(path)
    assert "duplicate key 'funnel'" in str(exc.value)
    assert exc.value.file == str(path)


@pytest.mark.parametrize(
    ("seed", "duration", "key_path"),
    [
        pytest.param(-1, None, "seed", id="seed_negative"),
        pytest.param(None, math.nan, "duration", id="duration_nan"),
        pytest.param(None, math.inf, "duration", id="duration_inf"),
        pytest.param(None, 0.0, "duration", id="duration_zero"),
        pytest.param(None, -1.0, "duration", id="duration_negative"),
        pytest.param(None, 1e6, "duration", id="duration_too_long"),
    ],
)
def test_bad_cli_overrides_raise_scenario_error(seed, duration, key_path):
    scenario = ppfc_mj.load_scenario(PAPER)
    with pytest.raises(Exception) as exc:  # noqa: B017 -- the exact type is asserted below
        scenario.with_overrides(seed=seed, duration=duration)
    assert exc.type is ScenarioError
    assert exc.value.key_path == key_path
    assert exc.value.file == str(PAPER)


def test_parse_scenario_rejects_non_mappings():
    from ppfc_mj import parse_scenario

    for data in (None, [], "paper", 3):
        with pytest.raises(ScenarioError, match="must hold a mapping"):
            parse_scenario(data, file="x.yaml")


# --- good input


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_load(path):
    s = ppfc_mj.load_scenario(path)
    assert s.name == path.stem
    assert s.source_file == str(path)
    assert s.n_drones == len(s.topology.pinning) >= 1


def test_paper_scenario_values():
    s = ppfc_mj.load_scenario(PAPER)
    assert s.n_drones == 4
    assert s.funnel.rho0 == (2.5, 2.5, 2.5)  # a scalar is per-axis
    assert s.platform.inertia == (1.25, 1.25, 2.5)
    assert s.drones[1].attitude_deg == (10.0, 10.0, 10.0)
    assert s.physics_steps_per_control == 1
    assert s.physics_steps_per_log == 10


def test_overrides_apply(tmp_path):
    s = ppfc_mj.load_scenario(
        PAPER, ["funnel.rho0=3.0", "drones[1].velocity=[0, 0, 0]", "sensors.position_noise=0.01"]
    )
    assert s.funnel.rho0 == (3.0, 3.0, 3.0)
    assert s.drones[1].velocity == (0.0, 0.0, 0.0)
    assert s.sensors.position_noise == 0.01
    assert "# override: funnel.rho0=3.0" in s.source_text
    t = s.with_overrides(seed=7, duration=1.5)
    assert (t.seed, t.duration, s.seed, s.duration) == (7, 1.5, 0, 40.0)


def test_minimal_scenario_uses_documented_defaults(tmp_path):
    path = tmp_path / "minimal.yaml"
    path.write_text(
        "name: minimal\n"
        "drones: [{position: [0, 2, 0]}]\n"  # on the default helix at t = 0
        "topology: {pinning: [1]}\n"
    )
    s = ppfc_mj.load_scenario(path)
    assert (s.duration, s.seed, s.physics.timestep, s.physics.control_rate) == (40, 0, 1e-3, 1e3)
    assert s.reference.path.kind == "helix" and s.reference.yaw.kind == "sine"
    assert s.safety.distance == 0.25


def test_waypoints_reference_is_accepted(tmp_path):
    path = edited(("reference.path", WAYPOINTS))(tmp_path)
    s = ppfc_mj.load_scenario(path)
    assert s.reference.path.times == (0, 5, 10)


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    """Every leaf key path of raw scenario data (list entries by index)."""
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _leaves(v, (*path, k))]
    if isinstance(node, list) and node and all(isinstance(v, (dict, list)) for v in node):
        return [p for i, v in enumerate(node) for p in _leaves(v, (*path, i))]
    return [path]


BAD_VALUES = ("not-a-number", math.nan, [1, [2]], {"x": 1})


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_key_of_every_shipped_scenario_fails_cleanly(path):
    """Each leaf of each shipped file set to a wrong value: the scenario is either still valid
    or rejected with a ScenarioError naming the file; never another exception."""
    raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    checked = 0
    for leaf in _leaves(raw):
        for bad in BAD_VALUES:
            data = copy.deepcopy(raw)
            node = data
            for step in leaf[:-1]:
                node = node[step]
            node[leaf[-1]] = bad
            try:
                ppfc_mj.parse_scenario(data, file=str(path))
            except ScenarioError as exc:
                assert exc.file == str(path) and "\n" not in str(exc)
            checked += 1
    assert checked >= 4 * 10
