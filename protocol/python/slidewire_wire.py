"""A dependency-free decoder of the slidewire wire protocol, version 3 (see ../PROTOCOL.md).

Usage as a library:

    from slidewire_wire import decode
    kind, message = decode(payload_bytes)   # message is a dict

Usage as a tool: ``python3 slidewire_wire.py FILE...`` prints each file's message as JSON.
"""

import json
import struct
import sys

MAGIC = b"SW"
PROTOCOL_VERSION = 3


class DecodeError(ValueError):
    pass


class Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0

    def take(self, n):
        if self.pos + n > len(self.data):
            raise DecodeError("truncated message")
        chunk = self.data[self.pos:self.pos + n]
        self.pos += n
        return chunk

    def u8(self):
        return self.take(1)[0]

    def varint(self):
        shift, value = 0, 0
        while True:
            b = self.u8()
            value |= (b & 0x7F) << shift
            if not b & 0x80:
                return value
            shift += 7
            if shift > 63:
                raise DecodeError("varint too long")

    def f64(self):
        return struct.unpack("<d", self.take(8))[0]

    def string(self):
        return self.take(self.varint()).decode("utf-8")

    def f64s(self, n):
        return [self.f64() for _ in range(n)]

    def option(self, read):
        tag = self.u8()
        if tag == 0:
            return None
        if tag == 1:
            return read()
        raise DecodeError("bad option tag %d" % tag)

    def enum(self, names):
        index = self.varint()
        if index >= len(names):
            raise DecodeError("bad enum index %d" % index)
        return names[index]


def state_sample(r):
    return {
        "robot": r.string(), "run_id": r.varint(), "k": r.varint(), "t_s": r.f64(),
        "q_rad": r.f64s(2), "qdot_rad_s": r.f64s(2), "tau_applied_prev_nm": r.f64s(2),
        "bound_controller": r.varint(), "send_time_ns": r.varint(),
    }


def command(r):
    return {
        "robot": r.string(), "run_id": r.varint(), "controller_id": r.varint(),
        "k": r.varint(), "computed_from_k": r.varint(),
        "torque_nm": r.option(lambda: r.f64s(2)), "state_send_time_ns": r.varint(),
        "recv_time_ns": r.varint(), "send_time_ns": r.varint(),
    }


def controller_telemetry(r):
    return {
        "robot": r.string(), "run_id": r.varint(), "controller_id": r.varint(),
        "k": r.varint(), "t_s": r.f64(), "q_ref_rad": r.f64s(2),
        "qdot_ref_rad_s": r.f64s(2), "e_rad": r.f64s(2), "edot_rad_s": r.f64s(2), "s": r.f64s(2),
        "eta": r.f64(), "b_hat": r.option(lambda: r.f64s(3)), "zeta": r.option(lambda: r.f64s(2)),
        "tau_sa_nm": r.f64s(2), "delta_u_nm": r.option(lambda: r.f64s(2)), "tau_cmd_nm": r.f64s(2),
        "compute_time_ns": r.varint(), "states_missed": r.varint(),
        "states_rejected": r.varint(), "state_queue_drops": r.varint(),
        "signals": [{"name": r.string(), "value": r.f64()} for _ in range(r.varint())],
    }


def plant_telemetry(r):
    msg = {
        "robot": r.string(), "run_id": r.varint(), "k": r.varint(), "t_s": r.f64(),
        "tau_cmd_nm": r.f64s(2),
        "tau_applied_nm": r.f64s(2), "command_from_k": r.option(r.varint),
        "watchdog": r.enum(["Ok", "Tripped"]), "rtt_us": r.option(r.f64),
        "one_way_state_us": r.option(r.f64), "one_way_cmd_us": r.option(r.f64),
        "clock_offset_us": r.option(r.f64), "period_lateness_us": r.option(r.f64),
        "deadline_misses": r.varint(), "late_commands": r.varint(), "timeouts": r.varint(),
        "watchdog_trips": r.varint(),
    }
    names = ["malformed", "wrong_version", "wrong_robot", "non_finite", "implausible", "stale",
             "future", "foreign_controller", "wrong_run"]
    msg["rejected"] = {name: r.varint() for name in names}
    msg["bound_controller"] = r.varint()
    msg["commands_missed"] = r.varint()
    msg["command_queue_drops"] = r.varint()
    msg["rtt_summary"] = r.option(lambda: {
        "count": r.varint(), "p50_us": r.f64(), "p90_us": r.f64(), "p99_us": r.f64(), "max_us": r.f64(),
    })
    return msg


def scenario_info(r):
    return {
        "duration_s": r.f64(), "control_period_s": r.f64(), "substeps": r.varint(),
        "torque_limit_nm": r.option(r.f64), "q0_rad": r.f64s(2), "qdot0_rad_s": r.f64s(2),
        "mode": r.enum(["Lockstep", "RealTime"]), "details_json": r.string(),
        "scenario_toml": r.string(),
    }


def run_info(r):
    return {
        "protocol_version": r.u8(), "robot": r.string(),
        "agent": r.enum(["Plant", "Controller", "Dashboard"]), "run_id": r.varint(),
        "instance_id": r.varint(),
        "scenario": r.option(lambda: scenario_info(r)), "controller": r.option(r.string),
        "parameters_toml": r.string(), "started_time_ns": r.varint(), "software_version": r.string(),
    }


KINDS = {
    1: ("StateSample", state_sample),
    2: ("Command", command),
    3: ("ControllerTelemetry", controller_telemetry),
    4: ("PlantTelemetry", plant_telemetry),
    5: ("RunInfo", run_info),
}


def decode(payload):
    """Returns (kind name, message dict); raises DecodeError on anything invalid."""
    if len(payload) < 4:
        raise DecodeError("shorter than the envelope")
    if payload[:2] != MAGIC:
        raise DecodeError("bad magic")
    if payload[2] != PROTOCOL_VERSION:
        raise DecodeError("protocol version %d, expected %d" % (payload[2], PROTOCOL_VERSION))
    if payload[3] not in KINDS:
        raise DecodeError("unknown kind %d" % payload[3])
    name, read = KINDS[payload[3]]
    r = Reader(payload[4:])
    msg = read(r)
    if r.pos != len(r.data):
        raise DecodeError("%d trailing bytes" % (len(r.data) - r.pos))
    return name, msg


if __name__ == "__main__":
    out = []
    for path in sys.argv[1:]:
        with open(path, "rb") as f:
            data = f.read()
        try:
            kind, msg = decode(data)
            out.append({"kind": kind, "message": msg})
        except DecodeError as e:
            out.append({"error": str(e)})
    print(json.dumps(out))
