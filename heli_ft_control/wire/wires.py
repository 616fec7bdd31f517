"""The built-in nodes' wires: their buffers, outgoing messages, input checks and the
compiled calls of heli_ft_control.wire.kernels bound to one core object each.

:class:`PlantWire`, :class:`ControllerWire` and :class:`ObserverWire` hold a node's
preallocated buffers (:class:`Buffers`, :class:`Outgoing`: the template bytes of
:class:`heli_ft_control.wire.codec.CdrEncoder` and the encode plan from the message layout)
and call the compiled steps on the core object's compiled handle; :class:`Inputs` checks a
raw input in place (kernels.peek) by its input spec (``STATE_IN``, ``REFERENCE_IN``,
``ESTIMATE_IN``, ``COMMAND_IN``: layout.InputSpec, computed from the definitions on first
use). :func:`warm` compiles (or loads) every call once; ``python -m
heli_ft_control.wire.kernels`` runs it at build time.
"""
from __future__ import annotations

import struct

import numpy as np

from heli_ft_control.wire.kernels import (  # noqa: F401 - the codes callers compare with, re-exported
    BIG_ENDIAN,
    BOOL,
    BY_STAMP,
    BY_STEP_FIELD,
    COMMAND,
    DIAGNOSTICS,
    ESTIMATE,
    F64,
    INPUTS,
    MALFORMED,
    NOT_FINITE,
    OUT_OF_RANGE,
    STATE,
    U8,
    U32,
    U64,
    VALID,
    ControllerIo,
    Message,
    ObserverIo,
    Scratch,
    check_layouts,
    controller_step,
    estimate_encode,
    measured_state_encode,
    observer_measure_cdr,
    observer_predict_cdr,
    observer_update_cdr,
    peek,
    plant_step,
    state_encode,
    truth_encode,
)
from heli_ft_control.wire.layout import field_offsets, input_spec, value_count, value_slices
from heli_sim.jit import entry_point

_KIND = {"d": F64, "B": U8, "?": BOOL, "I": U32, "Q": U64}


def encode_plan(ros_type: str, frame_id: str = "", strings: dict[str, str] | None = None) -> tuple[np.ndarray, int]:
    """(plan, size) for :func:`encode`: every field after the header but the strings, in
    message order, array elements one by one; values[i] feeds the i-th. Offsets from
    layout.field_offsets, the layout CdrEncoder packs."""
    offsets, _, size = field_offsets(ros_type, {**(strings or {}), "header.frame_id": frame_id})
    rows = []
    for name, (off, kind, f, width, count) in offsets.items():
        if kind in ("prim", "array"):
            for i in range(count):
                rows.append((off + i * width, _KIND[f], len(rows)))
    return np.array(rows, dtype=np.int64).reshape(-1, 3), size


class Buffers:
    """The scratch every kernel call of a node shares: su8/sf64 (one memory, for byte <->
    float64) and ``vals`` (values to encode); ``scratch`` is the three as the kernels take them."""

    def __init__(self, n_values: int = 64) -> None:
        self.su8 = np.zeros(8 * 32, dtype=np.uint8)
        self.sf64 = self.su8.view(np.float64)
        self.vals = np.zeros(n_values)
        self.scratch = Scratch(self.su8, self.sf64, self.vals)


class Outgoing:
    """One outgoing message type: a buffer holding the template bytes (CdrEncoder's, so
    strings and padding are in place) and its encode plan."""

    def __init__(self, ros_type: str, frame_id: str, template: bytes, strings: dict[str, str] | None = None) -> None:
        self.plan, size = encode_plan(ros_type, frame_id, strings)
        if len(template) != size:
            raise ValueError(f"{ros_type}: template of {len(template)} bytes, layout of {size}")
        self.buf = np.frombuffer(bytearray(template), dtype=np.uint8)
        self.msg = Message(self.buf, self.plan)

    def bytes(self) -> bytes:
        return self.buf.tobytes()


EMPTY = b""         # "no message": the held command, or no estimate


def __getattr__(name: str):
    """STATE_IN, REFERENCE_IN, ESTIMATE_IN, COMMAND_IN: each input's InputSpec, computed from
    its definition on first use and kept as a module attribute (the nodes read it per message)."""
    if name in INPUTS:
        spec = globals()[name] = input_spec(*INPUTS[name])
        return spec
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def z_to_message() -> np.ndarray:
    """z.ravel()[z_to_message()]: the observer state's 18 estimates (z[1:4] of the force
    columns 0..2 and of the moment columns 3..5: value, rate, accel) in DisturbanceEstimate
    order, from the message's field names."""
    rows, columns = {"": 1, "_rate": 2, "_accel": 3}, {"force": 0, "moment": 3}
    out = []
    for name, sl in value_slices(ESTIMATE).items():
        quantity, _, derivative = name.partition("_")
        if quantity in columns:
            derivative = f"_{derivative}" if derivative else ""
            out.extend(rows[derivative] * 6 + columns[quantity] + c for c in range(sl.stop - sl.start))
    return np.array(out, dtype=np.int64)


def _encoder(ros_type: str, frame_id: str, strings: dict[str, str] | None = None):
    from heli_ft_control.wire.codec import CdrEncoder
    return CdrEncoder(ros_type, frame_id, strings)


def zero_message(spec) -> bytes:
    """A valid little-endian message of input ``spec`` (an InputSpec), every value zero (for warm-ups)."""
    return zero_template(spec.ros_type, spec.frame)


def zero_template(ros_type: str, frame: str) -> bytes:
    """The bytes of ``ros_type`` with every value zero: an outgoing message's template."""
    return _encoder(ros_type, frame).encode(0, *([0] * value_count(ros_type)))


class Inputs:
    """Checks raw inputs in place (:meth:`take`): NaN/Inf, out of range, malformed."""

    def __init__(self, b: Buffers, dt_ns: int, limit: float) -> None:
        self.b, self.dt_ns, self.limit = b, int(dt_ns), float(limit)
        self._peek = entry_point(peek, EMPTY, 0, 0, 0, 0, 1.0, 1, b.su8, b.sf64)
        self._readers: dict[tuple, tuple] = {}

    def peek(self, raw: bytes, spec) -> tuple[int, int]:
        by, n_after, n_checked, tail, _, _ = spec
        return self._peek(raw, by, n_after, n_checked, tail, self.limit, self.dt_ns, self.b.su8, self.b.sf64)

    def take(self, raw: bytes, spec: tuple) -> tuple[int, int, bytes]:
        """(code, step, the message's little-endian bytes): VALID, NOT_FINITE, OUT_OF_RANGE or
        MALFORMED (step unknown then)."""
        code, k = self.peek(raw, spec)
        if code == BIG_ENDIAN:
            le = self.little_endian(raw, spec)
            if le is None:
                return MALFORMED, k, raw
            raw = le
            code, k = self.peek(raw, spec)
        return code, k, raw

    def accept(self, raw: bytes, spec: tuple, what: str, reject) -> tuple[int | None, bytes]:
        """(step, little-endian bytes) of a valid input; else (None, raw) after
        ``reject("<what> of step k: <why>")`` (the node's rejection count and log)."""
        code, k, raw = self.take(raw, spec)
        if code == VALID:
            return k, raw
        reject(f"{what}: {self.why(code, raw)}" if code == MALFORMED else f"{what} of step {k}: {self.why(code, raw)}")
        return None, raw

    def why(self, code: int, raw: bytes) -> str:
        """A rejected input's reason, as codec.check_values words it."""
        if code == MALFORMED:
            return f"malformed CDR ({len(raw)} bytes)"
        return "not finite" if code == NOT_FINITE else f"a value beyond {self.limit:g} (out of range)"

    def little_endian(self, raw: bytes, spec: tuple) -> bytes | None:
        """A big-endian message re-encoded little-endian via the general reader (CdrReader):
        the compiled path reads little-endian only. None if it cannot be read."""
        if spec not in self._readers:
            from heli_ft_control.wire.codec import CdrReader
            self._readers[spec] = (CdrReader(spec.ros_type), _encoder(spec.ros_type, spec.frame))
        reader, encoder = self._readers[spec]
        try:
            stamp, vals = reader.read(raw)
            return encoder.encode(stamp, *vals)
        except (struct.error, ValueError, IndexError):       # not this type after all: MALFORMED
            return None


class PlantWire:
    """The plant node's compiled calls, on one Plant's compiled handle (Plant.compiled) in place."""

    def __init__(self, plant, dt: float, dt_ns: int, command_range: float) -> None:
        self.b = Buffers()
        self.dt, self.dt_ns = float(dt), int(dt_ns)
        self.inputs = Inputs(self.b, dt_ns, command_range)
        check_layouts()
        self.state_out = Outgoing(STATE, "ned", zero_template(STATE, "ned"))
        self.truth_state_out = Outgoing(STATE, "ned", zero_template(STATE, "ned"))
        self.truth_out = Outgoing(ESTIMATE, "ned", zero_template(ESTIMATE, "ned"))
        self.bind(plant)

    def bind(self, plant) -> None:
        sc = self.b.scratch
        self.plant = plant
        h = plant.compiled(self.dt)
        self._step = entry_point(plant_step, EMPTY, h, sc, self.state_out.msg, 0, 0, 0, 0)
        self._state = entry_point(measured_state_encode, h.s, h.data, sc, self.state_out.msg, 0, 0, 0, 0)
        self._true_state = entry_point(state_encode, h.s, sc, self.truth_state_out.msg, 0, 0, 0, 0)
        truth, accel = plant.truth_arrays()
        self._truth = entry_point(truth_encode, truth, accel, sc, self.truth_out.msg, 0, 0)

    def encode_state(self, k: int, rejected: int, late: int) -> None:
        """HeliState of step k from the plant's current state (step 0; later ones: advance)."""
        h = self.plant.compiled(self.dt)
        self._state(h.s, h.data, self.b.scratch, self.state_out.msg, k * self.dt_ns, k, rejected, late)

    def true_state(self, k: int, rejected: int, late: int) -> bytes:
        """HeliState of step k from the plant's true state (published beside the measured one
        when the sensors are on: /heli/state/truth)."""
        out = self.truth_state_out
        self._true_state(self.plant.s, self.b.scratch, out.msg, k * self.dt_ns, k, rejected, late)
        return out.bytes()

    def advance(self, raw: bytes, k: int, rejected: int, late: int) -> tuple[int, float]:
        """Integrate to t_k with the raw command (EMPTY: the held one); on OK HeliState of step
        k is written. (guard code, t_k); the plant's time is advanced."""
        return self._step(raw, self.plant.compiled(self.dt), self.b.scratch, self.state_out.msg, k * self.dt_ns, k,
                          rejected, late)

    def truth(self, k: int, rejected: int) -> bytes:
        """The truth message of step k (the plant's truth brought up to date before)."""
        truth, accel = self.plant.truth_arrays()
        self._truth(truth, accel, self.b.scratch, self.truth_out.msg, k * self.dt_ns, rejected)
        return self.truth_out.bytes()

    def warm(self) -> None:
        """Every call once, on a throwaway plant of the same configuration."""
        from heli_sim.plant import Plant
        keep = self.plant
        warm = Plant(keep.config, keep.seed, 4 * self.dt)
        self.bind(warm)
        cmd = input_spec(*INPUTS["COMMAND_IN"])
        self.inputs.take(zero_message(cmd), cmd)
        self.encode_state(0, 0, 0)
        self.true_state(0, 0, 0)
        self.advance(zero_message(cmd), 1, 0, 0)
        warm.update_truth(self.dt)
        self.truth(1, 0)
        self.bind(keep)


class ControllerWire:
    """The controller node's compiled step for a built-in law (TrackingLaw), on its compiled
    handle (TrackingLaw.compiled)."""

    def __init__(self, law, dt: float, dt_ns: int, mode_code: int, limit: float) -> None:
        from heli_ft_control.control.controllers import N_DIAG
        self.b = Buffers()
        self.dt, self.dt_ns, self.mode = float(dt), int(dt_ns), int(mode_code)
        self.inputs = Inputs(self.b, dt_ns, limit)
        check_layouts()
        self.cmd_out = Outgoing(COMMAND, "body", zero_template(COMMAND, "body"))
        strings = {"guard_reason": ""}
        diag = _encoder(DIAGNOSTICS, "ned", strings)
        self.diag_out = Outgoing(DIAGNOSTICS, "ned", diag.encode(
            0, self.mode, *([0.0] * (N_DIAG - 1)), False, False, 1, b"\0", 0), strings)
        self.io = ControllerIo(np.zeros((4, 3)), np.zeros((5, 3)), np.zeros(3), np.zeros((6, 3)), np.zeros(4),
                               self.b.scratch, self.cmd_out.msg, self.diag_out.msg)
        self.bind(law)

    def bind(self, law) -> None:
        self.law = law
        self._step = entry_point(controller_step, law.compiled(), 0.0, EMPTY, EMPTY, EMPTY, self.io, 0, 0, 0)

    def step(self, k: int, state: bytes, ref: bytes, est: bytes, rejected: int) -> tuple[int, float]:
        """control_step of step k from the raw inputs (est EMPTY: none); on OK the command and
        the diagnostics are in cmd_out and diag_out. control_step's (code, value)."""
        return self._step(self.law.compiled(), k * self.dt, state, ref, est, self.io, k * self.dt_ns, self.mode,
                          rejected)                  # compiled(): current, a reset makes a new one

    def euler(self) -> np.ndarray:
        """The attitude of the last step's state (for a guard's message)."""
        return self.io.sv[2]

    def warm(self, fresh_law) -> None:
        """Every call once, on ``fresh_law`` (a throwaway law of the same configuration)."""
        keep = self.law
        self.bind(fresh_law)
        state, ref, est = (input_spec(*INPUTS[n]) for n in ("STATE_IN", "REFERENCE_IN", "ESTIMATE_IN"))
        for spec in (state, ref, est):
            self.inputs.take(zero_message(spec), spec)
        self.step(0, zero_message(state), zero_message(ref), zero_message(est) if fresh_law.uses_estimate else EMPTY, 0)
        self.bind(keep)


class ObserverWire:
    """The observer node's compiled measurement and prediction (lockstep), on one
    DisturbanceObserver's compiled handle (DisturbanceObserver.compiled) in place."""

    def __init__(self, obs, dt: float, dt_ns: int, limit: float) -> None:
        self.b = Buffers()
        self.dt, self.dt_ns = float(dt), int(dt_ns)
        self.inputs = Inputs(self.b, dt_ns, limit)
        check_layouts()
        self.out = Outgoing(ESTIMATE, "ned", zero_template(ESTIMATE, "ned"))
        self.io = ObserverIo(np.zeros(4), self.b.scratch, self.out.msg, z_to_message())
        self.bind(obs)

    def bind(self, obs) -> None:
        io, h = self.io, obs.compiled()
        self.obs = obs
        self._measure = entry_point(observer_measure_cdr, EMPTY, h, io.scratch)
        self._predict = entry_point(observer_predict_cdr, EMPTY, h, self.dt, io, 0, 0)
        self._encode = entry_point(estimate_encode, h.z, io, 0, 0)
        self._update = entry_point(observer_update_cdr, EMPTY, EMPTY, h, self.dt, io, 0, 0)

    def measure(self, raw: bytes) -> None:
        """Take in the raw state (observer_measure)."""
        self._measure(raw, self.obs.compiled(), self.io.scratch)

    def predict(self, raw: bytes, k: int, rejected: int) -> bytes:
        """The estimate of step k from the last measurement and the raw command u_{k-1}."""
        self._predict(raw, self.obs.compiled(), self.dt, self.io, k * self.dt_ns, rejected)
        return self.out.bytes()

    def update(self, state: bytes, cmd: bytes, k: int, rejected: int) -> bytes:
        """:meth:`measure` of the raw state (EMPTY: none) then :meth:`predict` of estimate_k
        from the raw command u_{k-1}, in one call."""
        self._update(state, cmd, self.obs.compiled(), self.dt, self.io, k * self.dt_ns, rejected)
        return self.out.bytes()

    def estimate(self, k: int, rejected: int) -> bytes:
        """The current estimate as the message of step k (estimate_0)."""
        self._encode(self.obs.z, self.io, k * self.dt_ns, rejected)
        return self.out.bytes()

    def warm(self, fresh) -> None:
        keep = self.obs
        self.bind(fresh)
        state, cmd = input_spec(*INPUTS["STATE_IN"]), input_spec(*INPUTS["COMMAND_IN"])
        self.inputs.take(zero_message(state), state)
        self.inputs.take(zero_message(cmd), cmd)
        self.measure(zero_message(state))
        self.estimate(0, 0)
        self.predict(zero_message(cmd), 1, 0)
        self.update(zero_message(state), zero_message(cmd), 2, 0)
        self.bind(keep)


def warm() -> float:
    """Compile (or load from the cache) every compiled call of the built-in nodes, for the
    default configuration's types; returns the wall time [s]."""
    import time
    t0 = time.perf_counter()
    from heli_ft_control.config import controller_config_from, model_from, observer_config_from, plant_config_from
    from heli_ft_control.control.observer import DisturbanceObserver
    from heli_ft_control.control.plugins import BUILTIN_CONTROLLERS, load_controller
    from heli_ft_control.schema import node_params
    from heli_ft_control.stamps import period_ns
    from heli_sim.plant import Plant

    def defaults(node: str) -> dict:
        return {p.name: p.default for p in node_params(node)}
    v = defaults("plant")
    dt = v["control_period"]
    plant = Plant(plant_config_from(v, ""), v["seed"], 4 * dt)
    PlantWire(plant, dt, period_ns(dt), v["command_range"]).warm()
    v = defaults("controller")
    for name in BUILTIN_CONTROLLERS:
        law = load_controller(name)
        law.reset(model_from(v), controller_config_from(v), dt)
        fresh = load_controller(name)
        fresh.reset(model_from(v), controller_config_from(v), dt)
        ControllerWire(law, dt, period_ns(dt), 0, 1e6).warm(fresh)
    v = defaults("observer")
    obs = DisturbanceObserver(model_from(v), observer_config_from(v))
    ObserverWire(obs, dt, period_ns(dt), 1e6).warm(DisturbanceObserver(model_from(v), observer_config_from(v)))
    return time.perf_counter() - t0
