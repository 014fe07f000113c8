"""The ctypes structures, constants, flags, service names and iceoryx2
settings of cosim_client agree with docs/WIRE.md (which the Rust test
shared-types/tests/it/wire_doc.rs checks against wire.rs)."""

import ctypes
import unittest

from cosim_client import services as sv
from cosim_client import wire
from tests.wiredoc import doc, section, table


class LayoutAgreesWithWireMd(unittest.TestCase):
    def test_every_payload(self):
        text = doc()
        for name, t in wire.TYPES.items():
            heading = f"### `{name}`"
            info = table(text, heading, "type name")
            self.assertEqual(
                info,
                [[t.type_name(), str(ctypes.sizeof(t)), str(ctypes.alignment(t))]],
                name,
            )
            rows = [(int(r[0]), r[1], r[2]) for r in table(text, heading, "offset")]
            got = [(getattr(t, f).offset, f, wire.type_string(ct)) for f, ct in t._fields_]
            self.assertEqual(got, rows, name)
            # and the import-time table says the same
            self.assertEqual(wire.LAYOUT[name][3], [(f, o, ty) for o, f, ty in rows])

    def test_the_import_check_refuses_a_wrong_layout(self):
        saved = wire.LAYOUT["PlantSample"]
        try:
            tn, size, align, fields = saved
            wire.LAYOUT["PlantSample"] = (tn, size + 8, align, fields)
            with self.assertRaises(wire.LayoutError) as c:
                wire.check_layout()
            self.assertIn("PlantSample", str(c.exception))
            self.assertNotIn("\n", str(c.exception))
        finally:
            wire.LAYOUT["PlantSample"] = saved
        wire.check_layout()

    def test_constants_and_flags(self):
        text = doc()
        h = "## 3. Constants and flags"
        consts = {r[0]: int(r[1]) for r in table(text, h, "constant")}
        self.assertEqual(
            consts,
            {
                "PROTOCOL_VERSION": sv.PROTOCOL_VERSION,
                "MAX_ORDER": wire.MAX_ORDER,
                "HELLO_NAME_LEN": wire.HELLO_NAME_LEN,
                "NONE": wire.NONE,
            },
        )
        flags = [(r[0], 1 << int(r[1])) for r in table(text, h, "flag")]
        self.assertEqual(flags, [(n, getattr(wire.Flags, n)) for n, _ in flags])
        self.assertEqual(len(flags), 8)
        s = section(text, h)
        # "`FAULT` = 0xff00, the role number shifted left by 8"
        self.assertIn(f"`FAULT` = {wire.Flags.FAULT_MASK:#x}", s)
        self.assertIn(f"shifted left by {wire.Flags.FAULT_SHIFT}", s)

    def test_services(self):
        rows = table(doc(), "## 1. Services", "service")
        want = [(sv.HELLO, "Hello", sv.HELLO_MAX_SUBSCRIBERS)] + [
            (name, payload, sv.max_subscribers(name))
            for name, payload in (
                (sv.PLANT_STATE, "PlantSample"),
                (sv.CONTROL, "ControlSample"),
                (sv.ACTUATOR, "ActuatorSample"),
            )
        ]
        self.assertEqual([(r[0], r[1], int(r[4])) for r in rows], want)

    def test_settings(self):
        text = doc()
        rows = {r[0].replace("`", ""): r[1:] for r in table(text, "### 6.2 Data service settings", "setting")}
        self.assertEqual(rows["subscriber_max_buffer_size"], [str(sv.service_buffer("lockstep")), str(sv.service_buffer("realtime"))])
        self.assertEqual(
            rows["subscriber buffer_size, controller and actuator"],
            [str(sv.buffer_size("lockstep", sv.Role.CTRL)), str(sv.buffer_size("realtime", sv.Role.CTRL))],
        )
        self.assertEqual(
            rows["subscriber buffer_size, plant-proc"],
            [str(sv.buffer_size("lockstep", sv.Role.PLANT)), str(sv.buffer_size("realtime", sv.Role.PLANT))],
        )
        self.assertEqual(rows["max_nodes"], [str(sv.MAX_NODES)] * 2)
        self.assertEqual(rows["enable_safe_overflow"], ["true", "true"])
        hello = {r[0].replace("`", ""): r[1] for r in table(text, "## 4. The handshake and the fingerprint", "setting")}
        self.assertEqual(hello["history_size"], str(sv.HELLO_HISTORY))
        self.assertEqual(hello["subscriber_max_buffer_size"], str(sv.HELLO_BUFFER))
        self.assertEqual(hello["max_publishers"], str(sv.HELLO_MAX_PUBLISHERS))
        self.assertEqual(hello["max_subscribers"], str(sv.HELLO_MAX_SUBSCRIBERS))
        dom = table(text, "### 6.1 Finding the domain", "setting")
        self.assertEqual(dom[0][1], sv.DOMAIN_PREFIX + "<domain>_")

    def test_hello_name(self):
        h = wire.Hello()
        h.set_scenario_name("example2")
        self.assertEqual(h.scenario_name(), "example2")
        h.set_scenario_name("x" * 100)
        self.assertEqual(h.name_len, wire.HELLO_NAME_LEN)
        self.assertEqual(h.scenario_name(), "x" * wire.HELLO_NAME_LEN)

    def test_fault_bits(self):
        fl = wire.Flags.with_fault(wire.Flags.END | wire.Flags.ABORT, sv.Role.ACTUATOR)
        self.assertEqual(fl, 0x303)
        self.assertEqual(wire.Flags.fault(fl), 3)
        self.assertEqual(wire.Flags.fault(wire.Flags.with_fault(fl, sv.Role.CTRL)), 2)


if __name__ == "__main__":
    unittest.main()
