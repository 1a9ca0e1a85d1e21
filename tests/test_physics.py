"""The batched integrator against a tight-tolerance reference, crash and reset rules."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from vip.sim import physics
from vip.sim.physics import PhysicsParams

PYVIP = PhysicsParams()
MARS = PhysicsParams(name="mars", k_gravity_rad_s2=10.472)
STATES = [(0.1, 0.0), (-0.3, 0.5), (0.6, -1.5), (0.02, 2.0), (-0.9, 0.0)]


def reference(p: PhysicsParams, theta, omega, d, seconds):
    """Kick then solve_ivp (rtol 1e-11) over each 5-ms step."""
    f = lambda t, y: [y[1], p.k_gravity_rad_s2 * np.sin(y[0]) - p.k_spring_s2 * y[0] - p.k_damping_s * y[1]]
    for _ in range(int(round(seconds / p.dt_s))):
        th, om = physics.apply_joystick(p, np.array([theta]), np.array([omega]), np.array([d]))
        sol = solve_ivp(f, (0, p.dt_s), [th[0], om[0]], rtol=1e-11, atol=1e-12)
        theta, omega = sol.y[0, -1], sol.y[1, -1]
    return theta, omega


@pytest.mark.parametrize("p", [PYVIP, MARS, PhysicsParams(k_spring_s2=2.0, k_damping_s=0.5)])
@pytest.mark.parametrize("d", [0.0, 0.3, -1.0])
def test_one_second_matches_fine_reference(p, d):
    theta = np.array([s[0] for s in STATES])
    omega = np.array([s[1] for s in STATES])
    th, om = theta.copy(), omega.copy()
    for _ in range(200):
        th, om = physics.apply_joystick(p, th, om, np.full(th.shape, d))
        th, om = physics.integrate(p, th, om)
    for i, (t0, w0) in enumerate(STATES):
        rt, rw = reference(p, t0, w0, d, 1.0)
        assert th[i] == pytest.approx(rt, abs=1e-7)
        assert om[i] == pytest.approx(rw, abs=1e-6)


def test_joystick_is_a_velocity_kick_of_gain_times_dt():
    th, om = physics.apply_joystick(PYVIP, np.array([0.0]), np.array([0.0]), np.array([1.0]))
    assert om[0] == pytest.approx(0.1)  # REF: ω += 0.1·d rad/s per 5-ms step
    assert th[0] == 0.0


def test_zero_input_drift_is_off_by_default_and_pushes_away_when_on():
    th, _ = physics.apply_joystick(PYVIP, np.array([0.2, -0.2]), np.zeros(2), np.zeros(2))
    assert np.all(th == [0.2, -0.2])
    p = PhysicsParams(zero_input_drift_rad=0.01)
    th, _ = physics.apply_joystick(p, np.array([0.2, -0.2, 0.2]), np.zeros(3), np.array([0.0, 0.0, 0.5]))
    assert th == pytest.approx([0.21, -0.21, 0.2])


def test_crash_at_sixty_degrees():
    th = np.radians([59.99, 61.0, -61.0, 10.0])
    _, _, crashed = physics.step(PYVIP, th, np.array([0.0, 0.0, 0.0, 0.0]), np.zeros(4))
    assert crashed.tolist() == [False, True, True, False]


def test_reset_angles_within_ref_range_both_signs():
    rng = np.random.default_rng(0)
    th = physics.draw_reset_theta(PYVIP, rng, size=5000)
    deg = np.degrees(np.abs(th))
    assert deg.min() >= 7.16 and deg.max() <= 14.33
    assert 0.45 < (th > 0).mean() < 0.55


def test_destabilizing_definition():
    d = np.array([0.5, 0.5, -0.5, 0.0, 0.5])
    th = np.array([0.1, 0.1, -0.1, 0.1, -0.1])
    om = np.array([0.2, -0.2, -0.2, 0.2, -0.2])
    assert physics.is_destabilizing(th, om, d).tolist() == [True, False, True, False, False]


def test_a_rate_limited_device_clips_acceleration_and_velocity_and_is_unlimited_at_zero():
    from vip.config import ConfigError, physics_params

    dev = PhysicsParams(name="mars_device", k_gravity_rad_s2=10.472, accel_limit_rad_s2=np.pi,
                        velocity_limit_rad_s=np.radians(300.0))
    theta, omega = np.array([0.5, -0.5, 0.0]), np.array([0.0, 0.0, 5.235])
    th, om, crashed = physics.step(dev, theta, omega, np.array([1.0, 0.0, 1.0]))
    # full deflection + gravity would give > 20 rad/s²: clipped to π; gravity alone at −0.5 rad
    # is 10.47·sin(0.5) ≈ 5.0 rad/s² outward: clipped too; the third is at the velocity limit
    assert om == pytest.approx([np.pi * dev.dt_s, -np.pi * dev.dt_s, np.radians(300.0)])
    assert th == pytest.approx(theta + dev.dt_s * om) and not crashed.any()
    # a fall from rest at 15° cannot reach 60° in under 0.7 s on the limited device (0.65 s without)
    for p, fastest in ((dev, 0.7), (MARS, 0.6)):
        th, om, t = np.array([np.radians(15.0)]), np.zeros(1), 0.0
        while abs(th[0]) < p.crash_angle_rad:
            th, om, _ = physics.step(p, th, om, np.zeros(1))
            t += p.dt_s
        assert t > fastest
    # 0 limits are the unlimited integrator, bit for bit
    zero = PhysicsParams(k_gravity_rad_s2=10.472, accel_limit_rad_s2=0.0, velocity_limit_rad_s=0.0)
    assert np.array_equal(physics.step(zero, theta, omega, np.ones(3))[0], physics.step(MARS, theta, omega, np.ones(3))[0])
    with pytest.raises(ConfigError, match=r"^physics\.accel_limit_rad_s2=-1\.0 is invalid"):
        physics_params({"accel_limit_rad_s2": -1.0})
