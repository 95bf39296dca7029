"""A dependency-free codec of the slidewire wire protocol, version 5 (protocol/PROTOCOL.md).

Written from PROTOCOL.md: every message is a table of fields (``SCHEMAS`` below, the same tables
as the spec's), and one generic reader and one generic writer walk them. The suite checks both
against the test vectors of ``protocol/vectors/v5.json``, which the Rust codec checks too
(``python/tests/test_wire.py``, run by ``protocol/tests/vectors.rs``). The Python controller agent
(``slidewire.controller``) speaks the protocol through this module.

Standard library only: the file works on its own, copied anywhere (``import wire``), as well as
installed with the package.

Usage as a library:

    from slidewire.wire import decode, encode
    kind, message = decode(payload_bytes)       # message is a dict
    payload = encode("Command", message)        # the one canonical encoding
    attachment = auth_tag(key, "slidewire/arm1/cmd", payload)   # where the robot has a key

Usage as a tool: ``python3 -m slidewire.wire FILE...`` (or ``python3 wire.py FILE...``) prints each file's message as JSON.
"""

import functools
import hashlib
import hmac  # compare_digest: constant-time comparison of tags
import json
import math
import struct
import sys

MAGIC = b"SW"
PROTOCOL_VERSION = 5
HEADER_LEN = 4
# Longest payload a receiver decodes, envelope included (PROTOCOL.md, "Limits").
MAX_LOOP_MESSAGE_LEN = 1024
MAX_RUN_INFO_LEN = (16 << 20) + (1 << 20)

# Field types, as PROTOCOL.md's "Body encoding" table names them.
U8, U32, U64, F64, BOOL, STRING = "u8", "u32", "u64", "f64", "bool", "String"


def array(item, n):
    return ("array", item, n)


def option(item):
    return ("option", item)


def enum(*names):
    return ("enum", names)


def struct_of(*fields):
    return ("struct", fields)


def vec(item):
    return ("vec", item)


WATCHDOG = enum("Ok", "Tripped")
REJECT_COUNTS = struct_of(*[(n, U64) for n in (
    "malformed", "wrong_version", "wrong_robot", "non_finite", "implausible", "stale",
    "future", "foreign_controller", "wrong_run", "unauthenticated")])
DELAY_SUMMARY = struct_of(
    ("count", U64), ("p50_us", F64), ("p90_us", F64), ("p99_us", F64), ("max_us", F64))
SCENARIO_INFO = struct_of(
    ("duration_s", F64), ("control_period_s", F64), ("substeps", U32),
    ("torque_limit_nm", option(F64)), ("q0_rad", array(F64, 2)), ("qdot0_rad_s", array(F64, 2)),
    ("mode", enum("Lockstep", "RealTime")), ("details_json", STRING), ("scenario_toml", STRING))

# kind byte -> (name, fields), in wire order.
SCHEMAS = {
    1: ("StateSample", struct_of(
        ("robot", STRING), ("run_id", U64), ("k", U64), ("t_s", F64), ("q_rad", array(F64, 2)),
        ("qdot_rad_s", array(F64, 2)), ("tau_applied_prev_nm", array(F64, 2)),
        ("bound_controller", U64), ("send_time_ns", U64))),
    2: ("Command", struct_of(
        ("robot", STRING), ("run_id", U64), ("controller_id", U64), ("k", U64),
        ("computed_from_k", U64), ("torque_nm", option(array(F64, 2))),
        ("state_send_time_ns", U64), ("recv_time_ns", U64), ("send_time_ns", U64))),
    3: ("ControllerTelemetry", struct_of(
        ("robot", STRING), ("run_id", U64), ("controller_id", U64), ("k", U64), ("t_s", F64),
        ("q_ref_rad", array(F64, 2)), ("qdot_ref_rad_s", array(F64, 2)), ("e_rad", array(F64, 2)),
        ("edot_rad_s", array(F64, 2)), ("s", array(F64, 2)), ("eta", F64),
        ("b_hat", option(array(F64, 3))), ("zeta", option(array(F64, 2))),
        ("tau_sa_nm", array(F64, 2)), ("delta_u_nm", option(array(F64, 2))),
        ("tau_cmd_nm", array(F64, 2)), ("compute_time_ns", U64), ("states_missed", U64),
        ("states_rejected", U64), ("state_queue_drops", U64),
        ("signals", vec(struct_of(("name", STRING), ("value", F64)))))),
    4: ("PlantTelemetry", struct_of(
        ("robot", STRING), ("run_id", U64), ("k", U64), ("t_s", F64),
        ("tau_cmd_nm", array(F64, 2)), ("tau_applied_nm", array(F64, 2)),
        ("command_from_k", option(U64)), ("watchdog", WATCHDOG), ("rtt_us", option(F64)),
        ("one_way_state_us", option(F64)), ("one_way_cmd_us", option(F64)),
        ("clock_offset_us", option(F64)), ("period_lateness_us", option(F64)),
        ("deadline_misses", U64), ("late_commands", U64), ("timeouts", U64),
        ("watchdog_trips", U64), ("rejected", REJECT_COUNTS), ("bound_controller", U64),
        ("commands_missed", U64), ("command_queue_drops", U64),
        ("rtt_summary", option(DELAY_SUMMARY)))),
    5: ("RunInfo", struct_of(
        ("protocol_version", U8), ("robot", STRING),
        ("agent", enum("Plant", "Controller", "Dashboard")), ("run_id", U64),
        ("instance_id", U64), ("scenario", option(SCENARIO_INFO)), ("controller", option(STRING)),
        ("parameters_toml", STRING), ("started_time_ns", U64), ("software_version", STRING))),
    6: ("RunEnd", struct_of(
        ("robot", STRING), ("run_id", U64), ("states", U64), ("samples", U64),
        ("reason", enum("Completed", "Interrupted", "Failed")))),
}
KIND_BYTES = {name: byte for byte, (name, _) in SCHEMAS.items()}
# Bits of each integer width; varints of a width take at most ceil(bits / 7) bytes.
WIDTH = {U32: 32, U64: 64}
# Lengths of strings and sequences are u64 varints (Rust's usize on 64-bit hosts).
LENGTH = U64


class DecodeError(ValueError):
    """Bytes that are not a valid message. ``reason`` names the refusal as the test vectors do:
    too_short, bad_magic, version_mismatch, unknown_kind, wrong_kind, too_long, malformed,
    trailing_bytes, non_canonical."""

    def __init__(self, reason, detail):
        super().__init__("%s: %s" % (reason, detail))
        self.reason = reason


class Reader:
    def __init__(self, data):
        self.data = data
        self.pos = 0
        self.overlong = False

    def take(self, n):
        if n > len(self.data) - self.pos:
            raise DecodeError("malformed", "truncated at byte %d" % self.pos)
        chunk = self.data[self.pos:self.pos + n]
        self.pos += n
        return chunk

    def varint(self, width):
        """Unsigned LEB128 of at most ceil(width / 7) bytes; the last byte may only carry the
        bits the width has left (a u64's tenth byte is 0 or 1). An overlong form (a last byte 0
        after others) decodes but is not canonical."""
        bits = WIDTH[width]
        most = -(-bits // 7)
        value = 0
        for i in range(most):
            b = self.take(1)[0]
            value |= (b & 0x7F) << (7 * i)
            if not b & 0x80:
                if i == most - 1 and b >> (bits - 7 * i):
                    raise DecodeError("malformed", "varint overflows a %s" % width)
                if i > 0 and b == 0:
                    self.overlong = True
                return value
        raise DecodeError("malformed", "varint longer than a %s" % width)

    def read(self, t):
        if t == U8:
            return self.take(1)[0]
        if t in WIDTH:
            return self.varint(t)
        if t == F64:
            return struct.unpack("<d", self.take(8))[0]
        if t == BOOL:
            b = self.take(1)[0]
            if b > 1:
                raise DecodeError("malformed", "bool byte %d" % b)
            return b == 1
        if t == STRING:
            raw = self.take(self.varint(LENGTH))
            try:
                return raw.decode("utf-8")
            except UnicodeDecodeError as e:
                raise DecodeError("malformed", "string not UTF-8 (%s)" % e) from None
        tag = t[0]
        if tag == "array":
            return [self.read(t[1]) for _ in range(t[2])]
        if tag == "option":
            b = self.take(1)[0]
            if b == 0:
                return None
            if b == 1:
                return self.read(t[1])
            raise DecodeError("malformed", "option tag %d" % b)
        if tag == "enum":
            index = self.varint(U32)
            if index >= len(t[1]):
                raise DecodeError("malformed", "enum index %d of %d" % (index, len(t[1])))
            return t[1][index]
        if tag == "struct":
            return {name: self.read(ft) for name, ft in t[1]}
        if tag == "vec":
            return [self.read(t[1]) for _ in range(self.varint(LENGTH))]
        raise AssertionError("unknown type %r" % (t,))


class Writer:
    def __init__(self):
        self.out = bytearray()

    def varint(self, value, width):
        if not isinstance(value, int) or isinstance(value, bool) or not 0 <= value < 1 << WIDTH[width]:
            raise ValueError("%r is not a %s" % (value, width))
        while True:
            b = value & 0x7F
            value >>= 7
            if value:
                self.out.append(b | 0x80)
            else:
                self.out.append(b)
                return

    def write(self, t, v):
        if t == U8:
            if not isinstance(v, int) or not 0 <= v <= 255:
                raise ValueError("%r is not a u8" % (v,))
            self.out.append(v)
        elif t in WIDTH:
            self.varint(v, t)
        elif t == F64:
            self.out += struct.pack("<d", float(v))
        elif t == BOOL:
            self.out.append(1 if v else 0)
        elif t == STRING:
            raw = v.encode("utf-8")
            self.varint(len(raw), LENGTH)
            self.out += raw
        elif t[0] == "array":
            if len(v) != t[2]:
                raise ValueError("%d values for an array of %d" % (len(v), t[2]))
            for x in v:
                self.write(t[1], x)
        elif t[0] == "option":
            if v is None:
                self.out.append(0)
            else:
                self.out.append(1)
                self.write(t[1], v)
        elif t[0] == "enum":
            self.varint(t[1].index(v), U32)
        elif t[0] == "struct":
            missing = [name for name, _ in t[1] if name not in v]
            if missing:
                raise ValueError("missing fields %s" % ", ".join(missing))
            for name, ft in t[1]:
                self.write(ft, v[name])
        elif t[0] == "vec":
            self.varint(len(v), LENGTH)
            for x in v:
                self.write(t[1], x)
        else:
            raise AssertionError("unknown type %r" % (t,))


def max_len(kind_byte):
    return MAX_RUN_INFO_LEN if kind_byte == KIND_BYTES["RunInfo"] else MAX_LOOP_MESSAGE_LEN


def decode(payload, expected=None):
    """Returns (kind name, message dict); raises DecodeError on anything a slidewire agent
    refuses, in the order PROTOCOL.md gives. ``expected``: the kind the key carries, or the
    kinds (a tuple: ``…/telemetry/plant`` carries "PlantTelemetry" and "RunEnd"); a name that
    is no kind is a ValueError (a caller's mistake, not a refusal)."""
    if expected is not None:
        expected = (expected,) if isinstance(expected, str) else tuple(expected)
        unknown = [e for e in expected if e not in KIND_BYTES]
        if unknown:
            raise ValueError("expected=%r: no such message kind (the kinds: %s)"
                             % (unknown, ", ".join(KIND_BYTES)))
    payload = bytes(payload)
    if len(payload) < HEADER_LEN:
        raise DecodeError("too_short", "%d bytes, the envelope alone is %d" % (len(payload), HEADER_LEN))
    if payload[:2] != MAGIC:
        raise DecodeError("bad_magic", payload[:2].hex())
    if payload[2] != PROTOCOL_VERSION:
        raise DecodeError("version_mismatch",
                          "protocol version %d, expected %d" % (payload[2], PROTOCOL_VERSION))
    if payload[3] not in SCHEMAS:
        raise DecodeError("unknown_kind", "kind %d" % payload[3])
    name, schema = SCHEMAS[payload[3]]
    if expected is not None and name not in expected:
        raise DecodeError("wrong_kind", "expected %s, got %s" % (" or ".join(expected), name))
    if len(payload) > max_len(payload[3]):
        raise DecodeError("too_long", "%d bytes, at most %d" % (len(payload), max_len(payload[3])))
    r = Reader(payload[HEADER_LEN:])
    msg = r.read(schema)
    if r.pos != len(r.data):
        raise DecodeError("trailing_bytes", "%d bytes after the body" % (len(r.data) - r.pos))
    if r.overlong:
        raise DecodeError("non_canonical", "an overlong varint")
    return name, msg


def encode(kind, message):
    """The one canonical encoding of ``message`` (a dict shaped as ``decode`` returns) as a
    message of ``kind`` (its name, e.g. "Command"), envelope included."""
    byte = KIND_BYTES[kind]
    w = Writer()
    w.out += MAGIC + bytes([PROTOCOL_VERSION, byte])
    w.write(SCHEMAS[byte][1], message)
    if len(w.out) > max_len(byte):
        raise ValueError("%d bytes, longer than the %d a receiver decodes" % (len(w.out), max_len(byte)))
    return bytes(w.out)


# End-to-end authentication (PROTOCOL.md, "Authentication"): the zenoh attachment of a message.
AUTH_DOMAIN = b"slidewire-auth-v1"
AUTH_TAG_LEN = 32


def auth_tag(key, key_expr, payload):
    """The tag (keyed BLAKE2b-256) a holder of the robot's 32-byte ``key`` attaches to
    ``payload`` published on ``key_expr``."""
    if len(key) != 32:
        raise ValueError("an authentication key has 32 bytes, not %d" % len(key))
    keyed = _keyed(bytes(key), key_expr).copy()
    keyed.update(bytes(payload))
    return keyed.digest()


@functools.lru_cache(maxsize=64)
def _keyed(key, key_expr):
    """The MAC of ``key_expr``'s messages before any payload: its key derived once per key
    expression (a controller tags on two or three), as the Rust ``Sealer`` does. The cache
    holds up to 64 of them (and so the robot's key) for the life of the process:
    ``_keyed.cache_clear()`` drops them, after a key is rotated say."""
    derived = hashlib.blake2b(AUTH_DOMAIN + b"\0" + key_expr.encode(), key=key,
                              digest_size=32).digest()
    return hashlib.blake2b(key=derived, digest_size=32)


def auth_verify(key, key_expr, payload, tag):
    """Whether ``tag`` (the attachment, or None) authenticates ``payload`` on ``key_expr``."""
    return tag is not None and len(tag) == AUTH_TAG_LEN and hmac.compare_digest(
        auth_tag(key, key_expr, payload), bytes(tag))


def main(paths):
    """The tool: each file's message (or why it is refused), as a JSON list."""
    out = []
    for path in paths:
        with open(path, "rb") as f:
            data = f.read()
        try:
            kind, msg = decode(data)
            out.append({"kind": kind, "message": msg})
        except DecodeError as e:
            out.append({"error": str(e), "reason": e.reason})
    return out


def _json_safe(value):
    """``value`` with every non-finite float written as a string ("NaN", "inf", "-inf"):
    every f64 bit pattern decodes, and JSON has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value).replace("nan", "NaN")
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


if __name__ == "__main__":
    results = main(sys.argv[1:])
    print(json.dumps(_json_safe(results), allow_nan=False))
    # Non-zero when any file was refused.
    sys.exit(1 if any("error" in r for r in results) else 0)
