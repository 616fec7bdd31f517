"""Compiled per-step glue of the built-in nodes: raw CDR in, the core kernel, raw CDR out.

On the lockstep's critical path every Python or numpy operation costs many times its
warm cost: between two messages a node sleeps, and the cores run the other nodes, so each
callback starts with cold caches (docs/GRAPH.md, "Speed of the graph"). The built-in nodes
therefore do one compiled call per message or per step instead of a dozen small ones:

* :func:`peek` checks an incoming message in place (byte order, length, finite and in
  range) and returns its step; the node keeps the raw bytes until their step is processed.
* :func:`controller_step`, :func:`plant_step`, :func:`truth_encode`, :func:`observer_measure_cdr`
  and :func:`observer_predict_cdr` decode the kept bytes, call the same core kernel as the
  in-process simulation (so the result is bit-identical) and write the outgoing message into
  a preallocated buffer at offsets planned once from the message layout.

This module holds the compiled calls only; the buffers, the encode plans, the input specs
and the wires that call them (:class:`PlantWire`, :class:`ControllerWire`,
:class:`ObserverWire`) are ``heli_ft_control.wire.wires``. Only little-endian messages take
this path; a big-endian one (a user's node on another architecture) is re-encoded first
(``wires.Inputs.little_endian``). The bytes written are exactly
:class:`heli_ft_control.wire.codec.CdrEncoder`'s (tested). No rclpy here, so
``python -m heli_ft_control.wire.kernels`` compiles every call into the cache at build
time (Makefile) like ``heli_ft_control.sim.warm``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from heli_ft_control.control.controllers import control_step
from heli_ft_control.control.observer import observer_measure, observer_predict
from heli_ft_control.wire.layout import BY_STAMP, BY_STEP_FIELD, input_spec, value_slices
from heli_sim.dynamics import guard, measure, rk4_step
from heli_sim.jit import kernel

NS_PER_S = 1_000_000_000
# peek() codes
VALID, NOT_FINITE, OUT_OF_RANGE, BIG_ENDIAN, MALFORMED = 0, 1, 2, 3, 4
# encode plan kinds
F64, U8, U32, U64, BOOL = 0, 1, 2, 3, 4


# ---------------------------------------------------------------------- the kernels' arguments
# byte <-> float64 scratch (su8 and sf64 one memory) and the values to encode (Buffers)
Scratch = namedtuple("Scratch", "su8 sf64 vals")
# one outgoing message: its buffer (template bytes) and its encode plan (Outgoing)
Message = namedtuple("Message", "buf plan")
# the controller node's arrays: decoded state rows sv (4, 3), reference (5, 3), yaw
# reference (3), estimate (6, 3), command u (4), the scratch, the command and diagnostics messages
ControllerIo = namedtuple("ControllerIo", "sv ref yaw est u scratch cmd diag_msg")
# the observer node's arrays: the command u (4), the scratch, the estimate message and the
# order of z's values in it (z_to_message())
ObserverIo = namedtuple("ObserverIo", "u scratch msg z_to_message")


# ---------------------------------------------------------------------- bytes
@kernel(inline=True)
def _u32(raw, pos):
    return (np.int64(raw[pos]) | (np.int64(raw[pos + 1]) << 8) | (np.int64(raw[pos + 2]) << 16)
            | (np.int64(raw[pos + 3]) << 24))


@kernel(inline=True)
def _tail(raw):
    """Index of the first field after the header, for a tail whose first field is 8-aligned
    (alignment relative to the payload, after the 4-byte encapsulation); -1 if too short."""
    if len(raw) < 16:
        return -1
    pos = 16 + _u32(raw, 12)
    return pos + (-(pos - 4)) % 8


@kernel(inline=True)
def _get_f64s(raw, pos, n, out, su8, sf64):
    """n float64 from raw[pos:] into out[0:n] (through the scratch su8/sf64, one memory)."""
    for j in range(8 * n):
        su8[j] = raw[pos + j]
    for i in range(n):
        out[i] = sf64[i]


@kernel(inline=True)
def _put(out, off, kind, x, su8, sf64):
    if kind == F64:
        sf64[0] = x
        for j in range(8):
            out[off + j] = su8[j]
    elif kind == BOOL:
        out[off] = 1 if x != 0.0 else 0
    elif kind == U8:
        out[off] = np.int64(x) & 0xFF
    else:
        v = np.int64(x)
        for j in range(4 if kind == U32 else 8):
            out[off + j] = (v >> (8 * j)) & 0xFF


@kernel(inline=True)
def _stamp(out, stamp_ns):
    sec, nsec = stamp_ns // NS_PER_S, stamp_ns % NS_PER_S
    for j in range(4):
        out[4 + j] = (sec >> (8 * j)) & 0xFF
        out[8 + j] = (nsec >> (8 * j)) & 0xFF


@kernel
def encode(out, plan, stamp_ns, values, su8, sf64):
    """Write the stamp and values[plan[i, 2]] at byte plan[i, 0] as kind plan[i, 1] into out."""
    _stamp(out, stamp_ns)
    for i in range(plan.shape[0]):
        _put(out, plan[i, 0], plan[i, 1], values[plan[i, 2]], su8, sf64)


# ---------------------------------------------------------------------- inputs
@kernel(inline=True)
def _u32_order(raw, pos, little):
    if little:
        return _u32(raw, pos)
    return ((np.int64(raw[pos]) << 24) | (np.int64(raw[pos + 1]) << 16) | (np.int64(raw[pos + 2]) << 8)
            | np.int64(raw[pos + 3]))


@kernel
def peek(raw, by, n_after, n_checked, tail_bytes, limit, dt_ns, su8, sf64):
    """(code, step) of a raw message: float64 fields at the tail (after ``n_after`` leading
    8-byte fields, e.g. HeliState.step), the first ``n_checked`` of them finite and within
    ``limit``; the tail must be ``tail_bytes`` long at least. ``by``: BY_STAMP (round(stamp /
    dt), as stamps.step_of_ns) or BY_STEP_FIELD (the leading uint64). A NaN/Inf among the
    checked fields gives NOT_FINITE, else a value beyond the limit OUT_OF_RANGE (as
    codec.check_values). Plain CDR only (encapsulation 00 00 or 00 01): anything
    else, or a message too short for its header, its frame_id or its tail, is MALFORMED,
    with the stamp's step when the stamp is there (else -1). A big-endian message that is
    long enough gives BIG_ENDIAN and the stamp's step (the caller re-encodes it)."""
    n = len(raw)
    if n < 12 or raw[0] != 0 or raw[1] > 1:
        return MALFORMED, -1
    little = raw[1] == 1
    sec = _u32_order(raw, 4, little)
    if sec >= 2 ** 31:
        sec -= 2 ** 32
    k_stamp = np.int64(np.rint((sec * NS_PER_S + _u32_order(raw, 8, little)) / dt_ns))
    if n < 16:
        return MALFORMED, k_stamp
    pos = 16 + _u32_order(raw, 12, little)
    pos += (-(pos - 4)) % 8
    if n < pos + tail_bytes:
        return MALFORMED, k_stamp
    if not little:
        return BIG_ENDIAN, k_stamp
    k = k_stamp
    if by == BY_STEP_FIELD:
        k = np.int64(0)
        for j in range(8):
            k |= np.int64(raw[pos + j]) << (8 * j)
    for j in range(8 * n_checked):
        su8[j] = raw[pos + 8 * n_after + j]
    code = VALID
    for i in range(n_checked):
        x = sf64[i]
        if not np.isfinite(x):
            return NOT_FINITE, k
        if abs(x) > limit:
            code = OUT_OF_RANGE
    return code, k


# ---------------------------------------------------------------------- controller
@kernel
def controller_step(law, t, state_raw, ref_raw, est_raw, io, stamp_ns, mode, rejected):
    """One step of a built-in law (a CompiledLaw: TrackingLaw.compiled) from the raw state,
    reference and estimate of step k, on the node's ControllerIo ``io``.

    ``est_raw`` is read when its length is > 0 (FT+DO); else ``io.est`` is used as it is
    (zeros). On OK the command and the diagnostics are written into io.cmd and io.diag_msg.
    Returns control_step's (code, value)."""
    su8, sf64, vals = io.scratch.su8, io.scratch.sf64, io.scratch.vals
    sv, ref, yaw, est, u = io.sv, io.ref, io.yaw, io.est, io.u
    p = _tail(state_raw) + 8                  # after HeliState.step
    _get_f64s(state_raw, p, 12, vals, su8, sf64)
    for i in range(4):
        for j in range(3):
            sv[i, j] = vals[3 * i + j]
    p = _tail(ref_raw)
    _get_f64s(ref_raw, p, 18, vals, su8, sf64)
    for i in range(5):
        for j in range(3):
            ref[i, j] = vals[3 * i + j]
    yaw[0], yaw[1], yaw[2] = vals[15], vals[16], vals[17]
    if len(est_raw) > 0:
        p = _tail(est_raw)
        _get_f64s(est_raw, p, 18, vals, su8, sf64)
        for i in range(6):
            for j in range(3):
                est[i, j] = vals[3 * i + j]
    code, value = control_step(law, t, sv[0], sv[1], sv[2], sv[3], ref, yaw, est, u)
    if code != 0:
        return code, value
    for i in range(4):
        vals[i] = u[i]
    encode(io.cmd.buf, io.cmd.plan, stamp_ns, vals, su8, sf64)
    diag = law.diag
    n = diag.shape[0]
    vals[0] = mode
    for i in range(n):
        vals[1 + i] = diag[i]
    vals[n + 1] = 0.0                          # guard_tripped
    vals[n + 2] = rejected
    encode(io.diag_msg.buf, io.diag_msg.plan, stamp_ns, vals, su8, sf64)
    return code, value


# ---------------------------------------------------------------------- plant
@kernel
def plant_step(cmd_raw, plant, scratch, msg, stamp_ns, k, rejected, late):
    """Decode u from the raw command (``len(cmd_raw) == 0``: plant.u as it is, the held
    command), integrate the CompiledPlant ``plant`` (Plant.compiled) over [t, t + n h]
    (rk4_step; its clock advanced), check the guard; on OK write HeliState of step k
    (stamp_ns) into ``msg``: what the controller and observer read (heli_sim.dynamics.measure:
    the state itself without sensors). Returns (guard code, new t)."""
    s, u, data = plant.s, plant.u, plant.data
    if len(cmd_raw) > 0:
        _get_f64s(cmd_raw, _tail(cmd_raw), 4, u, scratch.su8, scratch.sf64)
    t = rk4_step(s, u, plant.clock[0], plant.n, data, plant.work)
    plant.clock[0] = t
    code = guard(s, data)
    if code == 0:
        state_encode(measure(s, k, data), scratch, msg, stamp_ns, k, rejected, late)
    return code, t


@kernel
def measured_state_encode(s, p, scratch, msg, stamp_ns, k, rejected, late):
    """HeliState of step k from what the sensors give of s (s itself without them)."""
    state_encode(measure(s, k, p), scratch, msg, stamp_ns, k, rejected, late)


@kernel
def state_encode(s, scratch, msg, stamp_ns, k, rejected, late):
    """HeliState of step k from the plant state s (position .. flapping = s[0:14]) into msg."""
    vals = scratch.vals
    vals[0] = k
    for i in range(14):
        vals[1 + i] = s[i]
    vals[15] = rejected
    vals[16] = late
    encode(msg.buf, msg.plan, stamp_ns, vals, scratch.su8, scratch.sf64)


@kernel
def truth_encode(truth, accel, scratch, msg, stamp_ns, rejected):
    """DisturbanceEstimate of the plant's truth (Plant.truth_arrays) in message order."""
    vals = scratch.vals
    for i in range(3):
        vals[i] = truth[i]                     # force
        vals[3 + i] = truth[6 + i]             # force_rate
        vals[6 + i] = accel[i]                 # force_accel
        vals[9 + i] = truth[3 + i]             # moment
        vals[12 + i] = truth[9 + i]            # moment_rate
        vals[15 + i] = accel[3 + i]            # moment_accel
    vals[18], vals[19] = truth[12], truth[13]  # wind
    vals[20] = rejected
    encode(msg.buf, msg.plan, stamp_ns, vals, scratch.su8, scratch.sf64)


# ---------------------------------------------------------------------- observer
@kernel
def observer_measure_cdr(state_raw, obs, scratch):
    """observer_measure of the CompiledObserver ``obs`` (DisturbanceObserver.compiled) with
    V, Theta, omega of a raw HeliState; obs.started is set."""
    vals = scratch.vals
    _get_f64s(state_raw, _tail(state_raw) + 8, 12, vals, scratch.su8, scratch.sf64)
    obs.started[0] = observer_measure(obs.z, obs.prev, obs.started[0], vals[3:6], vals[6:9], vals[9:12])


@kernel
def observer_predict_cdr(cmd_raw, obs, dt, io, stamp_ns, rejected):
    """observer_predict of ``obs`` with u of a raw command (``len(cmd_raw) == 0``: io.u as
    it is), then the estimate (z in message order, no wind) into io.msg."""
    if len(cmd_raw) > 0:
        _get_f64s(cmd_raw, _tail(cmd_raw), 4, io.u, io.scratch.su8, io.scratch.sf64)
    observer_predict(obs.z, obs.gains, obs.prev, io.u, dt, obs.air)
    estimate_encode(obs.z, io, stamp_ns, rejected)


@kernel
def observer_update_cdr(state_raw, cmd_raw, obs, dt, io, stamp_ns, rejected):
    """observer_measure_cdr of the raw state (``len(state_raw) == 0``: none) then
    observer_predict_cdr of the raw command, in one call."""
    if len(state_raw) > 0:
        observer_measure_cdr(state_raw, obs, io.scratch)
    observer_predict_cdr(cmd_raw, obs, dt, io, stamp_ns, rejected)


@kernel
def estimate_encode(z, io, stamp_ns, rejected):
    """DisturbanceEstimate of the observer state z (DisturbanceObserver.values order) into io.msg."""
    vals = io.scratch.vals
    flat = z.ravel()
    for i in range(18):
        vals[i] = flat[io.z_to_message[i]]
    vals[18], vals[19] = 0.0, 0.0
    vals[20] = rejected
    encode(io.msg.buf, io.msg.plan, stamp_ns, vals, io.scratch.su8, io.scratch.sf64)


# ---------------------------------------------------------------------- the layouts the calls assume
STATE, REFERENCE = "heli_msgs/msg/HeliState", "heli_msgs/msg/TrajectoryReference"
ESTIMATE, COMMAND = "heli_msgs/msg/DisturbanceEstimate", "heli_msgs/msg/ActuatorCommand"
DIAGNOSTICS = "heli_msgs/msg/ControllerDiagnostics"
# Each input's layout.InputSpec (peek()'s arguments), computed from its definition on first
# use: the checked values are these fields (and everything between them).
INPUTS = {"STATE_IN": (STATE, "ned", BY_STEP_FIELD, "position", "angular_velocity"),
          "REFERENCE_IN": (REFERENCE, "ned", BY_STAMP, "position", "yaw_acceleration"),
          "ESTIMATE_IN": (ESTIMATE, "ned", BY_STAMP, "force", "moment_accel"),
          "COMMAND_IN": (COMMAND, "body", BY_STAMP, "collective", "pedal")}

# The places the compiled calls above read and write at (numba fixes them at compile time):
# each value's index in the message's values after the stamp (layout.value_slices), and the
# float64 values the calls decode from the start of each input's tail (HeliState: after the
# step). check_layouts() compares them with the layouts computed from the definitions.
_FIXED = {STATE: {"step": (0, 1), "position": (1, 4), "velocity": (4, 7), "euler": (7, 10),
                  "angular_velocity": (10, 13), "flapping": (13, 15), "rejected_commands": (15, 16),
                  "late_commands": (16, 17)},
          REFERENCE: {"position": (0, 3), "snap": (12, 15), "yaw": (15, 16), "yaw_acceleration": (17, 18)},
          ESTIMATE: {"force": (0, 3), "moment_accel": (15, 18), "wind": (18, 20), "rejected_inputs": (20, 21)},
          COMMAND: {"collective": (0, 1), "pedal": (3, 4)}}
_READ = {"STATE_IN": (1, 12), "REFERENCE_IN": (0, 18), "ESTIMATE_IN": (0, 18), "COMMAND_IN": (0, 4)}


def check_layouts() -> None:
    """ValueError unless the messages' layouts, computed from their definitions, are those the
    compiled calls were written for (_FIXED, _READ); done once by every node's wire."""
    for ros_type, fields in _FIXED.items():
        got = value_slices(ros_type)
        for name, (a, b) in fields.items():
            if name not in got or (got[name].start, got[name].stop) != (a, b):
                raise ValueError(f"{ros_type}: field {name} is not values {a}..{b - 1} of the message, as the "
                                 "compiled calls of wire/kernels.py read and write it")
    for name, (n_after, n) in _READ.items():
        spec = input_spec(*INPUTS[name])
        if (spec.n_after, spec.n_checked) != (n_after, n):
            raise ValueError(f"{spec.ros_type}: the compiled calls read {n} float64 after {n_after} 8-byte fields, "
                             f"the layout has {spec.n_checked} after {spec.n_after}")


if __name__ == "__main__":
    from heli_ft_control.wire.wires import warm
    from heli_sim.jit import CACHE_DIR
    print(f"node kernels ready in {warm():.2f} s (cache {CACHE_DIR})")
