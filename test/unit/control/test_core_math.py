"""Core math: reference, power functions, kinematics, plant, HOSMDO, control laws, mapping."""
from __future__ import annotations

import math

import numpy as np
import pytest

from heli_ft_control.control.controllers import ControllerConfig
from heli_ft_control.control.observer import DisturbanceEstimateValue, hosmdo_gains, hosmdo_step
from heli_ft_control.control.plugins import load_controller
from heli_ft_control.control.reference import Reference, ReferenceConfig, ReferenceSample
from heli_ft_control.records import VehicleState
from heli_sim.kinematics import euler_rates, rotation, spow
from heli_sim.model import HeliModel
from heli_sim.plant import Plant, PlantConfig
from heli_sim.wind import WindConfig, WindNoise

CALM = dict(uncertainty=0.0, wind=WindConfig(enabled=False))
HOVER = np.zeros(4)     # hover trim: every command is a deviation from it (docs/MODEL.md, "Plant")


def R_of(e):
    return np.array(rotation(*(float(v) for v in e)))


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def angular_accel_np(model, w, u):
    """Nominal -J^-1 (w x J w) + A w + B u, written with numpy."""
    w = np.asarray(w, dtype=float)
    return -model.Jinv @ np.cross(w, model.J @ w) + model.A @ w + model.B @ np.asarray(u, dtype=float)


# ---------------------------------------------------------------- reference
@pytest.mark.parametrize("smooth", [0.0, 2.0])
@pytest.mark.parametrize("t", [0.5, 3.0, 7.4, 8.3, 12.0, 21.7, 29.0])
def test_reference_derivatives_match_finite_differences(t, smooth):
    ref = Reference(ReferenceConfig(smooth_switch=smooth))
    h = 1e-4
    for n in range(4):
        num = (ref.sample(t + h).pos[n] - ref.sample(t - h).pos[n]) / (2 * h)
        ana = ref.sample(t).pos[n + 1]
        assert np.allclose(num, ana, rtol=1e-5, atol=1e-5 * (1 + np.abs(ana).max())), (n, num, ana)


def test_reference_is_the_papers_eq56():
    ref = Reference()
    s = ref.sample(5.0)
    assert np.allclose(s.pos[0], [0.0, 0.0, -7 * (1 - math.exp(-1.5))])
    s = ref.sample(7.0 + 23.0 / 4)
    assert np.allclose(s.pos[0], [20.0, 0.0, -7 * (1 - math.exp(-0.3 * (7 + 23 / 4)))], atol=1e-12)
    # the velocity step of the paper's switch: 10 * 4 pi / 23 m/s in y
    jump = ref.sample(7.0 + 1e-9).pos[1, 1] - ref.sample(7.0).pos[1, 1]
    assert jump == pytest.approx(10 * 4 * math.pi / 23, rel=1e-6)


# ---------------------------------------------------------------- [x]^a
def test_signed_power_and_inverse():
    x = np.array([-3.0, -0.2, 0.0, 1e-9, 0.7, 5.0])
    for a in (29 / 31, 27 / 31, 23 / 31, 0.5):
        y = np.array([spow(v, a) for v in x])
        assert np.all(np.sign(y) == np.sign(x))
        assert np.allclose([spow(v, 1 / a) for v in y], x, rtol=1e-12, atol=1e-15)
        assert np.allclose([spow(-v, a) for v in x], -y)


# ---------------------------------------------------------------- kinematics
def test_rotation_is_proper_and_zyx():
    rng = np.random.default_rng(1)
    for _ in range(20):
        e = rng.uniform([-1.2, -1.2, -3.1], [1.2, 1.2, 3.1])
        R = R_of(e)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        phi, th, psi = e
        Rx = np.array([[1, 0, 0], [0, math.cos(phi), -math.sin(phi)], [0, math.sin(phi), math.cos(phi)]])
        Ry = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]])
        Rz = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        assert np.allclose(R, Rz @ Ry @ Rx)


def test_euler_rates_are_consistent_with_dR_equals_R_S_omega():
    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(20):
        e = rng.uniform([-1.2, -1.2, -3.1], [1.2, 1.2, 3.1])
        w = rng.normal(size=3)
        de = np.array(euler_rates(e[0], e[1], *w))
        dR_num = (R_of(e + h * de) - R_of(e - h * de)) / (2 * h)
        assert np.allclose(dR_num, R_of(e) @ skew(w), atol=1e-7)


# ---------------------------------------------------------------- plant
def _numpy_derivative(plant: Plant, s, u, qw):
    """The plant's equations (module docstring of heli_sim.plant) written again with numpy matrices."""
    m = plant.config.model
    s = np.asarray(s)
    V, E, W, fl = s[3:6], s[6:9], s[9:12], s[12:14]
    tf = plant.config.servo_lag
    ubar = np.array([u[0], fl[0], fl[1], u[3]]) if tf > 0 else np.asarray(u)
    dw = np.asarray(plant.config.wind.mean) + s[14:16]
    d = plant.delta @ s[3:12] + np.asarray(m.B_wind) @ dw
    R = R_of(E)
    w = (R.T @ V)[2]
    dV = np.array([0.0, 0.0, m.g]) + R[:, 2] * (-m.g + m.Z_w * w + m.Z_col * u[0]) + d[0:3]
    dW = angular_accel_np(m, W, ubar) + d[3:6]
    dfl = np.array([-W[1] + (u[1] - fl[0]) / tf, -W[0] + (u[2] - fl[1]) / tf]) if tf > 0 else np.zeros(2)
    wc = plant.config.wind
    ddr = -s[14:16] / wc.tau_c + wc.rho * np.asarray(qw)
    phi, th = E[0], E[1]
    Psi = np.array([[1.0, math.sin(phi) * math.tan(th), math.cos(phi) * math.tan(th)],
                    [0.0, math.cos(phi), -math.sin(phi)],
                    [0.0, math.sin(phi) / math.cos(th), math.cos(phi) / math.cos(th)]])
    return np.concatenate([V, dV, Psi @ W, dW, dfl, ddr])


def test_compiled_derivative_equals_model_equations():
    plant = Plant(PlantConfig(), seed=3, duration=1.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = rng.normal(size=16) * 0.5
        u = tuple(rng.normal(size=4) * 0.1)
        qw = tuple(rng.normal(size=2))
        assert np.allclose(plant.derivative(s, u, qw), _numpy_derivative(plant, s, u, qw), rtol=1e-12, atol=1e-12)


def test_hover_trim_is_an_equilibrium():
    for lag in (0.0, 0.1):
        plant = Plant(PlantConfig(servo_lag=lag, **CALM), seed=0, duration=2.0)
        assert np.allclose(plant.derivative(plant.s, HOVER, (0.0, 0.0)), 0.0, atol=1e-15)
        for _ in range(200):
            plant.step(HOVER, 0.005)
        assert np.allclose(plant.s, 0.0, atol=1e-12)


def test_torque_free_rigid_body_conserves_angular_momentum():
    model = HeliModel(tau=0.0, N_r=0.0)          # A = 0
    plant = Plant(PlantConfig(model=model, servo_lag=0.0, **CALM, guard_angle=math.radians(89.9)),
                  seed=0, duration=3.0)
    plant.s[9:12] = [0.3, -0.2, 0.5]
    plant.s[6:9] = [0.1, -0.05, 0.2]

    def momentum():
        s = plant.s
        return R_of(s[6:9]) @ model.J @ np.array(s[9:12])

    h0 = momentum()
    energy0 = 0.5 * np.array(plant.s[9:12]) @ model.J @ np.array(plant.s[9:12])
    for _ in range(300):
        plant.step((0.0, 0.0, 0.0, 0.0), 0.005)
    assert np.linalg.norm(momentum() - h0) < 1e-9 * np.linalg.norm(h0)
    energy = 0.5 * np.array(plant.s[9:12]) @ model.J @ np.array(plant.s[9:12])
    assert energy == pytest.approx(energy0, rel=1e-9)


def test_same_seed_same_run_bit_for_bit_and_seeds_differ():
    def trajectory(seed):
        p = Plant(PlantConfig(), seed=seed, duration=1.0)
        out = []
        for _ in range(100):
            p.step((0.01, 0.001, -0.002, 0.0), 0.005)
            out.append(p.s.copy())
        return np.array(out), p.delta
    a, da = trajectory(7)
    b, db = trajectory(7)
    c, dc = trajectory(8)
    assert np.array_equal(a, b) and np.array_equal(da, db)
    assert not np.array_equal(a, c) and not np.array_equal(da, dc)
    assert np.all(np.abs(da) < 0.5)


def test_wind_state_matches_exact_held_noise_recursion_and_stationary_std():
    wc = WindConfig()
    plant = Plant(PlantConfig(uncertainty=0.0, wind=wc), seed=11, duration=10.0)
    plant.track_truth = False
    # freeze the airframe: only the wind state matters here
    dr = np.zeros(2)
    a = math.exp(-wc.noise_period / wc.tau_c)
    for n in range(100):
        q = np.array(plant.wind_noise.sample(n * wc.noise_period))
        dr = a * dr + wc.rho * wc.tau_c * (1 - a) * q
    for _ in range(2000):
        plant.s[0:14] = [0.0] * 14
        plant.step((0.0,) * 4, 0.005)
    assert np.allclose(plant.s[14:16], dr, atol=1e-9)
    # stationary std of the recursion against the closed form
    rng = np.random.default_rng(0)
    noise = WindNoise(wc, 20000.0, rng)
    x, xs = np.zeros(2), []
    for n in range(200000):
        x = a * x + wc.rho * wc.tau_c * (1 - a) * np.array(noise.sample(n * wc.noise_period))
        xs.append(x[0])
    assert np.std(xs[1000:]) == pytest.approx(wc.stationary_std(), rel=0.05)
    assert wc.stationary_std() == pytest.approx(0.731, abs=0.001)


def test_truth_moment_includes_the_servo_lag_mismatch():
    plant = Plant(PlantConfig(servo_lag=0.1, **CALM), seed=0, duration=1.0)
    plant.step((0.0, 0.02, -0.01, 0.0), 0.005)
    truth = plant.truth()
    s = plant.s
    model = plant.config.model
    omega_dot = np.array(plant.derivative(s, plant.last_u, (0.0, 0.0))[9:12])
    f_obs = angular_accel_np(model, s[9:12], plant.last_u)
    assert np.allclose(truth["moment"], omega_dot - f_obs, atol=1e-12)
    assert np.linalg.norm(truth["moment"]) > 1.0


# ---------------------------------------------------------------- HOSMDO
def test_hosmdo_converges_in_finite_time_to_d_and_its_derivatives():
    def d(t):
        return np.stack([np.sin(t) + 0.5 * np.cos(2 * t), 2.0 + 0.3 * np.sin(1.5 * t)], axis=-1)

    def dd(t):
        return np.stack([np.cos(t) - np.sin(2 * t), 0.45 * np.cos(1.5 * t)], axis=-1)

    def ddd(t):
        return np.stack([-np.sin(t) - 2 * np.cos(2 * t), -0.675 * np.sin(1.5 * t)], axis=-1)

    def f(t):                                   # known part
        return np.stack([np.cos(0.5 * t), np.full_like(t, -1.0)], axis=-1)

    L = np.array([10.0, 10.0])      # |d'''| <= 1 + 4 = 5 and 1.0125
    gains = hosmdo_gains(L)
    z = np.zeros((4, 2))
    dt, T = 1e-4, 6.0
    n = int(T / dt)
    t = np.arange(n) * dt
    tm, tn = t + dt / 2, t + dt
    known = f(t)
    # exact integration of x' = f + d over [t, t + dt] (midpoint, fine at this dt)
    increment = dt * (f(tm) + d(tm))
    x = np.array([0.3, -0.2])
    z[0] = x
    est = np.zeros((n, 3, 2))                   # z1, z2, z3 after the step to tn
    for k in range(n):
        hosmdo_step(z, gains, x, known[k], dt)
        x = x + increment[k]
        est[k] = z[1:]
    err = [np.abs(est[:, 0] - d(tn)), np.abs(est[:, 1] - dd(tn)), np.abs(est[:, 2] - ddd(tn))]
    late, early = tn > 3.0, tn < 0.05
    assert err[0][late].max() < 1e-3
    assert err[1][late].max() < 5e-3
    assert err[2][late].max() < 5e-2
    assert err[0][early].max() > 0.1      # it did have something to converge from


# ---------------------------------------------------------------- control laws
def _state(rng):
    return VehicleState(position=rng.normal(size=3) * 0.2, velocity=rng.normal(size=3) * 0.2,
                        euler=rng.normal(size=3) * 0.1, omega=rng.normal(size=3) * 0.1)


def _law(mode, dt=0.005, model=HeliModel(), **kw):
    ctrl = load_controller(mode)
    ctrl.reset(model, ControllerConfig(mode=mode, **kw), dt)
    return ctrl


def _ref(rng):
    return ReferenceSample(t=0.0, pos=rng.normal(size=(5, 3)) * 0.1, yaw=0.05, yaw_rate=0.01, yaw_accel=0.0)


def test_ft_law_tends_to_bs_as_the_power_increment_tends_to_zero():
    model = HeliModel()
    rng = np.random.default_rng(5)
    for _ in range(5):
        st, ref = _state(rng), _ref(rng)
        bs = _law("bs", model=model).compute(0.0, st, ref, None)
        diffs = []
        for tau in (-0.1, -0.01, -1e-3, -1e-5):
            ft = _law("ft", model=model, tau_exp=tau).compute(0.0, st, ref, None)
            diffs.append(np.abs(ft - bs).max())
        assert diffs[-1] < 1e-4 * (1 + np.abs(bs).max())
        assert diffs == sorted(diffs, reverse=True)


def test_ft_gain_relative_to_bs_grows_as_errors_shrink():
    """What 'FT approaches BS near zero error' really means: [e]^r = e at |e| = 1 only; the
    FT/BS gain ratio |e|^(r-1) grows without bound (slowly) as |e| -> 0. Recorded in
    docs/MODEL.md; the test that FT tends to BS is the tau -> 0 one above."""
    r2 = 29 / 31
    ratios = [abs(spow(e, r2)) / abs(e) for e in (1.0, 1e-2, 1e-4, 1e-8)]
    assert ratios[0] == pytest.approx(1.0)
    assert ratios == sorted(ratios)
    assert ratios[-1] > 3.0


def test_ft_do_with_zero_estimate_equals_ft():
    model = HeliModel()
    rng = np.random.default_rng(6)
    st, ref = _state(rng), _ref(rng)
    a = _law("ft_do", model=model).compute(0.0, st, ref, DisturbanceEstimateValue.zero())
    b = _law("ft", model=model).compute(0.0, st, ref, None)
    assert np.array_equal(a, b)
    # and a nonzero estimate does change FT+DO's command
    est = DisturbanceEstimateValue(*(np.full(3, 0.3) for _ in range(6)))
    assert not np.array_equal(_law("ft_do", model=model).compute(0.0, st, ref, est), b)


@pytest.mark.parametrize("mode", ["ft_do", "ft", "bs"])
def test_input_mapping_inverts_the_model_exactly(mode):
    model = HeliModel()
    rng = np.random.default_rng(7)
    for _ in range(10):
        st, ref = _state(rng), _ref(rng)
        dt = 0.005
        ctrl = _law(mode, dt=dt, model=model)
        ctrl.thrust[:] = model.m * model.g * rng.uniform(0.8, 1.2), rng.normal()
        T, Td = ctrl.thrust
        command = ctrl.compute(0.0, st, ref, DisturbanceEstimateValue.zero())
        M = np.array(ctrl.diagnostics["transition_moment"])
        # commanded body angular acceleration is exactly the transition control
        assert np.allclose(angular_accel_np(model, st.omega, command), M, rtol=1e-12, atol=1e-12)
        # thrust acceleration -g + Z_w w + Z_col col equals -T_m/m at mid-period
        Tdd = ctrl.diagnostics["thrust_accel"]
        T_mid = T + 0.5 * dt * Td + 0.125 * dt * dt * Tdd
        R = R_of(st.euler)
        w = R[:, 2] @ st.velocity
        assert -model.g + model.Z_w * w + model.Z_col * command[0] == pytest.approx(-T_mid / model.m, rel=1e-12)
        # and [T M_theta, -T M_phi, T''] = -m R^T u_P reproduces the position-loop input
        assert ctrl.thrust[0] == pytest.approx(T + dt * Td + 0.5 * dt * dt * Tdd)


def test_guard_ends_run_instead_of_nan():
    from heli_sim.errors import Diverged
    ctrl = _law("ft_do")
    st = VehicleState(position=np.zeros(3), velocity=np.zeros(3), euler=np.array([math.radians(87), 0.0, 0.0]),
                      omega=np.zeros(3))
    with pytest.raises(Diverged) as info:
        ctrl.compute(1.5, st, Reference().sample(1.5), None)
    assert info.value.time == 1.5 and "roll 87.0 deg" in info.value.reason


def test_sil_calls_a_finished_run_with_a_short_bag_incomplete():
    """sil exits 1 when a finished run's bag misses per-step messages (the recorder's log says which)."""
    from heli_ft_control import topics
    from heli_ft_control.ros.launcher.plan import missing_steps
    full = {t: 401 for t in topics.PER_STEP}
    assert missing_steps(full, 401) == ""
    assert missing_steps({t: n for t, n in full.items() if t != topics.DIAGNOSTICS}, 401) == ""   # optional
    short = dict(full, **{topics.STATE: 73})
    assert missing_steps(short, 401) == f"{topics.STATE} 73 of 401"
    no_cmd = {t: n for t, n in full.items() if t != topics.COMMAND}
    assert topics.COMMAND in missing_steps(no_cmd, 401)
    assert missing_steps(no_cmd, 401, warned=(topics.COMMAND,)) == ""        # a VOLATILE offer, reported
