"""The Python codec (python/slidewire/wire.py) against the protocol's test vectors
(protocol/vectors/v5.json), which the Rust codec is checked against too
(protocol/tests/vectors.rs runs this file).

Standard library only, and the codec is loaded from its file, not from an installed package:
``python3 test_wire.py`` works on a machine without the package (pytest collects it too).
"""

import json
import math
import os
import tempfile
import importlib.util
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
_spec = importlib.util.spec_from_file_location(
    "slidewire_wire", os.path.join(HERE, "..", "slidewire", "wire.py"))
wire = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(wire)
with open(os.path.join(HERE, "..", "..", "protocol", "vectors", "v5.json")) as f:
    VECTORS = json.load(f)


def same(a, b):
    """Equal as decoded values: floats by their bits (0.0 and -0.0 differ, NaN equals NaN)."""
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, (int, float)) and isinstance(b, (int, float)) and (
            math.copysign(1.0, a) == math.copysign(1.0, b) and (a == b or a != a and b != b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(map(same, a, b))
    return a == b


class Vectors(unittest.TestCase):
    def test_the_file_is_this_version(self):
        self.assertEqual(VECTORS["protocol_version"], wire.PROTOCOL_VERSION)
        kinds = {v["kind"] for v in VECTORS["valid"]}
        self.assertEqual(kinds, {name for name, _ in wire.SCHEMAS.values()})

    def test_every_valid_vector_decodes_to_its_message(self):
        for v in VECTORS["valid"]:
            with self.subTest(v["name"]):
                kind, msg = wire.decode(bytes.fromhex(v["hex"]), expected=v["kind"])
                self.assertEqual(kind, v["kind"])
                self.assertTrue(same(msg, v["message"]), "%r\n!=\n%r" % (msg, v["message"]))

    def test_every_valid_message_encodes_to_its_vector(self):
        for v in VECTORS["valid"]:
            with self.subTest(v["name"]):
                self.assertEqual(wire.encode(v["kind"], v["message"]).hex(), v["hex"])

    def test_every_invalid_vector_is_refused_for_its_reason(self):
        for v in VECTORS["invalid"]:
            with self.subTest(v["name"]):
                with self.assertRaises(wire.DecodeError) as caught:
                    wire.decode(bytes.fromhex(v["hex"]), expected=v["expected"])
                self.assertEqual(caught.exception.reason, v["error"], str(caught.exception))

    def test_the_plant_telemetry_key_carries_its_run_end_too(self):
        end = next(v for v in VECTORS["valid"] if v["kind"] == "RunEnd")
        payload = bytes.fromhex(end["hex"])
        both = ("PlantTelemetry", "RunEnd")
        self.assertEqual(wire.decode(payload, expected=both)[0], "RunEnd")
        with self.assertRaises(wire.DecodeError) as caught:
            wire.decode(payload, expected="PlantTelemetry")
        self.assertEqual(caught.exception.reason, "wrong_kind")
        # A kind that does not exist is the caller's mistake, not a refusal of the bytes.
        with self.assertRaises(ValueError) as caught:
            wire.decode(payload, expected="State")
        self.assertNotIsInstance(caught.exception, wire.DecodeError)

    def test_the_tool_writes_json_even_for_non_finite_fields(self):
        state = next(v for v in VECTORS["valid"] if v["kind"] == "StateSample")
        msg = dict(state["message"], q_rad=[float("nan"), float("-inf")])
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "state.bin")
            with open(path, "wb") as f:
                f.write(wire.encode("StateSample", msg))
            text = json.dumps(wire._json_safe(wire.main([path])), allow_nan=False)
        self.assertIn('"q_rad": ["NaN", "-inf"]', text)

    def test_the_encoder_refuses_what_no_receiver_decodes(self):
        msg = dict(VECTORS["valid"][0]["message"], robot="a" * 2000)
        with self.assertRaises(ValueError):
            wire.encode("StateSample", msg)
        with self.assertRaises(ValueError):
            wire.encode("StateSample", dict(VECTORS["valid"][0]["message"], k=1 << 64))
        with self.assertRaises(ValueError):
            wire.encode("StateSample", dict(VECTORS["valid"][0]["message"], k=-1))

    def test_every_auth_vector_is_the_tag_computed_here(self):
        self.assertGreaterEqual(len(VECTORS["auth"]), 3)
        for v in VECTORS["auth"]:
            with self.subTest(v["name"]):
                key, payload = bytes.fromhex(v["key"]), bytes.fromhex(v["payload"])
                tag = wire.auth_tag(key, v["key_expr"], payload)
                self.assertEqual(tag.hex(), v["tag"])
                self.assertTrue(wire.auth_verify(key, v["key_expr"], payload, tag))
                self.assertFalse(wire.auth_verify(key, v["key_expr"] + "x", payload, tag))
                self.assertFalse(wire.auth_verify(key, v["key_expr"], payload + b"\0", tag))
                self.assertFalse(wire.auth_verify(key, v["key_expr"], payload, None))

    def test_the_tool_prints_messages_and_refusals(self):
        with tempfile.TemporaryDirectory() as d:
            paths = []
            for v in (VECTORS["valid"][0], VECTORS["invalid"][0]):
                paths.append(os.path.join(d, v["name"]))
                with open(paths[-1], "wb") as f:
                    f.write(bytes.fromhex(v["hex"]))
            out = wire.main(paths)
        self.assertEqual(out[0]["kind"], VECTORS["valid"][0]["kind"])
        self.assertEqual(out[1]["reason"], VECTORS["invalid"][0]["error"])


if __name__ == "__main__":
    unittest.main()
