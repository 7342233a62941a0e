"""The paper's online learning rule (eqs. 22–26), applied every control sample.

Δw(t) = η' (∂q_n/∂w)ᵀ Kc v       (eq. 25; v = Kc s + Ks sgn(s), eq. 22; η' = η λ)
w(t+1) = w(t) + Δw(t) + α Δw(t−1) (eq. 26; the momentum term reuses the previous raw step)

Which torque drives it (``torque``), where an actuator limits the torque: ``commanded`` (the
paper's, and the default) learns from v as the controller computed it; ``applied`` from the part of
v the torque limit lets through, v + (sat(τ) − τ) with sat the actuator's saturation of the torque
τ commanded at this sample, the saturation deficit removed from the training signal as adaptive
laws under input constraints do (Karason & Annaswamy, IEEE TAC 1994): a network is not trained to
ask for torque the drive cannot give. The delay, rate limit and motor lag act on later samples and
are not in it.

The vector–Jacobian product (∂q_n/∂w)ᵀ Kc v is taken by torch autograd through whatever network
produced q_n, so every architecture learns by the same rule; each seed's q_n depends only on its
own weights, so one VJP over the batch gives every seed its own gradient. No ``torch.optim``.

The rule is written as pure functions of explicit state (the learning-rule protocol, which the
closed loop runs eagerly and the fused kernel is generated from):

- ``signal(control) -> (B, K)``: what the VJP is driven by (the controller's training signal, Kc v);
- ``initial_memory(params) -> memory``: the rule's state at the start of a run;
- ``update(params, grads, memory, active) -> (params, memory)``: one step, ordinary torch code;
- ``norms(params, memory) -> (update_norm, weight_norm)``: (B,) each, for observers;
- optionally ``per_seed_scaled(scale: (B,)) -> rule``: the rule with its rate scaled per seed (the
  SMC-against-neuro-SMC comparison runs both halves in one batch, the SMC half at rate 0).

``params``, ``grads`` and ``memory`` are dicts of (B, ...) tensors keyed by parameter name. Tensors
the rule holds are run-time data of the fused kernel: a per-seed learning rate (a (B,) buffer) and
the shared rate and momentum (0-d tensors), so a sweep over them reuses one kernel.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from neurosmc import paper
from neurosmc.control import ControlOutput
from neurosmc.learning.rule import LearningRule, Tensors, masked_step, per_seed


class MomentumFeedbackLearning(LearningRule):
    """Eqs. (25)–(26) for a network whose parameters all have a leading seed dimension B.

    Args:
        learning_rate: η' (default 0.002 = η λ with the paper's η = 0.0002 and λ = 10;
            0.0002 is the literal reading of the paper's "learning rate of 0.0002"). A (B,) tensor
            gives every seed its own rate (configurations batched in one run; 0 keeps a seed's
            network at its initial weights).
        momentum: α (default 0.9), in [0, 1); a (B,) tensor: one per seed.
        torque: ``commanded`` (v as computed, the paper's) or ``applied`` (v less what the
            actuator's torque limit cuts off; the loop gives the rule the limit,
            :meth:`seeing_limit`).
        rate_per: what ``learning_rate`` is a rate per: ``sample`` (the paper's η, a step per
            control sample whatever the sample time: halving dt doubles the updates a second) or
            ``second`` (η' per second: each sample's step is ``learning_rate`` · dt, so the
            learning a second does not change with dt; 2.0 per second is the default's 0.002 per
            sample at 1 ms). α stays a factor per sample either way.
        dt: the control period (s) a rate per second is taken over (the config passes ``sim.dt``).
    """

    TORQUES = ("commanded", "applied")
    RATES = ("sample", "second")

    def __init__(self, learning_rate: float | torch.Tensor = paper.LEARNING_RATE, momentum: float | torch.Tensor = 0.9,
                 torque: str = "commanded", rate_per: str = "sample", dt: float = 1e-3):
        super().__init__()
        if torque not in self.TORQUES:
            raise ValueError(f"learning.torque must be one of {', '.join(self.TORQUES)}, got {torque!r}")
        if rate_per not in self.RATES:
            raise ValueError(f"learning.rate_per must be one of {', '.join(self.RATES)}, got {rate_per!r}")
        if isinstance(dt, bool) or not isinstance(dt, int | float) or not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"learning.dt must be a positive number of seconds, got {dt!r}")
        self.torque = torque
        self.rate_per, self.dt = rate_per, float(dt)
        self.effort: torch.Tensor | None = None  # the actuator's limit (1, n) or (B, n), given by the loop
        rate = torch.as_tensor(learning_rate, dtype=torch.float64).detach().clone()
        if rate.dim() > 1 or not bool(torch.isfinite(rate).all()) or bool((rate < 0).any()):
            raise ValueError(f"learning_rate must be finite and non-negative (a number or one per seed), "
                             f"got {learning_rate}")
        if rate_per == "second":
            rate = rate * self.dt  # the step per sample: η' dt
        alpha = torch.as_tensor(momentum, dtype=torch.float64).detach().clone()
        if alpha.dim() > 1 or not bool(((alpha >= 0) & (alpha < 1)).all()):
            raise ValueError(f"momentum must be in [0, 1) (a number or one per seed), got {momentum}")
        for name, value in (("learning_rate", rate), ("momentum", alpha)):
            if value.dim() == 1:
                self.register_buffer(name, value)  # per seed: (B,)
            else:
                setattr(self, name, value)  # shared: 0-d

    # --- the protocol: pure functions ------------------------------------------------------------

    def signal(self, control: ControlOutput) -> torch.Tensor:
        """(B, K) Kc v of eq. (25), as the controller gives it; with the actuator's limit
        (``torque=applied``) Kc (v + sat(τ) − τ)."""
        if control.training_signal is None:
            raise ValueError("the controller gives no training signal for the network")
        if self.effort is None:
            return control.training_signal
        if control.training_gain is None:
            raise ValueError("learning.torque=applied weighs the torque the limit cuts off by the controller's "
                             "training_gain, and the controller gives none")
        limit = self.effort.to(control.tau)
        cut = torch.minimum(torch.maximum(control.tau, -limit), limit) - control.tau  # sat(τ) − τ
        return control.training_signal + control.training_gain * cut

    def seeing_limit(self, effort: torch.Tensor) -> MomentumFeedbackLearning:
        """This rule (``torque=applied``) learning from the torque the limit ``effort`` lets through:
        (1, n) shared by the seeds, or (B, n) per seed, N·m."""
        if self.torque != "applied":
            raise ValueError("only learning.torque=applied learns from the actuator's limit")
        rule = MomentumFeedbackLearning(self.learning_rate, self.momentum, self.torque, dt=self.dt)
        rule.rate_per = self.rate_per
        limit = effort.detach().to(torch.float64).clone()
        if limit.shape[0] > 1:
            del rule.effort
            rule.register_buffer("effort", limit)  # per seed: (B, n)
        else:
            rule.effort = limit  # shared: (1, n)
        return rule

    def initial_memory(self, params: Tensors) -> Tensors:
        """Δw(t−1) = 0 for every parameter."""
        return {name: torch.zeros_like(p) for name, p in params.items()}

    def update(self, params: Tensors, grads: Tensors, memory: Tensors,
               active: torch.Tensor | None = None) -> tuple[Tensors, Tensors]:
        """One step of eqs. (25)–(26). ``grads`` = (∂q_n/∂w)ᵀ Kc v per parameter; ``active``: (B,)
        bool, seeds marked False keep their weights and forget their step (diverged seeds)."""
        new_params, new_memory = {}, {}
        for name, p in params.items():
            g = grads[name]
            delta = per_seed(self.learning_rate, g) * g  # Δw(t), eq. (25)
            increment = delta + per_seed(self.momentum, g).to(g) * memory[name]  # eq. (26)
            new_params[name] = p + masked_step(increment, active)
            new_memory[name] = masked_step(delta, active)
        return new_params, new_memory

    def per_seed_scaled(self, scale: torch.Tensor) -> MomentumFeedbackLearning:
        """The same rule with η' times ``scale`` (B,) per seed (0: that seed does not learn)."""
        rule = MomentumFeedbackLearning(self.learning_rate * scale.to(torch.float64), self.momentum, self.torque,
                                        dt=self.dt)
        rule.rate_per = self.rate_per  # (the rate as held: per sample already)
        return rule if self.effort is None else rule.seeing_limit(self.effort)

    # --- in place on a network, for use outside the closed loop ------------------------------------

    def reset(self, network: nn.Module) -> None:
        """Forget Δw(t−1) (zeros, as at the start of a run)."""
        self._memory = self.initial_memory(dict(network.named_parameters()))

    def step(self, network: nn.Module, q_n: torch.Tensor, error_signal: torch.Tensor,
             active: torch.Tensor | None = None) -> None:
        """Update ``network`` in place from one output.

        Args:
            network: the network that produced ``q_n`` (its graph must still be alive).
            q_n: (B, K) network output of this sample, with autograd graph.
            error_signal: (B, K) Kc v of this sample (no graph).
            active: (B,) bool; seeds marked False keep their weights (diverged seeds).
        """
        names, params = zip(*network.named_parameters(), strict=True)
        if self._memory is None:
            self.reset(network)
        grads = torch.autograd.grad(q_n, params, grad_outputs=error_signal.detach())
        with torch.no_grad():
            current = {n: p.detach() for n, p in zip(names, params, strict=True)}
            updated, self._memory = self.update(current, dict(zip(names, grads, strict=True)), self._memory, active)
            for name, p in zip(names, params, strict=True):
                p.copy_(updated[name])
        self.last_update_norm, self.last_weight_norm = self.norms(updated, self._memory)

    def extra_repr(self) -> str:
        def shown(value):
            return float(value) if value.dim() == 0 else f"per seed ({value.shape[0]})"

        torque = "" if self.torque == "commanded" else f", torque={self.torque!r}"
        per = "" if self.rate_per == "sample" else f" (per sample: {self.dt:g} s times the rate per second)"
        return f"learning_rate={shown(self.learning_rate)}{per}, momentum={shown(self.momentum)}{torque}"
