"""The samples of the ring as ctypes structures (docs/WIRE.md section 2).

They mirror shared-types/src/wire.rs field for field: ``#[repr(C)]``, explicit
padding, little-endian x86-64/aarch64 layout. iceoryx2 only compares a
payload's type name, size and alignment, so the field offsets are checked
here, at import, against :data:`LAYOUT` (which the tests compare with
docs/WIRE.md, which the Rust tests compare with wire.rs). A mismatch raises
:class:`LayoutError` before any port is opened.
"""

import ctypes

#: Largest plant order: vectors are ``[f64; MAX_ORDER]``, entries past n zero.
MAX_ORDER = 16
#: Bytes of the scenario name carried in a Hello.
HELLO_NAME_LEN = 48
#: "No step" in ``ctrl_prev`` / ``act_prev``.
NONE = (1 << 64) - 1


class Flags:
    """Bits of ``Header.flags`` (wire.rs ``flags``)."""

    END = 1 << 0
    ABORT = 1 << 1
    INTERRUPTED = 1 << 2
    ACTUATOR_ERROR = 1 << 3
    PING = 1 << 4
    SKIP_CTRL = 1 << 5
    SKIP_ACT = 1 << 6
    SKIPPED = 1 << 7
    FAULT_SHIFT = 8
    FAULT_MASK = 0xFF << 8

    @staticmethod
    def with_fault(flags, role):
        """``flags`` with the fault role (bits 8..15) set to ``role``."""
        return (flags & ~Flags.FAULT_MASK & 0xFFFFFFFF) | (int(role) << Flags.FAULT_SHIFT)

    @staticmethod
    def fault(flags):
        """The fault role number of an ABORT (0 if unset)."""
        return (flags & Flags.FAULT_MASK) >> Flags.FAULT_SHIFT


_u32 = ctypes.c_uint32
_i32 = ctypes.c_int32
_u64 = ctypes.c_uint64
_f64 = ctypes.c_double
_vec = _f64 * MAX_ORDER


class _Wire(ctypes.Structure):
    """A sample type of the ring: its iceoryx2 type name is its row of
    :data:`LAYOUT`, the one place the names are written. A subclass
    keeps the name of the ring type it derives from."""

    @classmethod
    def type_name(cls):
        row = next(c for c in cls.__mro__ if c.__name__ in LAYOUT)
        return LAYOUT[row.__name__][0]


class Stamps(_Wire):
    """CLOCK_MONOTONIC timestamps [ns] of one step around the ring (0 = unset)."""

    _fields_ = [
        ("plant_send_ns", _u64),
        ("ctrl_recv_ns", _u64),
        ("ctrl_send_ns", _u64),
        ("act_recv_ns", _u64),
        ("act_send_ns", _u64),
        ("plant_recv_ns", _u64),
        ("ctrl_compute_ns", _u64),
        ("act_compute_ns", _u64),
    ]


class Header(_Wire):
    """The common header of every data sample."""

    _fields_ = [
        ("k", _u64),
        ("t", _f64),
        ("flags", _u32),
        ("n", _u32),
        ("stamps", Stamps),
        ("ctrl_prev", _u64),
        ("act_prev", _u64),
    ]


class PlantSample(_Wire):
    """plant -> controller: k, t_k, sigma_k (1-based), x_k."""

    _fields_ = [
        ("header", Header),
        ("sigma", _u32),
        ("_pad", _u32),
        ("x", _vec),
    ]


class ControlSample(_Wire):
    """controller -> actuator and plant: v_k and the controller's record."""

    _fields_ = [
        ("header", Header),
        ("v", _f64),
        ("yd", _f64),
        ("iota", _f64),
        ("vbar", _f64),
        ("z", _vec),
        ("theta", _vec),
    ]


class ActuatorSample(_Wire):
    """actuator -> plant: u_k, varsigma_k, the v_k stepped on, cap hits."""

    _fields_ = [
        ("header", Header),
        ("u", _f64),
        ("varsigma", _f64),
        ("v", _f64),
        ("cap_hits", _u64),
    ]


class Hello(_Wire):
    """The start-up handshake message (layout and name stay v2)."""

    _fields_ = [
        ("protocol", _u32),
        ("role", _u32),
        ("fingerprint", _u64),
        ("seed", _u64),
        ("steps", _u64),
        ("pid", _u32),
        ("name_len", _u32),
        ("name", ctypes.c_uint8 * HELLO_NAME_LEN),
        ("fifo", _u32),
        ("priority", _i32),
        ("cpus", _u64),
        ("hygiene", _u32),
        ("_pad", _u32),
        ("timer_slack_ns", _u64),
        ("node_id", _u64 * 2),
        ("reserved", _u64 * 2),
    ]

    def scenario_name(self):
        """The scenario name carried (lossy if cut mid-character)."""
        n = min(self.name_len, HELLO_NAME_LEN)
        return bytes(self.name[:n]).decode("utf-8", "replace")

    def set_scenario_name(self, name):
        """Set the name, truncated to HELLO_NAME_LEN bytes."""
        b = name.encode("utf-8")[:HELLO_NAME_LEN]
        ctypes.memset(ctypes.addressof(self.name), 0, HELLO_NAME_LEN)
        ctypes.memmove(ctypes.addressof(self.name), b, len(b))
        self.name_len = len(b)


#: type -> (iceoryx2 type name, size, alignment, [(field, offset, type)]):
#: the table of docs/WIRE.md section 2, checked against the ctypes above at
#: import and against WIRE.md by tests/test_wire.py.
LAYOUT = {
    "Stamps": ("cosim::Stamps.v3", 64, 8, [
        ("plant_send_ns", 0, "u64"), ("ctrl_recv_ns", 8, "u64"),
        ("ctrl_send_ns", 16, "u64"), ("act_recv_ns", 24, "u64"),
        ("act_send_ns", 32, "u64"), ("plant_recv_ns", 40, "u64"),
        ("ctrl_compute_ns", 48, "u64"), ("act_compute_ns", 56, "u64"),
    ]),
    "Header": ("cosim::Header.v3", 104, 8, [
        ("k", 0, "u64"), ("t", 8, "f64"), ("flags", 16, "u32"), ("n", 20, "u32"),
        ("stamps", 24, "Stamps"), ("ctrl_prev", 88, "u64"), ("act_prev", 96, "u64"),
    ]),
    "PlantSample": ("cosim::PlantSample.v3", 240, 8, [
        ("header", 0, "Header"), ("sigma", 104, "u32"), ("_pad", 108, "u32"),
        ("x", 112, "[f64; 16]"),
    ]),
    "ControlSample": ("cosim::ControlSample.v3", 392, 8, [
        ("header", 0, "Header"), ("v", 104, "f64"), ("yd", 112, "f64"),
        ("iota", 120, "f64"), ("vbar", 128, "f64"), ("z", 136, "[f64; 16]"),
        ("theta", 264, "[f64; 16]"),
    ]),
    "ActuatorSample": ("cosim::ActuatorSample.v3", 136, 8, [
        ("header", 0, "Header"), ("u", 104, "f64"), ("varsigma", 112, "f64"),
        ("v", 120, "f64"), ("cap_hits", 128, "u64"),
    ]),
    "Hello": ("cosim::Hello.v2", 152, 8, [
        ("protocol", 0, "u32"), ("role", 4, "u32"), ("fingerprint", 8, "u64"),
        ("seed", 16, "u64"), ("steps", 24, "u64"), ("pid", 32, "u32"),
        ("name_len", 36, "u32"), ("name", 40, "[u8; 48]"), ("fifo", 88, "u32"),
        ("priority", 92, "i32"), ("cpus", 96, "u64"), ("hygiene", 104, "u32"),
        ("_pad", 108, "u32"), ("timer_slack_ns", 112, "u64"),
        ("node_id", 120, "[u64; 2]"), ("reserved", 136, "[u64; 2]"),
    ]),
}

TYPES = {
    "Stamps": Stamps,
    "Header": Header,
    "PlantSample": PlantSample,
    "ControlSample": ControlSample,
    "ActuatorSample": ActuatorSample,
    "Hello": Hello,
}


class LayoutError(Exception):
    """A ctypes structure does not have the layout of the table."""


_SCALARS = {
    ctypes.c_uint8: "u8",
    ctypes.c_uint32: "u32",
    ctypes.c_int32: "i32",
    ctypes.c_uint64: "u64",
    ctypes.c_double: "f64",
}


def type_string(ct):
    """The Rust spelling of a ctypes field type: u64, [f64; 16], Header."""
    if ct in _SCALARS:
        return _SCALARS[ct]
    if issubclass(ct, ctypes.Array):
        return f"[{type_string(ct._type_)}; {ct._length_}]"
    return ct.__name__


def check_layout():
    """Raise LayoutError unless every structure matches :data:`LAYOUT`."""
    for name, (tname, size, align, fields) in LAYOUT.items():
        t = TYPES[name]
        got = [(f, getattr(t, f).offset, type_string(ct)) for f, ct in t._fields_]
        if (t.type_name(), ctypes.sizeof(t), ctypes.alignment(t), got) != (
            tname, size, align, fields
        ):
            raise LayoutError(
                f"{name}: ctypes layout {t.type_name()} size {ctypes.sizeof(t)} "
                f"align {ctypes.alignment(t)} fields {got} differs from the "
                f"contract {tname} size {size} align {align} fields {fields}"
            )


check_layout()
