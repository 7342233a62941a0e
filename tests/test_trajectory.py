"""The desired path of eq. (40) and its joint-space reference by inverse kinematics.

Shapes: t (T,); Cartesian position/velocity/acceleration (T, 3); q_d, q̇_d, q̈_d (T, n = 3).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
from conftest import PAPER_Q0

from neurosmc.robot import RigidBodyRobot
from neurosmc.trajectories import JointReference, SlantedCircle, joint_reference_from_cartesian
from neurosmc.trajectories.cartesian import smallest_singular_value

SEVEN_DOF_URDF = Path(__file__).resolve().parent / "assets" / "seven_dof_arm.urdf"
DT = 1e-3
NUM = 7000  # 7 s on the 1 ms control grid
# Central differences on the grid agree with the analytic derivatives to O(dt²): measured
# max |Δq/2dt − q̇_d| ≈ 0.19 dt² and max |Δq̇/2dt − q̈_d| ≈ 0.36 dt² (rad/s, rad/s²), against
# |q̇_d| ≤ 0.54 rad/s and |q̈_d| ≤ 0.65 rad/s². The bound leaves ~5x.
FD_BOUND = 2.0 * DT**2


def _grid(num: int = NUM, dt: float = DT) -> torch.Tensor:
    # float64 on purpose: torch.arange(num) * dt would be float32, whose rounding of t (~4e-7 s
    # at t = 7 s) the reference then faithfully follows, an O(1e-4) error in finite differences
    return torch.arange(num, dtype=torch.float64) * dt


def _eq40(t: torch.Tensor) -> torch.Tensor:
    """Eq. (40) as printed, componentwise. t: (T,) -> (T, 3)."""
    c = math.cos(-math.pi / 4)
    s = math.sin(-math.pi / 4)
    x = 0.408 + c * (0.2 * torch.cos(t))
    y = 0.408 + 0.2 * torch.sin(t)
    z = 0.66 - s * (0.2 * torch.cos(t))
    return torch.stack([x, y, z], dim=-1)


@pytest.fixture(scope="module")
def reference(paper_arm) -> JointReference:
    return joint_reference_from_cartesian(paper_arm, SlantedCircle(), _grid(), torch.tensor(PAPER_Q0))


# --- the Cartesian path ---------------------------------------------------------------------------


def test_slanted_circle_is_eq40():
    t = torch.tensor([0.0, 0.7, 2.1, math.pi, 5.0, 6.999], dtype=torch.float64)
    x = SlantedCircle().position(t)
    assert x.shape == (6, 3) and x.dtype == torch.float64
    torch.testing.assert_close(x, _eq40(t), rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "circle",
    [SlantedCircle(), SlantedCircle(center=(0.1, -0.2, 0.5), radius=0.35, tilt=0.3, angular_rate=2.5)],
    ids=["eq40", "general"],
)
def test_slanted_circle_derivatives_match_finite_differences(circle):
    t = torch.linspace(0.0, 7.0, 29, dtype=torch.float64)  # (29,)
    h = 1e-5
    v = circle.velocity(t)
    a = circle.acceleration(t)
    assert v.shape == a.shape == (29, 3)
    fd_v = (circle.position(t + h) - circle.position(t - h)) / (2 * h)
    fd_a = (circle.velocity(t + h) - circle.velocity(t - h)) / (2 * h)
    # O(h² r ω³) truncation ≈ 1e-10, round-off ≈ 1e-16 / h ≈ 1e-11
    torch.testing.assert_close(v, fd_v, rtol=0, atol=1e-9)
    torch.testing.assert_close(a, fd_a, rtol=0, atol=1e-9)
    # a circle: constant speed r ω, centripetal acceleration r ω² pointing at the centre
    torch.testing.assert_close(v.norm(dim=-1), torch.full((29,), circle.radius * circle.angular_rate, dtype=v.dtype))
    centre = torch.tensor(circle.center, dtype=torch.float64)
    torch.testing.assert_close(a, -(circle.angular_rate**2) * (circle.position(t) - centre))


def test_slanted_circle_rejects_nonpositive_radius():
    with pytest.raises(ValueError, match="radius must be positive"):
        SlantedCircle(radius=0.0)


# --- the joint reference --------------------------------------------------------------------------


def test_reference_shapes(reference):
    assert reference.num_samples == NUM
    assert reference.time.shape == (NUM,)
    assert reference.q.shape == reference.qd.shape == reference.qdd.shape == (NUM, 3)
    assert reference.position.shape == (NUM, 3)
    assert reference.q.dtype == torch.float64
    torch.testing.assert_close(reference.time, _grid(), rtol=0, atol=0)
    torch.testing.assert_close(reference.position, _eq40(_grid()), rtol=0, atol=1e-15)


def test_reference_fk_round_trip(paper_arm, reference):
    # Newton stops at a 1e-12 m residual; measured max error 5e-16 m. (solve_path itself only
    # refuses residuals above 1e-9 m, so this bound is the tighter one.)
    error = (paper_arm.end_effector_position(reference.q) - _eq40(reference.time)).norm(dim=-1)
    assert error.max().item() < 1e-11, error.max().item()


def test_reference_velocity_maps_to_path_velocity(paper_arm, reference):
    jac = paper_arm.jacobian(reference.q)[:, :3]  # (T, 3, 3)
    xd = (jac @ reference.qd[..., None])[..., 0]
    torch.testing.assert_close(xd, SlantedCircle().velocity(reference.time), rtol=0, atol=1e-12)


def _central(x: torch.Tensor, step: float) -> torch.Tensor:
    """Central differences of samples x: (T, n) spaced ``step`` apart -> (T - 2, n) at rows 1..T-2."""
    return (x[2:] - x[:-2]) / (2 * step)


def test_reference_derivatives_match_finite_differences(reference):
    q, qd, qdd = reference.q, reference.qd, reference.qdd
    assert qd.abs().max() > 0.1 and qdd.abs().max() > 0.1  # the reference does move
    err_qd = (_central(q, DT) - qd[1:-1]).abs().max().item()
    err_qdd = (_central(qd, DT) - qdd[1:-1]).abs().max().item()
    assert err_qd < FD_BOUND, f"max |Δq/2dt − q̇_d| = {err_qd:.3g}"
    assert err_qdd < FD_BOUND, f"max |Δq̇/2dt − q̈_d| = {err_qdd:.3g}"
    # and it is truncation error: on every other sample (step 2 dt) it is four times as large
    err_qd_2 = (_central(q[::2], 2 * DT) - qd[::2][1:-1]).abs().max().item()
    err_qdd_2 = (_central(qd[::2], 2 * DT) - qdd[::2][1:-1]).abs().max().item()
    # (measured ratios: 3.99998 and 3.99998)
    assert 3.9 < err_qd_2 / err_qd < 4.1, (err_qd, err_qd_2)
    assert 3.9 < err_qdd_2 / err_qdd < 4.1, (err_qdd, err_qdd_2)


def test_reference_keeps_the_elbow_branch(reference):
    assert PAPER_Q0[2] < 0
    assert (reference.q[:, 2] < 0).all(), reference.q[:, 2].max()
    # no jumps between samples: the solution is continuous along the path
    assert (reference.q[1:] - reference.q[:-1]).abs().max() < 10 * DT * reference.qd.abs().max()


def test_reference_starts_at_paper_q0(reference):
    # FK(q0) is 0.6 mm from x_d(0) (q0 has 4 decimals); the IK start moves the joints by at most
    # 0.95 mrad (measured), so q_d(0) is the paper's q0 to its printed precision
    gap = (reference.q[0] - torch.tensor(PAPER_Q0, dtype=torch.float64)).abs().max().item()
    assert gap < 1e-3, gap


def test_start_far_from_the_path_is_rejected(paper_arm):
    q_far = torch.tensor(PAPER_Q0, dtype=torch.float64) + torch.tensor([0.3, 0.0, 0.0], dtype=torch.float64)
    with pytest.raises(ValueError, match="start configuration is .* from the path's start"):
        joint_reference_from_cartesian(paper_arm, SlantedCircle(), _grid(100), q_far)


def test_a_redundant_arm_takes_the_damped_method_only():
    """The exact inverse (a square Jacobian) needs 3 joints; a 7-joint arm goes to damped least
    squares, which checks the start like the exact one (tests/test_panda.py resolves a circle)."""
    seven = RigidBodyRobot.from_urdf(SEVEN_DOF_URDF)
    with pytest.raises(ValueError, match="needs exactly 3 joints, this arm has 7"):
        joint_reference_from_cartesian(seven, SlantedCircle(), _grid(100), torch.zeros(7), method="exact")
    with pytest.raises(ValueError, match="start configuration is .* from the path's start"):
        joint_reference_from_cartesian(seven, SlantedCircle(), _grid(100), torch.zeros(7))


def test_path_leaving_the_workspace_is_rejected(paper_arm):
    """A 2 m circle that starts exactly at FK(q0), so the start check passes, then leaves the arm's
    reach (0.86 m from the shoulder) within the first second."""
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    x0 = paper_arm.end_effector_position(q0[None])[0]
    tilt = -math.pi / 4
    u = torch.tensor([math.cos(tilt), 0.0, -math.sin(tilt)], dtype=torch.float64)
    big = SlantedCircle(center=tuple((x0 - 2.0 * u).tolist()), radius=2.0, tilt=tilt)
    torch.testing.assert_close(big.position(torch.zeros(1, dtype=torch.float64))[0], x0)
    with pytest.raises(ValueError, match="leaves the arm's workspace"):
        joint_reference_from_cartesian(paper_arm, big, _grid(100, 1e-2), q0)


class _Line:
    """x(t) = start + t·velocity, a straight Cartesian path. t: (T,) -> (T, 3)."""

    def __init__(self, start: torch.Tensor, velocity: torch.Tensor):
        self.start, self.v = start, velocity

    def position(self, t):
        return self.start + t[:, None] * self.v

    def velocity(self, t):
        return self.v.expand(t.shape[0], 3).clone()

    def acceleration(self, t):
        return torch.zeros(t.shape[0], 3, dtype=t.dtype)


@pytest.mark.parametrize("crossing", [0.5, 0.5005], ids=["through_the_axis", "0.7_mm_from_it"])
def test_a_path_through_a_singular_configuration_is_refused(paper_arm, crossing):
    """A horizontal line from the paper's start straight through the base joint's axis (reached at
    t = ``crossing``; the line stays reachable, the arm reaching back over the axis past it): at
    the axis the base joint no longer moves the end effector. The base joint's Jacobian column is
    z × p, of length ρ (the distance from the axis) and normal to the arm's vertical plane, which
    holds the other two columns, so the smallest singular value there is ρ. The inverse kinematics
    refuses it at its first iterate below the tolerance, before any step is solved with a matrix
    singular to round-off (which one machine's LU finds singular and another's does not): the same
    sample on every machine, and the value reported is that iterate's, below the tolerance."""
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    x0 = paper_arm.end_effector_position(q0[None])[0]
    line = _Line(x0, -torch.tensor([x0[0], x0[1], 0.0], dtype=torch.float64) / crossing)
    time = _grid(1000)
    with pytest.raises(ValueError, match=r"singular configuration of the arm: .* at t = 0\.500 s") as caught:
        joint_reference_from_cartesian(paper_arm, line, time, q0)
    reported = float(str(caught.value).split("value is ")[1].split(" ")[0])
    assert 0 <= reported < 1e-3
    if crossing != 0.5:  # off the axis the path can be resolved, and shows why it is refused
        ref = joint_reference_from_cartesian(paper_arm, line, time, q0, singular_tolerance=0.0)
        torch.testing.assert_close(paper_arm.end_effector_position(ref.q), line.position(time), atol=1e-9, rtol=0)
        assert ref.qd.abs().max() > 5.0  # rad/s, for a path at 1.4 m/s: the arm swings over the axis
        rho = line.position(time[500:501])[0, :2].norm().item()  # the sample nearest the axis
        smallest = smallest_singular_value(paper_arm.jacobian(ref.q[500:501])[:, :3])
        assert float(smallest) == pytest.approx(rho, rel=2e-3)  # σ_min there is ρ, 0.7 mm
    circle = joint_reference_from_cartesian(paper_arm, SlantedCircle(), _grid(100, 0.07), q0, singular_tolerance=0.15)
    assert circle.q.shape == (100, 3)  # the paper's circle stays well conditioned (above 0.18 m/rad)


def test_single_sample_reference(paper_arm):
    """A run of one control sample (duration = dt) still has its reference: FK(q_d) on the path."""
    ref = joint_reference_from_cartesian(paper_arm, SlantedCircle(), _grid(1), torch.tensor(PAPER_Q0))
    assert ref.q.shape == (1, 3)
    expected = SlantedCircle().position(_grid(1))
    torch.testing.assert_close(paper_arm.end_effector_position(ref.q), expected, atol=1e-12, rtol=0)


def _central_difference(f, t, h=1e-5):
    return (f(t + h) - f(t - h)) / (2 * h)


def test_figure_eight_derivatives_and_start():
    from neurosmc.trajectories import FigureEight

    path = FigureEight(amplitude=0.12, angular_rate=1.7)
    t = torch.linspace(0.0, 6.0, 31, dtype=torch.float64)
    torch.testing.assert_close(path.velocity(t), _central_difference(path.position, t), rtol=0, atol=1e-8)
    torch.testing.assert_close(path.acceleration(t), _central_difference(path.velocity, t), rtol=0, atol=1e-8)
    torch.testing.assert_close(path.position(t[:1])[0], torch.tensor(path.center, dtype=torch.float64))
    # it crosses itself: back at the centre after half a period, moving the other way along u
    half = torch.tensor([math.pi / 1.7], dtype=torch.float64)
    torch.testing.assert_close(path.position(half)[0], torch.tensor(path.center, dtype=torch.float64))
    with pytest.raises(ValueError, match="amplitude"):
        FigureEight(amplitude=0.0)


def test_figure_eight_maps_to_joints_from_the_paper_start(paper_arm):
    from neurosmc.trajectories import FigureEight

    time = torch.arange(2000, dtype=torch.float64) * 1e-3
    ref = joint_reference_from_cartesian(paper_arm, FigureEight(), time, torch.tensor(PAPER_Q0))
    assert (paper_arm.end_effector_position(ref.q) - ref.position).norm(dim=-1).max() < 1e-9
    assert (ref.q[:, 2] < 0).all()


def test_joint_sinusoid_reference(paper_arm):
    from neurosmc.experiment import build_reference
    from neurosmc.simulation import SimulationSettings
    from neurosmc.trajectories import JointSinusoid

    settings = SimulationSettings(duration=2.0)
    path = JointSinusoid(amplitude=[0.3, 0.2, 0.1], angular_rate=[1.0, 2.0, 0.5])
    q0 = torch.tensor(PAPER_Q0, dtype=torch.float64)
    ref = build_reference(paper_arm, path, settings, q0)
    dt = settings.dt
    torch.testing.assert_close(ref.q[0], q0)
    torch.testing.assert_close((ref.q[2:] - ref.q[:-2]) / (2 * dt), ref.qd[1:-1], rtol=0, atol=1e-6)
    torch.testing.assert_close((ref.qd[2:] - ref.qd[:-2]) / (2 * dt), ref.qdd[1:-1], rtol=0, atol=1e-6)
    torch.testing.assert_close(ref.position, paper_arm.end_effector_position(ref.q))
    expected = PAPER_Q0[1] + 0.2 * math.sin(2.0 * 1.5)
    assert ref.q[1500, 1].item() == pytest.approx(expected, abs=1e-12)
