"""The Python side of ``rk_driver.h``: the driver's status codes, its call structure, the layout check.

The status codes are read from the header itself (its ``enum rk_status``),
so that they are stated in one place. :class:`RkCall` mirrors the header's
``rk_call`` field for field; :func:`check_layout` compares the mirror with
the size and field offsets a loaded library exports (``rk_call_fields``,
``rk_call_size``), so that a mirror out of step with the C structure fails
at load time instead of corrupting memory.
"""

from __future__ import annotations

import ctypes
import re
from pathlib import Path

import numpy as np

#: The driver's sources, shipped as package data beside this module.
DRIVER_SOURCE = Path(__file__).with_name("rk_driver.c")
DRIVER_HEADER = Path(__file__).with_name("rk_driver.h")


def _status_codes(header: str) -> dict[str, int]:
    """The members of the header's ``enum rk_status`` and their values."""
    body = re.search(r"enum rk_status \{(.*?)\};", header, re.S)
    if body is None:
        raise RuntimeError(f"{DRIVER_HEADER} declares no enum rk_status")
    return {name: int(value) for name, value in re.findall(r"(\w+)\s*=\s*(-?\d+)", body.group(1))}


#: Status codes of ``rk_run`` by name (see rk_driver.h).
STATUS = _status_codes(DRIVER_HEADER.read_text())
REACHED, LOG_FULL = STATUS["REACHED"], STATUS["LOG_FULL"]
NO_OUTCOME, ZENO, MAX_EVENTS = STATUS["NO_OUTCOME"], STATUS["ZENO"], STATUS["MAX_EVENTS"]
#: Tries of one step (rejections, switch splits, corrections) after which a run stops with "no progress".
MAX_ATTEMPTS = 1000
#: What the failure codes mean, for messages.
FAILURES = {STATUS["STEP_TOO_SMALL"]: "step size too small",
            STATUS["TOO_MANY_STEPS"]: "more than max_num_steps steps",
            STATUS["NOT_FINITE"]: "right-hand side not finite",
            STATUS["NO_PROGRESS"]: f"no progress (a step tried {MAX_ATTEMPTS} times: rejections, switch splits)"}

DOUBLE_P = ctypes.POINTER(ctypes.c_double)
INT_P = ctypes.POINTER(ctypes.c_int)
_long = ctypes.c_long


class RkCall(ctypes.Structure):
    """Mirror of the driver's ``rk_call`` (field for field, checked by :func:`check_layout`)."""

    _fields_ = [
        ("p", DOUBLE_P), ("lattice", DOUBLE_P), ("output", ctypes.POINTER(ctypes.c_ubyte)), ("n_lattice", _long),
        ("out_t", DOUBLE_P), ("out_x", DOUBLE_P), ("out_q", DOUBLE_P), ("out_mode", INT_P), ("capacity", _long),
        ("rtol", ctypes.c_double), ("atol", ctypes.c_double), ("event_tol", ctypes.c_double),
        ("hmax", ctypes.c_double), ("eps", ctypes.c_double), ("outcome_tol", ctypes.c_double),
        ("t_final", ctypes.c_double), ("max_steps", _long), ("record_events", ctypes.c_int),
        ("max_events", _long), ("zeno_events", _long), ("zeno_window", ctypes.c_double), ("zeno_ring", DOUBLE_P),
        ("log_capacity", _long), ("n_log", _long), ("ev_t", DOUBLE_P), ("ev_x_before", DOUBLE_P),
        ("ev_x_after", DOUBLE_P), ("ev_q", DOUBLE_P), ("ev_guard", INT_P), ("ev_before", INT_P),
        ("ev_after", INT_P), ("ev_outcome", INT_P),
        ("started", ctypes.c_int), ("mode", ctypes.c_int), ("fire", ctypes.c_int), ("t", ctypes.c_double),
        ("y", DOUBLE_P), ("q_offset", DOUBLE_P), ("orient", DOUBLE_P), ("offset", DOUBLE_P),
        ("armed", INT_P), ("grazing", INT_P), ("two_sided", INT_P),
        ("next", _long), ("next_start_output", _long), ("n_out", _long), ("n_events", _long),
        ("t_end", ctypes.c_double), ("guard", ctypes.c_int),
        ("steps", _long), ("rejected", _long), ("rhs_evals", _long), ("guard_evals", _long),
        ("switch_evals", _long), ("splits", _long), ("kinks", _long),
    ]


class _Field(ctypes.Structure):
    """Mirror of ``rk_field``: one field's name and byte offset."""

    _fields_ = [("name", ctypes.c_char_p), ("offset", ctypes.c_size_t)]


def library_layout(library: ctypes.CDLL) -> tuple[int, list[tuple[str, int]]]:
    """(sizeof(rk_call), [(field, offset)]) as the loaded ``library`` was compiled."""
    count = ctypes.c_size_t.in_dll(library, "rk_call_field_count").value
    fields = (_Field * count).in_dll(library, "rk_call_fields")
    return ctypes.c_size_t.in_dll(library, "rk_call_size").value, [(f.name.decode(), f.offset) for f in fields]


def mirror_layout() -> tuple[int, list[tuple[str, int]]]:
    """(size, [(field, offset)]) of the ctypes mirror :class:`RkCall`."""
    return ctypes.sizeof(RkCall), [(name, getattr(RkCall, name).offset) for name, _ in RkCall._fields_]


def check_layout(library: ctypes.CDLL) -> None:
    """Raise RuntimeError naming the first difference between the library's ``rk_call`` and :class:`RkCall`."""
    (size, fields), (mirror_size, mirror) = library_layout(library), mirror_layout()
    for (name, offset), (mirror_name, mirror_offset) in zip(fields, mirror):
        if (name, offset) != (mirror_name, mirror_offset):
            raise RuntimeError(f"rk_call layout: the library has {name!r} at byte {offset}, the ctypes mirror "
                               f"{mirror_name!r} at byte {mirror_offset}")
    if size != mirror_size or len(fields) != len(mirror):
        raise RuntimeError(f"rk_call layout: the library's structure has {len(fields)} fields in {size} bytes, "
                           f"the ctypes mirror {len(mirror)} in {mirror_size}")


def pointer(array: np.ndarray, kind=DOUBLE_P):
    """A ctypes pointer to the data of a contiguous numpy array."""
    return array.ctypes.data_as(kind)
