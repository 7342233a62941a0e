"""The simulated plant: rigid-body dynamics plus joint friction, and a change of the arm during a
run (a payload picked up)."""

from __future__ import annotations

import dataclasses
import math

import torch

from neurosmc.robot import JointFriction, RigidBodyRobot, dynamics
from neurosmc.simulation.disturbances import ExternalLoad


@dataclasses.dataclass(frozen=True)
class PlantChange:
    """From ``time`` (seconds; the first control sample at or after it) on, the arm is ``robot``
    (the same chain with other inertial parameters, e.g. a payload step per seed)."""

    time: float
    robot: RigidBodyRobot

    def __post_init__(self):
        if not (math.isfinite(self.time) and self.time >= 0):
            raise ValueError(f"a plant change's time must be a non-negative number of seconds, got {self.time}")


class Plant:
    """q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q) − f(q, q̇)), eq. (1) with the friction of eq. (41).

    Args:
        robot: the arm (possibly with per-seed inertial parameters).
        friction: joint friction, or None for none.
        change: the arm from a given time on (:class:`PlantChange`), or None.
        sensor: noise on what the controller measures
            (:class:`~neurosmc.simulation.sensor_noise.SensorNoise`), or None for exact measurements.
        actuator: the drives between the commanded and the applied torque
            (:class:`~neurosmc.simulation.actuators.Actuator`: delay, rate limit, saturation, motor
            lag), or None for the ideal actuator (the commanded torque acts at once).
        disturbance: external joint torques
            (:class:`~neurosmc.simulation.disturbances.Disturbance`: a step, an impulse, a
            sinusoid, band-limited noise), or None for none.
        start: (offset, velocity), (B, n) each: every seed starts at q0 + offset with q̇0 +
            velocity (a start off the path: an initial error), or None.
    """

    def __init__(self, robot: RigidBodyRobot, friction: JointFriction | None = None,
                 change: PlantChange | None = None, sensor=None, actuator=None, disturbance=None, start=None):
        if change is not None and change.robot.n_joints != robot.n_joints:
            raise ValueError("a plant change keeps the arm's joints")
        if sensor is not None and sensor.n != robot.n_joints:
            raise ValueError(f"sensor noise for {sensor.n} joints on a {robot.n_joints}-joint arm")
        if actuator is not None and actuator.n != robot.n_joints:
            raise ValueError(f"an actuator of {actuator.n} joints on a {robot.n_joints}-joint arm")
        self.robot = robot
        self.friction = friction
        self.change = change
        self.sensor = sensor
        self.actuator = None if actuator is None or actuator.ideal else actuator
        if disturbance is not None and disturbance.n != robot.n_joints:
            raise ValueError(f"a disturbance of {disturbance.n} joints on a {robot.n_joints}-joint arm")
        self.disturbance = None if disturbance is None or disturbance.off else disturbance
        self.load = None if self.disturbance is None else ExternalLoad()  # τ_ext as the plant integrates it
        self.start = start

    def external_torque(self, index: torch.Tensor, like: torch.Tensor, state: dict | None = None,
                        white: torch.Tensor | None = None):
        """τ_ext at control sample ``index`` (a scalar tensor), (B, n) like ``like``, given the
        sample's white numbers for its noise (B, n; :meth:`noise_block`'s channels), and the
        disturbance's new state (``disturbance.<name>``); (None, {}) without a disturbance. The
        fused kernel captures this."""
        if self.disturbance is None:
            return None, {}
        from neurosmc.simulation import component_state

        torque, new = self.disturbance.step(index, white, component_state.of_kind(state or {}, "disturbance"))
        return torque.to(like).expand_as(like), {f"disturbance.{k}": v for k, v in new.items()}

    def noise_sources(self) -> list[tuple[str, object]]:
        """The plant's seeded noise streams in channel order: the sensor's (2n channels), then the
        disturbance's (n), those it has."""
        sources = [("sensor", self.sensor if self.noisy_sensor else None)]
        if self.disturbance is not None:
            sources.append(("disturbance", self.disturbance.white))
        return [(name, source) for name, source in sources if source is not None]

    @property
    def noisy_sensor(self) -> bool:
        """Whether the sensor adds Gaussian noise (an encoder may add none: its noise is zeros, not
        drawn)."""
        if self.sensor is None:
            return False
        return not (isinstance(self.sensor.q_std, float) and isinstance(self.sensor.qd_std, float)
                    and self.sensor.q_std == 0.0 and self.sensor.qd_std == 0.0)

    def noise_block(self, first: int, count: int, out: torch.Tensor | None = None) -> torch.Tensor:
        """Every noise stream's numbers for samples first .. first + count − 1, channels stacked in
        :meth:`noise_sources` order: (count, channels, B) float64; or written into ``out``, (G, count,
        channels, W) float64, the lanes grouped as the fused kernel reads them (seed b at [b // W, r,
        j, b % W], the lanes past the batch repeating the last seed)."""
        sources = [source for _, source in self.noise_sources()]
        grouped = out is not None
        if out is None:
            out = torch.empty(1, count, sum(source.channels for source in sources), sources[0].batch,
                              dtype=torch.float64)
        offset = 0
        for source in sources:
            source.fill(out, first, count, offset)
            offset += source.channels
        return out if grouped else out[0]

    @property
    def motor(self):
        """The actuator's motor lag (its state integrated with the arm), or None."""
        return None if self.actuator is None else self.actuator.motor

    def actuated(self, tau: torch.Tensor, state: dict | None = None):
        """The torque out of the actuator's per-sample stages (delay, rate limit, saturation) for the
        commanded ``tau`` (B, n), where its saturation cut it (B, n: 1.0, else 0.0), and the
        actuator's new state (``actuator.<name>``); (tau, None, {}) for the ideal actuator. The
        fused kernel captures this."""
        if self.actuator is None:
            return tau, None, {}
        from neurosmc.simulation import component_state

        out, saturated, new = self.actuator(tau, component_state.of_kind(state or {}, "actuator"))
        return out, saturated, {f"actuator.{k}": v for k, v in new.items()}

    def measured(self, q: torch.Tensor, qd: torch.Tensor, k: int, state: dict | None = None):
        """What the controller sees of the state at sample k: (q, q̇) through the sensor with its
        noise of sample k, and the sensor's new state (:meth:`sense`). (B, n), (B, n), dict."""
        if self.sensor is None:
            return q, qd, {}
        noise = self.sensor.sample(k).to(q) if self.noisy_sensor else q.new_zeros(q.shape[0], 2 * q.shape[1])
        return self.sense(q, qd, noise, state)

    def sense(self, q: torch.Tensor, qd: torch.Tensor, noise: torch.Tensor, state: dict | None = None):
        """The sensor's measurement model given a sample's noise (B, 2n): its ``corrupted(q, qd,
        noise)``, or for a sensor with per-seed state (:mod:`neurosmc.simulation.component_state`)
        ``corrupted(q, qd, noise, state=) -> (q, qd, new state)``; the state keyed ``sensor.<name>``.
        Returns (q, q̇, new state). The fused kernel captures this same function."""
        from neurosmc.simulation import component_state

        given = component_state.of_kind(state or {}, "sensor")
        if not given:
            q_seen, qd_seen = self.sensor.corrupted(q, qd, noise)
            return q_seen, qd_seen, {}
        out = component_state.called_with_state(self.sensor, lambda: self.sensor.corrupted(q, qd, noise, state=given),
                                                "corrupted(q, qd, noise, state=) -> (q, qd, state)")
        if not (isinstance(out, tuple) and len(out) == 3):
            raise component_state.StateError(f"{component_state.component_name(self.sensor)} declares a state but "
                                             f"its corrupted returned no (q, qd, state) ({component_state.PROTOCOL})")
        q_seen, qd_seen, new = out
        return q_seen, qd_seen, component_state.checked_step("sensor", self.sensor, given, new)

    def change_sample(self, dt: float) -> int | None:
        """The first control sample the changed arm applies at (None without a change)."""
        if self.change is None:
            return None
        return max(0, math.ceil(self.change.time / dt - 1e-9))

    def changed(self) -> Plant:
        """The plant after its change (itself without one)."""
        return self if self.change is None else Plant(self.change.robot, self.friction, actuator=self.actuator,
                                                      disturbance=self.disturbance)

    def net_torque(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """The torque that moves the arm: τ less the joint friction. q, qd, tau: (B, n) -> (B, n)."""
        return tau if self.friction is None else tau - self.friction(q, qd)

    def acceleration(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor) -> torch.Tensor:
        """q, qd, tau: (B, n) -> q̈: (B, n), with the arm before any change."""
        return dynamics.forward_dynamics(self.robot.model, q, qd, self.net_torque(q, qd, tau))

    def net_torque_and_rates(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor,
                             state: dict | None = None) -> tuple[torch.Tensor, dict]:
        """τ less the friction, and the rates of a friction model's continuous state (``friction.<name>``
        of the loop's ``state``, integrated with q and q̇: :mod:`neurosmc.simulation.component_state`)
        from its ``friction(q, qd, state=) -> (f, {name: d/dt})``; without such state,
        (:meth:`net_torque`, {}). The fused kernel captures this."""
        from neurosmc.simulation import component_state

        motor_rates = {}
        if self.motor is not None:  # the applied torque is the lag's state, its rate from the torque held
            tau, motor_rates = self.motor(tau, component_state.of_kind(state or {}, "motor"))
            motor_rates = {f"motor.{k}": v for k, v in motor_rates.items()}
        load = component_state.of_kind(state or {}, "load")
        if load:  # the sample's external torque, after the motors, held over the period (rate 0)
            tau = tau + load["torque"]
            motor_rates["load.torque"] = torch.zeros_like(load["torque"])
        given = component_state.of_kind(state or {}, "friction")
        if not given:
            return self.net_torque(q, qd, tau), motor_rates
        name = component_state.component_name(self.friction)
        out = component_state.called_with_state(self.friction, lambda: self.friction(q, qd, state=given),
                                                "friction(q, qd, state=) -> (f, rates)")
        if not (isinstance(out, tuple) and len(out) == 2):
            raise component_state.StateError(f"{name} declares a state but its call returned no (f, rates) pair "
                                             f"({component_state.PROTOCOL})")
        friction, rates = out
        return tau - friction, {**component_state.checked_step("friction", self.friction, given, rates), **motor_rates}

    def rates(self, q: torch.Tensor, qd: torch.Tensor, tau: torch.Tensor,
              state: dict | None = None) -> tuple[torch.Tensor, dict]:
        """(q̈, ẏ) of the plant with continuous state y (``friction.<name>``); (B, n) and (B, ...);
        without such state, (:meth:`acceleration`, {})."""
        net, rates = self.net_torque_and_rates(q, qd, tau, state)
        return dynamics.forward_dynamics(self.robot.model, q, qd, net), rates

    def end_effector_position(self, q: torch.Tensor) -> torch.Tensor:
        """(B, 3) from the dynamics' own forward kinematics (equal to pytorch-kinematics' to
        1e-15, tested; cheaper inside the loop)."""
        return self.robot.body_end_effector_position(q)
