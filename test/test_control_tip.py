"""Tip controller on a toy linear arm: exact and wrong models, saturation, no wind-up."""
import numpy as np
import pytest

from bha_ros.control.tip_controller import ControllerGains, TipController
from bha_ros.errors import BhaError

ANGLES = np.deg2rad([0, 120, 240])
# The toy plant is a first-order lag without resonance: a short transition and a light
# filter are enough; the gains are stated here so the tests check the law, not a tuning.
TOY_GAINS = dict(ki=3.0, transition_s=0.5, filter_s=0.05)


class LinearArm:
    """tip = rest + B u: each bellows pushes the tip away from its side (m per Pa)."""

    def __init__(self, gain_m_per_bar: float = 0.1, axial_m_per_bar: float = 0.03):
        cols = []
        for section in (1.0, 0.6):
            for a in ANGLES:
                cols.append([-section * gain_m_per_bar * np.cos(a), -section * gain_m_per_bar * np.sin(a),
                             axial_m_per_bar])
        self.B = np.array(cols).T / 1e5
        self.rest = np.array([0.0, 0.0, 0.4])

    def static_tip(self, pressures_pa):
        return self.rest + self.B @ np.asarray(pressures_pa)

    def tip_jacobian(self, pressures_pa):
        return self.B.copy()


class LaggedPlant:
    """The 'real' arm: a different static gain and a first-order lag (time constant tau)."""

    def __init__(self, arm: LinearArm, tau_s: float = 0.15):
        self.arm, self.tau = arm, tau_s
        self.tip = arm.static_tip(np.zeros(6))

    def step(self, u, dt, disturbance=(0.0, 0.0, 0.0)):
        target = self.arm.static_tip(u) + np.asarray(disturbance)
        self.tip = target + (self.tip - target) * np.exp(-dt / self.tau)
        return self.tip


def run(controller, plant, target, seconds, dt=0.02, disturbance=(0.0, 0.0, 0.0)):
    controller.set_target(np.asarray(target))
    errors, outputs = [], []
    tip = plant.tip
    for _ in range(int(round(seconds / dt))):
        u = controller.update(tip, dt)
        tip = plant.step(u, dt, disturbance)
        errors.append(np.linalg.norm(tip - target))
        outputs.append(u)
    return np.array(errors), np.array(outputs)


def test_exact_model_feedforward_hits_target():
    arm = LinearArm()
    ctl = TipController(arm, 6)
    target = arm.static_tip(np.array([0.8, 0.1, 0.2, 0.5, 0.3, 0.1]) * 1e5)
    ff = ctl.set_target(target)
    assert ff.reachable
    np.testing.assert_allclose(arm.static_tip(ff.pressures_pa), target, atol=1e-6)
    assert np.all(ff.pressures_pa >= 0) and np.all(ff.pressures_pa <= ctl.gains.max_pressure_pa)


def test_wrong_model_converges_within_2mm_in_3s():
    true_arm = LinearArm(gain_m_per_bar=0.1, axial_m_per_bar=0.03)
    wrong = LinearArm(gain_m_per_bar=0.13, axial_m_per_bar=0.02)  # 30 % and -33 % off
    ctl = TipController(wrong, 6, ControllerGains(**TOY_GAINS))
    plant = LaggedPlant(true_arm)
    rng = np.random.default_rng(7)
    for _ in range(5):
        target = true_arm.static_tip(rng.uniform(0.1, 1.0, 6) * 1e5)
        errors, _ = run(ctl, plant, target, seconds=3.0)
        assert errors[-1] < 2e-3, f"final error {errors[-1] * 1e3:.2f} mm"


def test_unreachable_target_goes_to_nearest_point_without_windup():
    arm = LinearArm()
    ctl = TipController(LinearArm(gain_m_per_bar=0.12), 6, ControllerGains(**TOY_GAINS))
    plant = LaggedPlant(arm)
    far = np.array([0.5, 0.0, 0.4])  # half a metre sideways: far outside the reachable set
    ff = ctl.set_target(far)
    assert not ff.reachable and ff.distance_m > 0.1
    errors, outputs = run(ctl, plant, far, seconds=5.0)
    assert np.all(outputs >= 0) and np.all(outputs <= ctl.gains.max_pressure_pa)
    # No wind-up: the integral stays bounded by the pressure range.
    assert np.all(np.abs(ctl.integral_pa) <= ctl.gains.max_pressure_pa + 1e-6)
    reachable = arm.static_tip(np.array([0.2, 0.6, 0.4, 0.2, 0.5, 0.3]) * 1e5)
    errors, _ = run(ctl, plant, reachable, seconds=3.0)
    assert errors[-1] < 2e-3


def test_disturbance_rejected():
    arm = LinearArm()
    ctl = TipController(LinearArm(gain_m_per_bar=0.08), 6, ControllerGains(**TOY_GAINS))
    plant = LaggedPlant(arm)
    target = arm.static_tip(np.full(6, 0.5e5))
    run(ctl, plant, target, seconds=3.0)
    errors, _ = run(ctl, plant, target, seconds=3.0, disturbance=np.array([0.01, 0.0, 0.0]))
    assert errors.max() > 5e-3  # the 10 mm push is felt ...
    assert errors[-1] < 2e-3  # ... and rejected


def test_bad_gains_rejected():
    with pytest.raises(BhaError, match="max_pressure_pa"):
        TipController(LinearArm(), 6, ControllerGains(max_pressure_pa=2e5))
    with pytest.raises(BhaError, match="tip target"):
        TipController(LinearArm(), 6).set_target(np.array([np.nan, 0, 0]))


class BentArm(LinearArm):
    """LinearArm whose tip drops as it moves sideways (z - c r^2, as a bending trunk's):
    a blend of two targets' pressures takes its tip below the straight line between them."""

    drop_per_m = 2.0  # 1/m: 20 mm lower at 0.1 m sideways

    def static_tip(self, pressures_pa):
        tip = super().static_tip(pressures_pa)
        return tip - np.array([0.0, 0.0, self.drop_per_m * (tip[0] ** 2 + tip[1] ** 2)])

    def tip_jacobian(self, pressures_pa):
        tip = super().static_tip(pressures_pa)
        jac = self.B.copy()
        jac[2] -= 2.0 * self.drop_per_m * (tip[0] * self.B[0] + tip[1] * self.B[1])
        return jac


def _off_line_m(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> float:
    """Largest distance of `points` from the segment start-end, m."""
    direction = (end - start) / np.linalg.norm(end - start)
    along = np.clip((points - start) @ direction, 0.0, np.linalg.norm(end - start))
    return float(np.linalg.norm(points - start - np.outer(along, direction), axis=1).max())


def test_the_feedforward_follows_the_straight_line_between_targets():
    arm = BentArm()
    # The feedforward alone (ki 0) on the exact model, the plant being the model itself.
    ctl = TipController(arm, 6, ControllerGains(**{**TOY_GAINS, "ki": 0.0}))
    a = arm.static_tip(np.array([0.9, 0.0, 0.0, 0.9, 0.0, 0.0]) * 1e5)  # bent towards -x
    b = arm.static_tip(np.array([0.0, 0.45, 0.45, 0.0, 0.45, 0.45]) * 1e5)  # towards +x
    tip = a
    ctl.set_target(a)
    for _ in range(100):
        tip = arm.static_tip(ctl.update(tip, 0.02))  # a plant without lag: the model itself
    start_pa = ctl.output_pa.copy()
    ff = ctl.set_target(b)
    path = []
    for _ in range(int(TOY_GAINS["transition_s"] / 0.02) + 5):
        tip = arm.static_tip(ctl.update(tip, 0.02))
        path.append(tip)
    blended = [arm.static_tip(start_pa + s * (ff.pressures_pa - start_pa)) for s in np.linspace(0, 1, 50)]
    # The pressure blend dips by centimetres (the reason for the path); the path stays
    # within a millimetre (one Gauss-Newton step a period, here up to 16 mm a period).
    assert _off_line_m(np.array(blended), a, b) > 10e-3
    assert _off_line_m(np.array(path), a, b) < 1e-3
    assert np.linalg.norm(path[-1] - b) < 0.1e-3
