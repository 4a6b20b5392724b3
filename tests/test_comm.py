"""Imperfect communication (``communication``: delay, loss, rate) and the distributed formation
error it needs, on both backends and for every built-in controller.

The channel is tested on its own (:class:`ppfc_mj.world.comm.Channel`: a delay of ``k`` control
periods shifts what a drone receives by exactly ``k`` steps, messages arrive every
``control_rate / rate`` steps, the age saw-tooths) and end to end, from the logged series of
real runs: with distributed coupling the logged formation error is what the drone formed of its
own tracking error and the messages it held, ``E_i = h_ii X_tilde_i(t) + sum_j h_ij
X_tilde_j(t - age)``, so the delay, the rate and the loss can be read back from it and from
``comm_age``.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ppfc_mj import ScenarioError, load_scenario, simulate
from ppfc_mj.control.laws.coupling import FormationCoupling
from ppfc_mj.control.topology import Topology
from ppfc_mj.runspec import build
from ppfc_mj.sim.parts import Inputs
from ppfc_mj.world.comm import Channel, ChannelSpec
from ppfc_mj.world.effects import Truth

ROOT = Path(__file__).resolve().parents[1]
PAPER_SAFE = ROOT / "scenarios" / "paper_safe.yaml"
CONTROLLERS = ("ppfc", "pid", "smc", "geometric")
T = 1e-3  # paper_safe's control period, s


def run(*overrides: str):
    return simulate(load_scenario(PAPER_SAFE, list(overrides)), progress=False)


def off_diagonal(h: np.ndarray) -> np.ndarray:
    return h - np.diag(np.diag(h))


def random_graph(n: int, seed: int) -> Topology:
    """A connected random digraph with every drone pinned or reached (several neighbours)."""
    rng = np.random.default_rng(seed)
    edges = [(i, j, float(rng.uniform(0.5, 2))) for i in range(n) for j in range(n)
             if i != j and rng.random() < 0.4]  # fmt: skip
    return Topology.from_edges(n, {0: 1.0, 3: 0.5}, edges)


def fly_channel(spec: ChannelSpec, messages: np.ndarray, arrived=None):
    """``received`` ``(T, n, 9)``, ``age`` ``(T, n)`` and the held send steps per step."""
    channel = Channel(spec)
    out, age, held = [], [], []
    for c, m in enumerate(messages):
        flags = None if arrived is None else arrived[c]
        out.append(channel.exchange(c, m, flags).copy())
        age.append(channel.age[:, 0].copy())
        held.append(channel.held_step.copy())
    return np.array(out), np.array(age), np.array(held)


# --- the channel on its own -------------------------------------------------------------------


def test_a_perfect_channel_delivers_the_neighbours_current_sums():
    topo = random_graph(7, 1)
    spec = ChannelSpec.of(topo.coupling, T)
    assert spec.perfect and spec.n_edges == np.count_nonzero(off_diagonal(topo.coupling))
    messages = np.random.default_rng(2).normal(size=(20, 7, 9))
    received, age, _ = fly_channel(spec, messages)
    want = off_diagonal(topo.coupling) @ messages  # (T, n, 9)
    np.testing.assert_allclose(received, want, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(age, 0.0)


@pytest.mark.parametrize("k", [1, 3, 10])
def test_a_delay_of_k_periods_shifts_what_is_received_by_exactly_k_steps(k):
    """Bit for bit: what drone i holds at step c is what the perfect channel gave at c - k;
    before step k, the handshake's step-0 messages."""
    topo = random_graph(6, 3)
    messages = np.random.default_rng(4).normal(size=(40, 6, 9))
    perfect, _, _ = fly_channel(ChannelSpec.of(topo.coupling, T), messages)
    delayed, age, _ = fly_channel(ChannelSpec.of(topo.coupling, T, delay_steps=k), messages)
    np.testing.assert_array_equal(delayed[k:], perfect[:-k])
    np.testing.assert_array_equal(delayed[:k], np.broadcast_to(perfect[0], delayed[:k].shape))
    assert not np.array_equal(delayed[k:], perfect[k:])  # it is a shift, not a copy
    heard = np.abs(off_diagonal(topo.coupling)).sum(axis=1) > 0
    steps = np.arange(40)
    want = np.broadcast_to(np.minimum(steps, k)[:, None] * T, age[:, heard].shape)
    np.testing.assert_allclose(age[:, heard], want, rtol=1e-15)
    np.testing.assert_array_equal(age[:, ~heard], 0.0)


@pytest.mark.parametrize(("every", "k"), [(4, 0), (4, 2), (5, 7)])
def test_messages_arrive_every_control_rate_over_rate_steps_and_the_age_saw_tooths(every, k):
    topo = random_graph(5, 5)
    spec = ChannelSpec.of(topo.coupling, T, delay_steps=k, every=every)
    messages = np.random.default_rng(6).normal(size=(60, 5, 9))
    received, age, held = fly_channel(spec, messages)
    steps = np.arange(60)
    # The message held was sent at the last send step s <= c - k (step 0 before that).
    sent = np.where(steps >= k, (np.maximum(steps - k, 0) // every) * every, 0)
    np.testing.assert_array_equal(held, np.broadcast_to(sent[:, None], held.shape))
    want = np.einsum("ij,tjq->tiq", off_diagonal(topo.coupling), messages[sent])
    np.testing.assert_allclose(received, want, rtol=0, atol=1e-14)
    # The age: c before the first arrival, then k + (c - k) mod every: a saw-tooth.
    tooth = np.where(steps >= k, k + (steps - k) % every, steps) * T
    heard = np.abs(off_diagonal(topo.coupling)).sum(axis=1) > 0
    np.testing.assert_allclose(age[:, heard], np.broadcast_to(tooth[:, None], age[:, heard].shape))
    assert age[k:, heard].max() == pytest.approx((k + every - 1) * T)


def test_a_lost_message_leaves_the_last_received_one_held():
    topo = random_graph(5, 7)
    spec = ChannelSpec.of(topo.coupling, T, delay_steps=2, loss=0.5)
    rng = np.random.default_rng(8)
    messages = rng.normal(size=(50, 5, 9))
    arrived = rng.random((50, spec.n_edges)) >= 0.5
    _, _, held = fly_channel(spec, messages, arrived)
    for c in range(1, 50):
        new = arrived[c] & (c >= 2)
        np.testing.assert_array_equal(held[c][new], c - 2)
        np.testing.assert_array_equal(held[c][~new], held[c - 1][~new])


def test_with_a_perfect_channel_the_coupled_accelerations_are_the_old_distributed_rule():
    """``(E_ddot - sum_j h_ij a_j) / h_ii`` from the messages equals the rule the PPF controller
    had, ``(E_ddot - (H - diag H) a) / diag H``, to rounding; and ``E`` equals ``H X_tilde``."""
    topo = random_graph(9, 9)
    rng = np.random.default_rng(10)
    x, v, a_prev, e_ddot = (rng.normal(size=(9, 3)) for _ in range(4))
    channel = Channel(ChannelSpec.of(topo.coupling, T))
    received = channel.exchange(0, np.hstack([x, v, a_prev]))
    coupling = FormationCoupling(topo.coupling, topo.coupling_inv, "distributed")
    h, diag = topo.coupling, np.diag(topo.coupling)
    np.testing.assert_allclose(coupling.accel(e_ddot, received),
                               (e_ddot - off_diagonal(h) @ a_prev) / diag[:, None],
                               rtol=1e-13, atol=1e-15)  # fmt: skip
    err, err_dot = coupling.errors(x, v, received)
    np.testing.assert_allclose(err, h @ x, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(err_dot, h @ v, rtol=1e-13, atol=1e-14)
    with pytest.raises(ValueError, match="received"):
        coupling.errors(x, v, None)


def test_arrival_flags_come_from_their_own_generator():
    """The flags follow the scenario seed; the sensor noise of a run is the same with or
    without a lossy channel (its own stream), so existing runs do not change."""
    noisy = ["sensors.position_noise=0.01", "duration=1"]
    lossy = build(load_scenario(PAPER_SAFE, [*noisy, "communication.loss=0.3"]))
    plain = build(load_scenario(PAPER_SAFE, noisy))
    seeded = build(load_scenario(PAPER_SAFE, [*noisy, "communication.loss=0.3", "seed=1"]))
    blocks = {}
    for name, spec in (("lossy", lossy), ("plain", plain), ("seeded", seeded)):
        inputs = Inputs(spec, Truth(spec.effects, spec.n_drones), np.random.default_rng(0))
        inputs.fill(0)
        blocks[name] = inputs
    np.testing.assert_array_equal(blocks["lossy"].noise, blocks["plain"].noise)
    assert blocks["lossy"].arrivals.shape == (256, lossy.channel.n_edges)
    assert blocks["plain"].arrivals.size == 0
    assert not np.array_equal(blocks["lossy"].arrivals, blocks["seeded"].arrivals)
    assert set(np.unique(blocks["lossy"].arrivals)) == {0.0, 1.0}


# --- end to end, from the logged series -------------------------------------------------------


def controlled(result, name: str) -> np.ndarray:
    """A series at the logged rows where the controller computed (every row but the last: the
    run ends on the state after its last control step)."""
    return getattr(result, name)[:-1]


def neighbour_part(result) -> np.ndarray:
    """``E - h_ii X_tilde`` per logged row ``(T, n, 3)``: the part of each drone's formation
    error made of what it received (no noise: the measurement is the logged truth)."""
    h = result.spec.topology.coupling
    x = controlled(result, "position_error")
    return controlled(result, "formation_error") - np.diag(h)[None, :, None] * x


def test_distributed_error_with_a_perfect_channel_is_h_x_tilde():
    r = run("duration=1", "controller.coupling=distributed", "logging.rate=1000")
    want = np.einsum("ij,tjk->tik", r.spec.topology.coupling, controlled(r, "position_error"))
    np.testing.assert_allclose(controlled(r, "formation_error"), want, rtol=0, atol=1e-13)
    assert "comm_age" not in r.series  # a perfect channel without a communication block


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_zero_delay_and_no_loss_reproduce_the_distributed_run_bit_for_bit(backend):
    args = ("duration=1", f"controller.backend={backend}")
    with_block = run(*args, "communication={delay: 0, loss: 0}")
    without = run(*args, "controller.coupling=distributed")
    assert with_block.spec.channel.perfect and without.spec.channel.perfect
    assert set(with_block.series) - set(without.series) == {"comm_age"}
    np.testing.assert_array_equal(with_block.comm_age, 0.0)
    for name, values in without.series.items():
        np.testing.assert_array_equal(with_block.series[name], values, err_msg=name)
    assert (with_block.status, with_block.steps) == (without.status, without.steps)
    np.testing.assert_array_equal(with_block.drone_min_distance, without.drone_min_distance)


def test_a_delay_shifts_the_received_tracking_errors_by_exactly_k_steps_end_to_end():
    """50 ms = 50 control periods: the neighbour part of each logged formation error is the
    neighbours' tracking error of 50 steps before (the step-0 one before that)."""
    k = 50
    r = run("duration=0.6", "communication.delay=0.05", "logging.rate=1000")
    assert r.spec.channel.delay_steps == k
    off = off_diagonal(r.spec.topology.coupling)
    x = controlled(r, "position_error")
    part = neighbour_part(r)
    np.testing.assert_allclose(part[k:], np.einsum("ij,tjk->tik", off, x[:-k]), atol=1e-13)
    np.testing.assert_allclose(part[:k], np.broadcast_to(off @ x[0], part[:k].shape), atol=1e-13)
    one_less = np.einsum("ij,tjk->tik", off, x[1 : -k + 1])
    assert np.abs(part[k:] - one_less).max() > 1e-4  # the shift is k, not k - 1
    heard = [1, 2]  # paper_safe: followers 1 and 2 hear each other, 0 and 3 no one
    np.testing.assert_allclose(r.comm_age[k:, heard, 0], k * T, rtol=1e-12)
    np.testing.assert_array_equal(r.comm_age[:, [0, 3], 0], 0.0)


def test_a_lower_rate_gives_a_saw_tooth_age_and_holds_the_messages_between_sends_end_to_end():
    every, k = 4, 2  # 250 Hz messages at 1 kHz control, 2 ms delay
    r = run("duration=0.3", "communication={delay: 0.002, rate: 250}", "logging.rate=1000")
    assert (r.spec.channel.every, r.spec.channel.delay_steps) == (every, k)
    steps = np.arange(len(r.t) - 1)
    tooth = np.where(steps >= k, k + (steps - k) % every, steps) * T
    np.testing.assert_allclose(controlled(r, "comm_age")[:, 1, 0], tooth, rtol=0, atol=1e-15)
    sent = np.where(steps >= k, ((steps - k) // every) * every, 0)
    off = off_diagonal(r.spec.topology.coupling)
    want = np.einsum("ij,tjk->tik", off, controlled(r, "position_error")[sent])
    np.testing.assert_allclose(neighbour_part(r), want, atol=1e-13)


def test_the_fraction_of_arrived_messages_is_within_a_binomial_bound_of_one_minus_loss():
    """Followers 1 and 2 each hear one neighbour; without delay and at the control rate a
    step's message arrived iff its age is 0. Over 2 x 20000 messages the fraction arrived is
    within 4 standard deviations of ``1 - p``, and a held message is ``m`` steps old with
    probability ``p^m (1 - p)`` (a geometric law: each message lost independently)."""
    p, duration = 0.2, 20.0
    r = run(f"duration={duration}", f"communication.loss={p}", "logging.rate=1000",
            "controller.on_breach=continue")  # fmt: skip
    age = np.rint(r.comm_age[1:, [1, 2], 0] / T).astype(int)  # row 0: the handshake
    m = age.size
    bound = 4 * np.sqrt(p * (1 - p) / m)
    fraction = np.mean(age == 0)
    print(f"loss {p}: {m} messages, arrived {fraction:.4f} (1 - p = {1 - p}, bound {bound:.4f})")
    assert abs(fraction - (1 - p)) <= bound
    for steps in (1, 2, 3):
        q = p**steps * (1 - p)
        assert abs(np.mean(age == steps) - q) <= 4 * np.sqrt(q * (1 - q) / m)


@pytest.mark.parametrize("kind", CONTROLLERS)
def test_every_controller_flies_paper_safe_over_a_delayed_channel(kind):
    args = ("duration=2", f"controller.kind={kind}", "controller.on_breach=continue")
    delayed = run(*args, "communication.delay=0.05")
    perfect = run(*args, "controller.coupling=distributed")
    inverse = run(*args)
    assert delayed.status == perfect.status == inverse.status == "completed"
    assert delayed.spec.channel.delay_steps == 50
    assert np.all(np.isfinite(delayed.position))
    for other in (perfect, inverse):
        assert np.abs(delayed.position - other.position).max() > 1e-4
    np.testing.assert_allclose(delayed.comm_age[60:, [1, 2], 0], 0.05)


@pytest.mark.parametrize("kind", ["smc", "geometric"])
def test_both_backends_agree_over_a_lossy_slow_channel(kind):
    """The two baselines FEATURES of test_fast_paths does not fly (it flies ppfc and pid)."""
    args = ("duration=0.5", f"controller.kind={kind}", "controller.on_breach=continue",
            "communication={delay: 0.01, loss: 0.3, rate: 200}")  # fmt: skip
    fast, ref = run(*args), run(*args, "controller.backend=numpy")
    assert fast.status == ref.status
    assert np.abs(fast.position - ref.position).max() <= 1e-10
    np.testing.assert_array_equal(fast.comm_age, ref.comm_age)
    scale = np.abs(ref.formation_error).max()
    np.testing.assert_allclose(fast.formation_error, ref.formation_error, atol=1e-8 * scale)


_LISTENER = """
from my_controller import FormationPD

SEEN = []


class Listener(FormationPD):
    def compute(self, t, meas, desired):
        SEEN.append(None if meas.received is None else meas.received.copy())
        return super().compute(t, meas, desired)
"""


def test_a_numpy_controller_of_your_own_sees_what_it_received(tmp_path, monkeypatch):
    (tmp_path / "comm_listener.py").write_text(_LISTENER)
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    monkeypatch.syspath_prepend(str(tmp_path))
    run("duration=0.01", "controller.kind=comm_listener:Listener", "controller.backend=numpy",
        "communication.delay=0.005")  # fmt: skip
    import comm_listener

    seen = comm_listener.SEEN
    assert len(seen) == 10 and all(r is not None and r.shape == (4, 9) for r in seen)
    np.testing.assert_array_equal(seen[0][[0, 3]], 0.0)  # drones 0 and 3 hear no one
    assert np.abs(seen[0][[1, 2]]).max() > 0.1
    np.testing.assert_array_equal(seen[5], seen[0])  # the handshake's messages, until 5 ms
    assert not np.array_equal(seen[6], seen[0])


def test_the_cli_runs_paper_safe_with_a_delay(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "ppfc_mj.cli", "run", str(PAPER_SAFE), "--set",
         "communication.delay=0.05", "--out", str(tmp_path / "out"), "--no-record"],
        capture_output=True, text=True, timeout=600, cwd=tmp_path,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    assert proc.returncode in (0, 1), proc.stderr
    assert (tmp_path / "out" / "summary.json").exists()


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        (["communication.delay=0.0125"], "communication.delay", "nearest: 0.012 s or 0.013 s"),
        (["communication.rate=300"], "communication.rate", "nearest: 333.333 Hz or 250 Hz"),
        (["communication.rate=2000"], "communication.rate", "nearest: 1000 Hz"),
        (["communication.loss=1"], "communication.loss", "less than 1"),
        (["communication.delay=-0.01"], "communication.delay", "greater than or equal to 0"),
        (["communication.delay=0", "controller.coupling=inverse"], "controller.coupling",
         "distributed"),
    ],
)  # fmt: skip
def test_bad_communication_is_one_line_naming_the_key(overrides, key, words):
    with pytest.raises(ScenarioError) as info:
        load_scenario(PAPER_SAFE, overrides)
    message = str(info.value)
    assert "\n" not in message
    assert f": {key}: " in message and words in message, message
