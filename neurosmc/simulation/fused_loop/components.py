"""Stage 2: every component's code captured for one seed (:mod:`neurosmc.codegen.capture`).

The captured functions are the eager loop's own: steps 1–4 of a sample
(:func:`~neurosmc.simulation.control_sample.control_sample`), the learning rule's norms, the
sensor's measurement, the plant's net torque (τ minus friction), step 7
(:func:`~neurosmc.simulation.control_sample.advance`), each accumulating observer's
``accumulate`` and each tap's ``derive``."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import torch
from torch import nn

from neurosmc.codegen.capture import Captured, HolderRebound, Refusal, capture, one_seed
from neurosmc.codegen.lowering import unknown_operations
from neurosmc.simulation import component_state, stability
from neurosmc.simulation import observers as obs
from neurosmc.simulation.control_sample import advance, control_sample, prefixed
from neurosmc.simulation.fused_loop.checks import NotFusable
from neurosmc.simulation.fused_loop.spec import LoopSpec
from neurosmc.simulation.fused_loop.tables import KernelTables
from neurosmc.simulation.mutation import ComponentMutation, mutation_message, refuse_mutation


@dataclasses.dataclass
class Components:
    """captured: each captured function by the name the generated code uses (``control``,
    ``norms``, ``measured``, ``net_torque``, ``advance``, ``acc<i>``, ``tap<t>``); names: the
    component each is named by in errors; accumulator_dtypes: each accumulator's state, key ->
    dtype; derived: each tap's derived columns (name, size), by the tap's index."""

    captured: dict[str, Captured]
    names: dict[str, str]
    accumulator_dtypes: list[dict[str, torch.dtype]]
    derived: dict[int, list[tuple[str, int]]]

    def derives_stability(self, name: str) -> bool:
        """Whether a captured function reads a stability quantity (a used input of its graph)."""
        captured = self.captured[name]
        placeholders = [node for node in captured.graph.graph.nodes if node.op == "placeholder"]
        return any(key in stability.STABILITY_FIELDS and node.users
                   for key, node in zip(captured.inputs, placeholders, strict=True))


def capture_components(spec: LoopSpec, tables: KernelTables, params: dict, memory: dict, taps: list,
                       held: dict | None = None) -> Components:
    """Every component's code captured for one seed. ``params``/``memory``: the network's
    parameters and the rule's memory, (B, ...); ``taps``: the taps' plans (their derive); ``held``:
    the components' state (``<kind>.<name>``: (B, ...)). The accumulators' state blocks are
    added to ``tables`` here. Raises :class:`NotFusable` naming the component, and every operation
    of every component the kernel lacks at once; :class:`~neurosmc.simulation.mutation.ComponentMutation`
    for a component that changes its own attributes when called."""
    n, dtype = spec.n, spec.dtype
    row = torch.zeros(1, n, dtype=dtype)
    active = torch.ones(1, dtype=torch.bool)
    state = {f"param.{k}": one_seed(v) for k, v in params.items()}
    state.update({f"memory.{k}": one_seed(v) for k, v in memory.items()})
    held = {k: one_seed(v) for k, v in (held or {}).items()}
    controller, network, learning, plant = spec.controller, spec.network, spec.learning, spec.plant
    parts = [getattr(c, "architecture", type(c).__name__) for c in (controller, network, learning) if c is not None]
    names = {"control": " / ".join(parts), "advance": "the divergence check",
             "net_torque": type(plant.friction or plant).__name__}
    captured: dict[str, Captured] = {}

    def take(name, function, arguments, components):
        components = {k: c for k, c in components.items() if c is not None}
        modules = {k: c for k, c in components.items() if isinstance(c, nn.Module)}
        try:  # its eager call twice: a component that changes itself when called is refused
            captured[name] = capture(function, arguments, modules, names[name], components, spec.batch,
                                     eager=lambda run: refuse_mutation(run, components))
        except Refusal:  # the user's component is outside a protocol: refused, not run eagerly
            raise
        except HolderRebound as exc:
            raise ComponentMutation(mutation_message(components[exc.key], f"rebinds its tensor attribute "
                                                                          f"{exc.where.lstrip('.')}")) from None
        except Exception as exc:  # a capture error or an error in the component's own code
            raise NotFusable(str(exc).splitlines()[0]) from exc

    def control(q, qd, q_d, qd_d, qdd_d, active, **tensors):  # steps 1-4, control_sample's own code
        out = control_sample(controller, network, learning, q, qd, q_d, qd_d, qdd_d,
                             prefixed(tensors, "param."), prefixed(tensors, "memory."), active,
                             {k: tensors[k] for k in held})
        c = out.control
        return {"e": out.e, "ed": out.ed, "tau": c.tau, "feedback": c.feedback, "switching": c.switching,
                "surface": c.surface, "q_n": out.q_n, **{f"param.{k}": v for k, v in out.params.items()},
                **{f"memory.{k}": v for k, v in out.memory.items()}, **out.state}

    reference = {"q_d": spec.reference.q[0].to(dtype), "qd_d": spec.reference.qd[0].to(dtype),
                 "qdd_d": spec.reference.qdd[0].to(dtype)}
    take("control", control, {"q": tables.state.example("q").to(dtype), "qd": tables.state.example("qd").to(dtype),
                              **reference, "active": active, **state, **held},
         {"network": network, "learning": learning, "controller": controller})
    if learning is not None:
        names["norms"] = type(learning).__name__

        def norms(**tensors):
            update, weight = learning.norms(prefixed(tensors, "param."), prefixed(tensors, "memory."))
            return {"update_norm": update, "weight_norm": weight}

        take("norms", norms, state, {"learning": learning})
    if plant.sensor is not None:  # what the controller measures: the sensor's own measurement model
        names["measured"] = type(plant.sensor).__name__

        def measured(q, qd, noise, **tensors):  # the plant's own measurement, with the sensor's state
            q_seen, qd_seen, new = plant.sense(q, qd, noise, tensors)
            return {"q": q_seen, "qd": qd_seen, **new}

        sensed = {k: v for k, v in held.items() if component_state.kind_of(k) == "sensor"}
        take("measured", measured, {"q": row, "qd": row, "noise": torch.zeros(1, 2 * n, dtype=dtype), **sensed},
             {"sensor": plant.sensor})
    if plant.actuator is not None:  # the actuator's delay, rate limit and saturation: the plant's own code
        names["actuated"] = type(plant.actuator).__name__

        def actuated(tau, **tensors):
            applied, saturated, new = plant.actuated(tau, tensors)
            return {"drive": applied, "saturated": saturated, **new}

        driven = {k: v for k, v in held.items() if component_state.kind_of(k) == "actuator"}
        take("actuated", actuated, {"tau": row, **driven}, {"actuator": plant.actuator})
    if plant.disturbance is not None:  # the external torque of the sample: the plant's own code
        names["external"] = type(plant.disturbance).__name__

        def external(index, white, **tensors):
            torque, new = plant.external_torque(index, row.expand(1, n), tensors, white)
            return {"external": torque, **new}

        disturbed = {k: v for k, v in held.items() if component_state.kind_of(k) == "disturbance"}
        take("external", external, {"index": torch.tensor(0.0, dtype=dtype), "white": row, **disturbed},
             {"disturbance": plant.disturbance})
    continuous = component_state.continuous(held)  # a friction model's and a motor lag's state, integrated
    take("net_torque", net_torque_of(plant), {"q": row, "qd": row, "tau": row, **continuous},
         {"friction": plant.friction, "motor": plant.motor})
    limit = spec.settings.divergence_velocity

    def step(q, qd, q_next, qd_next, active, diverged_at, k, **tensors):  # step 7, advance's own code
        old, new = prefixed(tensors, "old."), prefixed(tensors, "new.")
        q, qd, active, diverged_at, kept, kept_state = advance(
            q, qd, q_next, qd_next, active, diverged_at, k, limit, {k: v for k, v in old.items() if k not in held},
            {k: v for k, v in new.items() if k not in held}, {k: old[k] for k in held}, {k: new[k] for k in held})
        return {"q": q, "qd": qd, "active": active, "diverged_at": diverged_at, **kept, **kept_state}

    take("advance", step, {"q": row, "qd": row, "q_next": row, "qd_next": row, "active": active,
                           "diverged_at": torch.full((1,), -1, dtype=torch.long), "k": torch.tensor(0),
                           **{f"old.{k}": v for k, v in {**state, **held}.items()},
                           **{f"new.{k}": v for k, v in {**state, **held}.items()}},
         {})
    fields = record_examples(spec, reference)
    accumulator_dtypes = []
    for i, observer in enumerate(spec.accumulators):
        initial = observer.initial_state(spec.batch, n, dtype=torch.float64, device="cpu")
        names[f"acc{i}"] = type(observer).__name__

        def accumulate(observer=observer, index=None, time=None, **values):
            sample = obs.sample_from(index, time, values)
            return {f"acc.{k}": v for k, v in observer.accumulate(prefixed(values, "acc."), sample).items()}

        example = {f"acc.{k}": one_seed(v) for k, v in initial.items()}
        take(f"acc{i}", accumulate, {**example, **fields, "index": torch.tensor(0), "time": torch.tensor(0.0)},
             {"observer": observer})
        for key, value in initial.items():  # each accumulator's state: a block of rows per key
            tables.add_state(f"acc{i}.{key}", value)
        accumulator_dtypes.append({k: v.dtype for k, v in initial.items()})
    derived = {}
    for t, plan in enumerate(taps):  # the taps' derived quantities, at their cadence
        if plan.tap.derive is not None:
            names[f"tap{t}"] = f"{type(plan.observer).__name__}'s derive"
            derived[t] = _capture_derive(take, f"tap{t}", names[f"tap{t}"], plan, fields)
    unknown = [f"{names[name]} uses {', '.join(ops)}" for name, c in captured.items()
               if (ops := unknown_operations(c.graph))]
    if unknown:  # every operation of every component the kernel lacks, in one line
        raise NotFusable("; ".join(unknown) + ", which the fused kernel does not support")
    return Components(captured, names, accumulator_dtypes, derived)


def net_torque_of(plant) -> Callable[..., dict[str, torch.Tensor]]:
    """The function captured as ``net_torque``: (q, q̇, τ[, y]) -> τ − f(q, q̇[, y]) and ẏ under
    ``rate.<name>``, the plant's own code."""

    def net_torque(q, qd, tau, **tensors):
        torque, rates = plant.net_torque_and_rates(q, qd, tau, tensors)
        return {"tau": torque, **{f"rate.{k}": v for k, v in rates.items()}}

    return net_torque


def record_examples(spec: LoopSpec, reference: dict) -> dict[str, torch.Tensor]:
    """One seed's example of each record field of the run (what observers read)."""
    fields = {name: torch.zeros(1, dtype=torch.bool) if field.boolean else torch.zeros(
                  1, *([] if field.size == 0 else [field.per_seed(spec.n)]), dtype=spec.dtype)
              for name, field in spec.fields().items()}
    fields.update(q_d=reference["q_d"], qd_d=reference["qd_d"], qdd_d=reference["qdd_d"])
    fields.update({f"{obs.STATE_FIELD}.{name}": torch.zeros(1, *shape, dtype=spec.dtype)
                   for name, shape in spec.state_shapes})  # the components' state at the sample
    if spec.cartesian:
        fields["position_d"] = torch.zeros(3, dtype=spec.dtype)
    return fields


def _capture_derive(take, name: str, component: str, plan, fields: dict) -> list[tuple[str, int]]:
    """Capture a tap's derive; returns its columns (name, size per seed)."""
    derive = plan.tap.derive

    def derived(index=None, time=None, **values):
        out = obs.derive_columns(derive, obs.sample_from(index, time, values))
        return {f"derived.{k}": v for k, v in out.items()}

    example = {**fields, "index": torch.tensor(0), "time": torch.tensor(0.0)}
    try:
        sizes = derived(**example)
    except Exception as exc:
        raise NotFusable(f"{component}: {str(exc).splitlines()[0]}") from exc
    take(name, derived, example, {"observer": plan.observer})
    return [(k.removeprefix("derived."), v.shape[1]) for k, v in sizes.items()]
