"""The 3D model against an independent engine: MuJoCo, open loop, from the same initial states.

Relative error of a signal over a window: ``max_t |mujoco(t) - model(t)| / max_t |model(t)|``,
per component (``phi_x`` and ``phi_y``; the ball's x and y displacement from its start), over
the samples before the model's body first tilts by 0.25 rad (tilt ``acos(cos phi_x cos phi_y)``).
"""

from __future__ import annotations

import subprocess
import sys

import mujoco
import numpy as np
import pytest

from ballbotnav.dynamics.model import Ballbot, RobotParams, ball_position
from ballbotnav.testing.mujoco_model import (
    BALL,
    BODY,
    body_yaw,
    drive_torque,
    mjcf,
    mujoco_state,
    state_from_mujoco,
)

DT = 5e-4  # MuJoCo's step and the model's: contact softness, not integration, limits agreement
SUBSTEPS = 4  # one sample every 2 ms
SAMPLES = 300  # 0.6 s; both runs tilt past 0.25 rad within it
MAX_TILT = 0.25

CASES = {
    "free fall from a diagonal lean": (np.array([-0.05, -0.03, 0.05, 0.03]), np.zeros(2)),
    "constant torques in both planes": (np.zeros(4), np.array([2.0, -1.5])),
}


def run_mujoco(
    params: RobotParams, q0: np.ndarray, tau: np.ndarray, yaw: str
) -> tuple[np.ndarray, np.ndarray]:
    """Sampled ``q`` (SAMPLES, 4) and body yaw (SAMPLES,) of MuJoCo simulating the robot
    ``params`` from rest at ``q0`` with the drive torques ``tau`` held, the torque pair
    recomputed from the lean every step."""
    model = mujoco.MjModel.from_xml_string(mjcf(params, DT, yaw=yaw))
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = mujoco_state(q0, np.zeros(4), params, yaw=yaw)
    ball, body = model.body(BALL).id, model.body(BODY).id
    qs, yaws = [], []
    for _ in range(SAMPLES):
        q, _ = state_from_mujoco(data.qpos, data.qvel, params, yaw=yaw)
        qs.append(q)
        yaws.append(body_yaw(data.qpos) if yaw == "free" else 0.0)
        for _ in range(SUBSTEPS):
            phi_x = state_from_mujoco(data.qpos, data.qvel, params, yaw=yaw)[0][2]
            torque = drive_torque(tau, phi_x)
            data.xfrc_applied[ball, 3:] = torque
            data.xfrc_applied[body, 3:] = -torque
            mujoco.mj_step(model, data)
    return np.array(qs), np.array(yaws)


def run_model(bot: Ballbot, q0: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Sampled ``q`` (SAMPLES, 4) of the project's model ``bot`` from rest at ``q0``."""
    q, qd = q0.astype(float), np.zeros(4)
    qs = []
    for _ in range(SAMPLES):
        qs.append(q)
        q, qd = bot.step(q, qd, tau, DT, steps=SUBSTEPS)
    return np.array(qs)


def before_the_fall(model_q: np.ndarray) -> np.ndarray:
    """The samples (SAMPLES,) before the model's body first tilts by MAX_TILT."""
    tilt = np.arccos(np.cos(model_q[:, 2]) * np.cos(model_q[:, 3]))
    window = np.cumprod(tilt < MAX_TILT).astype(bool)
    assert 50 < window.sum() < SAMPLES, "the window should end with the fall, well into the run"
    return window


def relative_errors(
    model_q: np.ndarray, mujoco_q: np.ndarray, r: float
) -> tuple[np.ndarray, np.ndarray]:
    """Relative errors (see the module docstring) of the lean (2,) and the ball displacement
    (2,) before the fall, for a ball of radius ``r``."""
    window = before_the_fall(model_q)
    model_x, mujoco_x = ball_position(model_q, r), ball_position(mujoco_q, r)
    model_d, mujoco_d = model_x - model_x[0], mujoco_x - mujoco_x[0]

    def rel(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
        return np.abs(a[window] - ref[window]).max(0) / np.abs(ref[window]).max(0)

    return rel(mujoco_q[:, 2:4], model_q[:, 2:4]), rel(mujoco_d, model_d)


@pytest.mark.parametrize("case", CASES)
def test_free_body_matches_the_model(case: str, bot: Ballbot, params: RobotParams) -> None:
    """The issue's check: body on a free joint; lean within 1 %, ball displacement within 3 %.

    The free body may yaw, which the model forbids: it yaws about 0.8 degrees before the fall,
    and that freedom is the whole of the difference, about 3e-4 (compare the held body below).
    """
    q0, tau = CASES[case]
    model_q = run_model(bot, q0, tau)
    mujoco_q, yaw = run_mujoco(params, q0, tau, "free")
    lean_err, disp_err = relative_errors(model_q, mujoco_q, params.ball_radius)
    assert lean_err.max() < 0.01
    assert disp_err.max() < 0.03
    assert np.abs(yaw[before_the_fall(model_q)]).max() < np.radians(2.0)
    # Both really moved: the ball rolled several centimetres in each direction.
    r = params.ball_radius
    assert np.abs(ball_position(model_q, r) - ball_position(q0, r)).max(0).min() > 0.05


@pytest.mark.parametrize("case", CASES)
def test_body_with_yaw_held_matches_the_model_closely(
    case: str, bot: Ballbot, params: RobotParams
) -> None:
    """With the body on the model's own lean hinges (no yaw), the engines agree to 5e-5.

    What is left is MuJoCo's contact softness (about 5e-6 at this step). The bound is tight
    enough to catch a wrong body yaw-inertia term (dropping ``I_zz`` gives about 3e-4) or the
    drive torque without its vertical part (about 1e-4).
    """
    q0, tau = CASES[case]
    lean_err, disp_err = relative_errors(
        run_model(bot, q0, tau), run_mujoco(params, q0, tau, "held")[0], params.ball_radius
    )
    assert lean_err.max() < 5e-5
    assert disp_err.max() < 5e-5


@pytest.mark.parametrize("yaw", ["free", "held"])
def test_torque_in_x_keeps_the_motion_in_the_xz_plane(
    yaw: str, bot: Ballbot, params: RobotParams
) -> None:
    # The torque drives the ball toward +x, so the body falls toward -x, the way it leans.
    q0, tau = np.array([0.02, 0.0, -0.02, 0.0]), np.array([1.0, 0.0])
    model_q = run_model(bot, q0, tau)
    mujoco_q, body_yaws = run_mujoco(params, q0, tau, yaw)
    for q in (model_q, mujoco_q):
        assert np.abs(q[:, 2]).max() > 0.25, "it should fall over in the x-z plane"
        assert np.abs(q[:, [1, 3]]).max() < 1e-12
    assert np.abs(body_yaws).max() < 1e-12


@pytest.mark.parametrize("yaw", ["free", "held"])
def test_state_conversion_round_trips_and_rolls_without_slip(yaw: str, params: RobotParams) -> None:
    rng = np.random.default_rng(7)
    q, qd = rng.uniform(-0.3, 0.3, (5, 4)), rng.uniform(-1.0, 1.0, (5, 4))
    qpos, qvel = mujoco_state(q, qd, params, yaw=yaw)
    back_q, back_qd = state_from_mujoco(qpos, qvel, params, yaw=yaw)
    np.testing.assert_allclose(back_q, q, atol=1e-12)
    np.testing.assert_allclose(back_qd, qd, atol=1e-12)

    model = mujoco.MjModel.from_xml_string(mjcf(params, DT, yaw=yaw))
    data = mujoco.MjData(model)
    ball, r = model.body(BALL).id, params.ball_radius
    velocity = np.zeros(6)  # [angular, linear] of the ball centre in world axes
    for i in range(len(q)):
        data.qpos[:], data.qvel[:] = qpos[i], qvel[i]
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.xpos[ball], [*ball_position(q[i], r), r], atol=1e-12)
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, ball, velocity, 0)
        contact_point_velocity = velocity[3:] + np.cross(velocity[:3], [0.0, 0.0, -r])
        np.testing.assert_allclose(contact_point_velocity, 0.0, atol=1e-12)


def test_drive_torque_signs() -> None:
    """``tau_x > 0`` spins the ball about +y (rolling toward +x), ``tau_y > 0`` about -x."""
    np.testing.assert_allclose(drive_torque([1.0, 0.0], 0.3), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(drive_torque([0.0, 1.0], 0.0), [-1.0, 0.0, 0.0])


def test_mjcf_rejects_an_unknown_yaw_mode(params: RobotParams) -> None:
    with pytest.raises(ValueError, match="yaw must be 'free' or 'held', got 'locked'"):
        mjcf(params, DT, yaw="locked")


def test_mjcf_module_does_not_import_mujoco() -> None:
    code = "import sys, ballbotnav.testing.mujoco_model; sys.exit('mujoco' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
