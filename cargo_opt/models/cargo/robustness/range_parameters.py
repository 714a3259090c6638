"""The parameters whose ranges a gait's robustness record holds, by name: record keys and units.

The range search (:mod:`~cargo_opt.models.cargo.robustness.ranges`), the
design kinds' ``robustness:`` keys, their trade-offs and the pages name
the ranges from here, a module without numerics, so that validating a
problem imports no continuation.
"""

from __future__ import annotations

#: The parameters whose ranges the record holds: record key and unit (the search interval is the range search's).
RANGES = {
    "friction_coefficient": ("friction_range", "-"),
    "payload_mass": ("payload_range", "kg"),
    "ground_slope": ("slope_range", "rad"),
}
#: Each range's unit as result.json writes it ("" for a ratio), by record key.
RANGE_UNITS = {key: "" if unit == "-" else unit for key, unit in RANGES.values()}
#: The parameter each range continues, by record key.
RANGE_PARAMETERS = {key: name for name, (key, _) in RANGES.items()}
