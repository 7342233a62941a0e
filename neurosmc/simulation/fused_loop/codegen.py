"""Stage 3: the kernel's functions, from the captured components lowered onto SIMD lanes
(:mod:`neurosmc.codegen.lowering`; above the unroll limit the array form's loops) and the
library's own symbolic-friendly code run on symbolic values: the entry-by-entry dynamics of
:mod:`neurosmc.robot.unrolled`, integrated by the same ``rk4_step``, and the stability terms.

:class:`KernelCode` holds what generation reads (the spec, the captures, the tap plans) and what
it fills (the data tables, as the lowering first reads each tensor); :class:`_Sample` holds the
state of generating one sample (its values by name, the first stage's dynamics once computed).
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable

import numpy as np
import torch

from neurosmc.codegen import arrays
from neurosmc.codegen.lowering import Lowering, UnsupportedOperation, as_array, as_number
from neurosmc.codegen.symbolic import Function, Lanes
from neurosmc.robot import unrolled
from neurosmc.simulation import component_state, stability
from neurosmc.simulation import observers as obs
from neurosmc.simulation.fused_loop.checks import NotFusable
from neurosmc.simulation.fused_loop.components import Components
from neurosmc.simulation.fused_loop.spec import LoopSpec
from neurosmc.simulation.fused_loop.tables import KernelTables, array_of
from neurosmc.simulation.integrators import INTEGRATORS, INTEGRATORS_WITH_STATE, integrate, integrate_with_state

LEARNED = ("param.", "memory.")  # state blocks of the network's parameters and the rule's memory


def _lanes(array) -> Lanes:
    return Lanes(array.reshape(-1).tolist())


class _Values:
    """Values of the generated sample by name, made on first use: in the scope they are first
    used in (a recorded sample's branch), and forgotten when it closes."""

    def __init__(self, f: Function):
        self.f, self.makers, self.made = f, {}, {}

    def define(self, names: tuple[str, ...], maker: Callable[[], dict[str, np.ndarray]]) -> None:
        """``maker()`` gives every one of ``names`` at once (made when the first is asked for)."""
        for name in names:
            self.makers[name] = (names, maker)

    def set(self, name: str, value) -> None:
        self.makers[name] = None
        self.made[name] = as_array(value)

    def __contains__(self, name: str) -> bool:
        return name in self.makers

    def get(self, name: str) -> np.ndarray:
        if name not in self.made:
            names, maker = self.makers[name]
            made = maker()
            for key in names:
                self.made[key] = as_array(made[key])
        return self.made[name]

    @contextlib.contextmanager
    def scope(self):
        saved = dict(self.made)
        self.f.open_scope()
        try:
            yield
        finally:
            self.f.close_scope()
            self.made = saved


@dataclasses.dataclass
class _Sample:
    """The state of generating one sample: its function, its values, and M(q), C(q, q̇) s once
    the integration's first stage has given them (the stability monitors read them)."""

    f: Function
    values: _Values
    dynamics: tuple | None = None


class KernelCode:
    """Generates the kernel's helper functions (the plant's q̈, one per arm) and its sample body.

    Args:
        spec: what the kernel is for.
        components: the captured components.
        tables: the kernel's tables; the data the components read is added while generating.
        taps: the tap plans (what each records, at which cadence).
    """

    def __init__(self, spec: LoopSpec, components: Components, tables: KernelTables, taps: list):
        self.spec, self.components, self.tables, self.taps = spec, components, tables, taps
        self.body: Function | None = None  # the sample's function: the one that reads the large tables
        # the metrics' stability monitors, every sample: M(q) and C(q, q̇) s from the first stage's
        # kinematics and mass matrix (a helper that returns them with q̈ and the end effector)
        self.monitors_every_sample = spec.stability_gains is not None and any(
            components.derives_stability(f"acc{i}") for i in range(len(spec.accumulators)))

    @property
    def _driving(self) -> str:
        """The torque the plant integrates: the actuator's drive (out of its per-sample stages), else
        the controller's (an external torque is the plant's continuous state ``load.torque``)."""
        return "drive" if "actuated" in self.components.captured else "tau"

    # --- lowering ----------------------------------------------------------------------------

    def data(self, f: Function, tensor: torch.Tensor, per_seed: bool):
        return self.tables.data(f, tensor, per_seed, large_ok=f is self.body)

    def lower(self, f: Function, name: str, resolve: Callable[[str], object]) -> dict:
        """The statements of the captured component ``name`` in ``f``, its inputs from ``resolve``."""
        captured = self.components.captured[name]
        component = self.components.names[name]
        lowering = Lowering(component, constant=(lambda t: self.data(f, t, per_seed=False))
                            if self.spec.constants_as_data else None, unroll_limit=self.spec.unroll_limit)
        inputs = [(lambda key=key: self.data(f, captured.per_seed[key], per_seed=True) if key in captured.per_seed
                   else resolve(key)) for key in captured.inputs]
        try:
            outputs = lowering.run(captured.graph, inputs)
        except NotFusable:
            raise
        except Exception as exc:  # UnsupportedOperation names the operation; anything else is unexpected
            message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            if not isinstance(exc, UnsupportedOperation):
                message = f"{component} could not be lowered ({type(exc).__name__}: {message})"
            raise NotFusable(message) from exc
        return dict(zip(captured.outputs, outputs, strict=True))

    # --- the plant ----------------------------------------------------------------------------

    def helpers(self) -> dict[str, Function]:
        """The plant's q̈ (and with the metrics the end effector, with the monitors M and C s): one
        helper per arm, the changed arm's (a payload step) from its sample on."""
        plant = self.spec.plant
        arms = {"": plant.robot.model}
        if self.spec.switch is not None:
            arms["_changed"] = plant.change.robot.model
        helpers = {}
        for suffix, model in arms.items():
            helpers[f"acceleration{suffix}"] = self._acceleration_function(model=model)
            if self.monitors_every_sample:
                helpers[f"acceleration_dynamics{suffix}"] = self._acceleration_function(
                    end_effector=True, model=model, dynamics=True)
            elif self.spec.accumulators:
                helpers[f"acceleration_ee{suffix}"] = self._acceleration_function(end_effector=True, model=model)
        return helpers

    @property
    def continuous(self) -> list[tuple[str, tuple[int, ...]]]:
        """The plant's continuous state (a friction model's, a motor lag's), integrated with the arm:
        (name, shape)."""
        return [(name, shape) for name, shape in self.spec.state_shapes
                if component_state.kind_of(name) in component_state.CONTINUOUS
                and component_state.kind_of(name) not in component_state.HELD]

    @property
    def held(self) -> list[tuple[str, tuple[int, ...]]]:
        """The plant's state held over the period (an external torque: its rate is zero), which the
        helpers read after the continuous state and do not integrate: (name, shape)."""
        return [(name, shape) for name, shape in self.spec.state_shapes
                if component_state.kind_of(name) in component_state.HELD]

    def _held_lanes(self, state: dict) -> list:
        return [v for name, _ in self.held for v in _lanes(state[name])]

    def _continuous_size(self) -> int:
        return sum(int(np.prod(shape)) for _, shape in self.continuous)

    def _acceleration_function(self, end_effector: bool = False, model=None, dynamics: bool = False) -> Function:
        """q̈ from x = (q, q̇, τ): the plant's net torque (its own code: τ minus friction) and the
        unrolled forward dynamics of ``model`` (the plant's arm by default); with ``end_effector``
        the end effector at q too (out[n..n+2]), from the same kinematics. With ``dynamics``, x
        also holds the sliding surface s (x[3n..4n-1]) and out also M(q)'s lower triangle, row by
        row, and C(q, q̇) s (see :meth:`_first_stage_dynamics`). With the plant's continuous state
        (:attr:`continuous`), x ends with its values and out with their rates."""
        f, n = Function(self.spec.ctype), self.spec.n
        q, qd, tau = ([f.argument("x", j * n + i) for i in range(n)] for j in range(3))
        given = {"q": array_of(q, (1, n)), "qd": array_of(qd, (1, n)), "tau": array_of(tau, (1, n))}
        offset = (4 if dynamics else 3) * n
        for name, shape in [*self.continuous, *self.held]:
            size = int(np.prod(shape))
            given[name] = array_of([f.argument("x", offset + i) for i in range(size)], (1, *shape))
            offset += size
        tau = self.lower(f, "net_torque", given.__getitem__)
        net = list(tau["tau"].reshape(-1))
        rates = [value for name, _ in self.continuous for value in tau[f"rate.{name}"].reshape(-1)]
        if dynamics:
            s = [f.argument("x", 3 * n + i) for i in range(n)]
            accel, position, mass, coriolis_s = unrolled.forward_dynamics_mass_and_coriolis_of(
                self._model(f, model), q, qd, net, s)
            outputs = [*accel, *position, *(mass[i][j] for i in range(n) for j in range(i + 1)), *coriolis_s]
        else:
            accel, position = unrolled.forward_dynamics_and_end_effector_of(self._model(f, model), q, qd, net)
            outputs = [*accel, *position] if end_effector else accel
        outputs = [*outputs, *(as_number(r) for r in rates)]
        for i, a in enumerate(outputs):
            f.statement(f"out[{i}] = {f.operand(a)};")
        return f

    def _first_stage_dynamics(self, out: list) -> tuple[list, list]:
        """(M(q) as n × n, C(q, q̇) s) from the outputs of the ``dynamics`` helper."""
        n = self.spec.n
        lower = iter(out[n + 3: n + 3 + n * (n + 1) // 2])
        mass = [[None] * n for _ in range(n)]
        for i in range(n):
            for j in range(i + 1):
                mass[i][j] = mass[j][i] = next(lower)
        return mass, list(out[n + 3 + n * (n + 1) // 2:])

    def _helper(self, name: str) -> str:
        """The call target of helper ``name`` at sample k: the changed arm's from its sample on."""
        switch = self.spec.switch
        return name if switch is None else f"(k >= {switch} ? {name}_changed : {name})"

    def _model_now(self, f: Function) -> unrolled.UnrolledModel:
        """The constants of the arm in effect at sample k: with a change, each that differs a
        select of the changed arm's from its sample on."""
        before = self._model(f)
        if self.spec.switch is None:
            return before
        after = self._model(f, self.spec.plant.change.robot.model)
        changed = f.broadcast("k") >= float(self.spec.switch)

        def pick(a, b):
            if isinstance(a, list | tuple):
                return type(a)(pick(x, y) for x, y in zip(a, b, strict=True))
            if isinstance(a, float) and isinstance(b, float) and a == b:
                return a
            return f.select(changed, b, a)

        return dataclasses.replace(before, **{
            field.name: pick(getattr(before, field.name), getattr(after, field.name))
            for field in dataclasses.fields(before) if field.name not in ("n", "ee_body")})

    def _model(self, f: Function, model=None) -> unrolled.UnrolledModel:
        """An arm's unrolled constants for ``f`` (the plant's arm by default): per-seed ones
        (payloads) as data rows."""
        constants = unrolled.model_constants(self.spec.plant.robot.model if model is None else model)

        def symbolic(value):
            if isinstance(value, torch.Tensor):  # (B,): one number per seed
                return self.data(f, value, per_seed=True).reshape(-1)[0]
            if isinstance(value, list | tuple):
                return type(value)(symbolic(v) for v in value)
            return value

        return dataclasses.replace(constants, **{
            field.name: symbolic(getattr(constants, field.name)) for field in dataclasses.fields(constants)})

    # --- one sample -----------------------------------------------------------------------------

    def sample(self) -> Function:
        """One control sample of one seed group, reading S and L (state), P and Q (data), r (the
        reference), T (scratch)."""
        spec, tables = self.spec, self.tables
        f, n = Function(spec.ctype), spec.n
        self.body = f
        values = _Values(f)
        sample = _Sample(f, values)
        state = {name: tables.state_symbolic(f, name) for name in [*tables.state.blocks, *tables.large_state.blocks]}
        active = array_of([state["active"].reshape(-1)[0] > 0.5], (1,))
        reference = {name: array_of([f.broadcast(f"r[{j * n + i}]") for i in range(n)], (n,))
                     for j, name in enumerate(("q_d", "qd_d", "qdd_d"))}
        if spec.cartesian:
            reference["position_d"] = array_of([f.broadcast(f"r[{3 * n + i}]") for i in range(3)], (3,))
        k = as_array(f.broadcast("k"))
        dt = spec.settings.dt
        given = {"q": state["q"], "qd": state["qd"], "active": active, **reference, "k": k,
                 "index": k, "time": as_array(f.broadcast(f"k * {dt!r}"))}
        carried = spec.state  # the components' state (<kind>.<name>), in order: carried like the weights

        def kept(key: str) -> bool:
            return key.startswith(LEARNED) or key in carried

        given.update({key: value for key, value in state.items() if kept(key)})
        given.update({f"{obs.STATE_FIELD}.{key}": state[key] for key in carried})  # as observers see it

        def resolve(key):
            if key in given:
                return given[key]
            return values.get(key)

        seen = {}  # what the controller measures: the sensor's model of the state and this sample's noise
        streams = spec.noise_channels()
        width = sum(count for _, count in streams.values())

        def noise_of(stream: str) -> list:
            first, count = streams[stream]
            # the block's lanes grouped: this group's samples contiguous, (G, count, channels, W)
            return [f.emit(f"V::loadu(noise + (((b / W) * count + (k - first)) * {width} + {first + i}) * W)")
                    for i in range(count)]

        if spec.plant.sensor is not None:  # its noise from the block, or zeros where it draws none
            noise = noise_of("sensor") if "sensor" in streams else [0.0] * (2 * n)
            given_noise = {"q": state["q"], "qd": state["qd"], "noise": array_of(noise, (1, 2 * n)),
                           **{key: given[key] for key in carried if component_state.kind_of(key) == "sensor"}}
            seen = self.lower(f, "measured", given_noise.__getitem__)
        out = self.lower(f, "control", lambda key: seen[key] if key in seen else resolve(key))  # steps 1-4
        for key in ("e", "ed", "tau", "feedback", "switching", "surface", "q_n"):
            if key in out:
                values.set(key, out[key])
        driven = {}  # the actuator's torque out of its per-sample stages (the drive), and its new state
        if "actuated" in self.components.captured:
            driven = self.lower(f, "actuated", lambda key: out["tau"] if key == "tau" else given[key])
            values.set("drive", driven["drive"])
            values.set("saturated", driven["saturated"])
            # what the motors apply at the sample: the lag's state, else the drive itself
            values.set("applied", state["motor.torque"] if "motor.torque" in state else driven["drive"])
        disturbed = {}
        if "external" in self.components.captured:  # an external torque on the arm, added to what drives it
            white = array_of(noise_of("disturbance"), (1, n)) if "disturbance" in streams else \
                array_of([0.0] * n, (1, n))
            disturbed = self.lower(f, "external", lambda key: white if key == "white" else given[key])
            external = disturbed["external"]
            values.set("external", external)
            state = {**state, "load.torque": external}  # held over the period with the arm, after the motors
        for key in ("q", "qd", "active", "qdd_d", *(f"{obs.STATE_FIELD}.{name}" for name in carried)):
            values.set(key, given[key])
        # the plant's q̈ at the sample: from the integration's first stage after it, a call of its own before
        values.define(("qdd",), lambda: {"qdd": array_of(f.call(self._helper("acceleration"), [
            *_lanes(state["q"]), *_lanes(state["qd"]), *_lanes(values.get(self._driving)),
            *(v for name, _ in self.continuous for v in _lanes(state[name])), *self._held_lanes(state)],
            n + self._continuous_size(),
            "P")[:n], (1, n))})
        if spec.stability_gains is not None:
            values.define(stability.STABILITY_FIELDS, lambda: self._stability(sample))
        values.define(("position",), lambda: {"position": array_of(
            unrolled.end_effector_of(self._model(f), _lanes(state["q"])), (1, 3))})
        new_state = {key: value for key, value in out.items() if kept(key)}  # after the update
        new_state.update({key: value for key, value in seen.items() if kept(key)})  # the sensor's new state
        new_state.update({key: value for key, value in driven.items() if kept(key)})  # the actuator's
        new_state.update({key: value for key, value in disturbed.items() if kept(key)})  # the disturbance's
        if spec.learning is not None:
            values.define(("update_norm", "weight_norm"), lambda: self.lower(f, "norms", new_state.__getitem__))
        # records at each tap's cadence, before the plant's step: what they store is then not kept
        # alive (in registers, or spilled) through the integration at every sample; a tap that
        # derives the stability quantities comes after the metrics, which compute them every sample
        late = {t for t, plan in enumerate(self.taps) if spec.stability_gains is not None and spec.accumulators
                and plan.tap.derive is not None and self.components.derives_stability(f"tap{t}")}
        for t, plan in enumerate(self.taps):
            if t not in late:
                self._tap_code(values, resolve, t, plan)
        # the plant over the control period (its first stage also gives the end effector for the metrics)
        q_next, qd_next, integrated = self._integration(sample, state)
        shapes = dict(spec.state_shapes)
        new_state.update({name: array_of(lanes, (1, *shapes[name])) for name, lanes in integrated.items()})
        for i in range(len(spec.accumulators)):  # the metrics, every sample
            dtypes = self.components.accumulator_dtypes[i]
            mine = {f"acc.{key}": state[f"acc{i}.{key}"] for key in dtypes}
            result = self.lower(f, f"acc{i}", lambda key, mine=mine: mine[key] if key in mine else resolve(key))
            new_state.update({f"acc{i}.{key}": result[f"acc.{key}"] for key in dtypes})
        for t in sorted(late):  # their stability quantities are the metrics' own values
            self._tap_code(values, resolve, t, self.taps[t])
        moved = {"q_next": array_of(q_next, (1, n)), "qd_next": array_of(qd_next, (1, n)),
                 "diverged_at": state["diverged_at"].reshape(1),
                 **{f"old.{key}": given[key] for key in given if kept(key)},
                 **{f"new.{key}": value for key, value in new_state.items() if kept(key)}}
        after = self.lower(f, "advance", lambda key: moved[key] if key in moved else given[key])  # step 7
        new_state.update(after)  # the state, and the learned weights kept where a seed diverged
        self._stores(f, new_state)
        return f

    def _stores(self, f: Function, new_state: dict) -> None:
        """The sample's new state written back: every new small value first, then the large
        arrays in an order their reads allow, then the small rows (a new value may read an old row)."""
        staged, large = [], []
        for name, value in new_state.items():
            if name in self.tables.large_state.blocks:
                first, shape = self.tables.large_state.blocks[name]
                large.append((arrays.Buffer(f, "L", first, int(np.prod(shape))), value))
                continue
            if isinstance(value, arrays.View):
                value = arrays.to_objects(value)
            first, _ = self.tables.state.blocks[name]
            staged.extend((first + i, f.emit(f.operand(as_number(v)))) for i, v in enumerate(value.reshape(-1)))
        arrays.store_arrays(f, large)
        for row, value in staged:
            f.statement(f"S[{row}] = {value.name};")

    def _integration(self, sample: _Sample, state: dict) -> tuple[Lanes, Lanes, dict]:
        """The library's integrator over the control period on the lanes, τ held; with the plant's
        continuous state (:attr:`continuous`) that state too, by the same method. When the metrics
        want the end effector every sample, the first stage's call (at the sample's state) gives it
        too, from the kinematics it computes anyway. Returns (q, q̇, the continuous state by name)."""
        f, values, n = sample.f, sample.values, self.spec.n
        tau = _lanes(values.get(self._driving))
        q, qd = _lanes(state["q"]), _lanes(state["qd"])
        y = {name: _lanes(state[name]) for name, _ in self.continuous}
        held = self._held_lanes(state)  # the same at every stage
        extra = self._continuous_size()
        first = [True]  # whether the next call is the first, at (q, qd): its q̈ is the sample's

        def call(helper: str, arguments: list, size: int, yy: dict) -> tuple[list, dict]:
            """A helper's outputs and, after them, the rates of the continuous state."""
            out = f.call(self._helper(helper), arguments + [v for values_ in yy.values() for v in values_] + held,
                         size + extra, "P")
            rates, at = {}, size
            for name, shape in self.continuous:
                width = int(np.prod(shape))
                rates[name], at = Lanes(out[at: at + width]), at + width
            return out[:size], rates

        def rates(qq, qqd, yy):
            arguments = list(qq) + list(qqd) + list(tau)
            at_sample = all(a is b for a, b in zip([*qq, *qqd, *(v for vs in yy.values() for v in vs)],
                                                   [*q, *qd, *(v for vs in y.values() for v in vs)], strict=True))
            if first[0] and at_sample:
                first[0] = False
                if self.monitors_every_sample:  # M(q) and C(q, q̇) s for the monitors, from this stage
                    size = n + 3 + n * (n + 1) // 2 + n
                    out, g = call("acceleration_dynamics", arguments + list(_lanes(values.get("surface"))), size, yy)
                    values.set("position", array_of(out[n:n + 3], (1, 3)))
                    sample.dynamics = self._first_stage_dynamics(out)
                elif self.spec.accumulators:
                    out, g = call("acceleration_ee", arguments, n + 3, yy)
                    values.set("position", array_of(out[n:], (1, 3)))
                else:
                    out, g = call("acceleration", arguments, n, yy)
                values.set("qdd", array_of(out[:n], (1, n)))
                return Lanes(out[:n]), g
            out, g = call("acceleration", arguments, n, yy)
            return Lanes(out), g

        settings = self.spec.settings
        unchanged = {name: _lanes(state[name]) for name, _ in self.held}  # rate zero: what an integrator gives
        if y:
            step = INTEGRATORS_WITH_STATE[settings.integrator]
            q, qd, y = integrate_with_state(step, rates, q, qd, y, settings.plant_dt, settings.substeps)
            return q, qd, {**y, **unchanged}

        def accel(qq, qqd):
            return rates(qq, qqd, {})[0]

        step = INTEGRATORS[settings.integrator]
        return (*integrate(step, accel, q, qd, settings.plant_dt, settings.substeps), unchanged)

    def plant_period(self) -> Function:
        """One control period of one seed group, the plant alone (τ held): q, q̇, τ and the plant's
        continuous state read from S, the new q, q̇ and continuous state stored there, by the same
        integration as a sample's."""
        f, n = Function(self.spec.ctype), self.spec.n
        self.body = f
        sample = _Sample(f, _Values(f))
        state = {name: self.tables.state_symbolic(f, name) for name in self.tables.state.blocks}
        sample.values.set("tau", state["tau"])
        q, qd, continuous = self._integration(sample, state)
        shapes = dict(self.spec.state_shapes)
        self._stores(f, {"q": array_of(list(q), (1, n)), "qd": array_of(list(qd), (1, n)),
                         **{name: array_of(list(y), (1, *shapes[name])) for name, y in continuous.items()}})
        return f

    def _stability(self, sample: _Sample) -> dict[str, np.ndarray]:
        """The sample's stability quantities, :func:`~neurosmc.simulation.stability.stability_terms`
        on the lanes with the plant's unrolled constants (per-seed ones as data)."""
        f, values = sample.f, sample.values
        lam, k_m = (self.data(f, t, per_seed=t.dim() == shared + 1)  # per seed: (B, n) and (B,)
                    for t, shared in zip(self.spec.stability_gains, (1, 0), strict=True))
        rows = {name: _lanes(values.get(name)) for name in ("q", "qd", "qdd", "ed", "surface", "switching")}
        out = stability.stability_terms(self._model_now(f), rows["q"], rows["qd"], rows["qdd"],
                                        list(values.get("qdd_d").reshape(-1)), rows["ed"], rows["surface"],
                                        rows["switching"], list(lam.reshape(-1)), k_m.reshape(-1)[0],
                                        dynamics=sample.dynamics)  # the first stage's, once it has run
        return {"lyapunov": array_of([out["lyapunov"]], (1,)), "sliding": array_of([out["sliding"]], (1,)),
                "margin": array_of([out["margin"]], (1,)), "uncovered": array_of(out["uncovered"], (1, self.spec.n))}

    def _tap_code(self, values: _Values, resolve: Callable, t: int, plan) -> None:
        f = values.f
        # a rare branch: laid out of the loop's way, the registers allocated for the samples not recorded
        f.statement(f"if (__builtin_expect(k % every{t} == 0, 0)) {{ const int64_t slot{t} = slots{t}[b / W]; "
                    f"if (slot{t} >= 0) {{")
        f.statement(f"    {self.spec.ctype}* o{t} = tap{t} + (k / every{t} - row0_{t}) * {plan.rows} * lanes{t} "
                    f"+ slot{t} * W;")
        with values.scope():
            row = 0
            if plan.derived:
                out = self.lower(f, f"tap{t}", resolve)
                for name, _ in plan.derived:
                    for element in out[f"derived.{name}"].reshape(-1):
                        f.statement(f"    record({f.operand(as_number(element))}, o{t} + {row} * lanes{t});")
                        row += 1
            for name, size in plan.fields:
                value = values.get(name).reshape(-1)
                for i in range(size):
                    element = value[i]
                    if name in obs.FIELDS and obs.FIELDS[name].boolean:
                        element = f.select(element, 1.0, 0.0)
                    f.statement(f"    record({f.operand(element)}, o{t} + {row} * lanes{t});")
                    row += 1
        f.statement("} }")
