"""Typed results: every kind's record survives result.json (write -> read -> equal, also read by its kind alone),
units written once."""

from __future__ import annotations

import json
import math

import pytest

from dataclasses import dataclass
from typing import ClassVar

from cargo_opt import read_result
from cargo_opt.report.jsonfile import json_safe
from cargo_opt.report.records import Envelope, RecordError, ResultRecord, quantity
from cargo_opt.report.markdown import Check

from records_fixtures import RECORDS


@pytest.mark.parametrize("name", sorted(RECORDS))
def test_a_record_reads_back_equal_to_what_was_written(name, tmp_path):
    record = RECORDS[name]()
    path = Envelope(record.KIND, record, (Check("a check", True, "detail"),), {"created": "now"}).write(
        tmp_path / "result.json")
    data = json.loads(path.read_text())
    assert set(data) == {"kind", "schema_version", "record", "checks", "provenance"}
    assert (data["kind"], data["schema_version"]) == (record.KIND, type(record).SCHEMA_VERSION)
    again = type(record).from_json(path)
    assert json_safe(again.to_json()) == json_safe(record.to_json())
    typed = read_result(path)  # the record type of the kind's registry entry, found from the file alone
    assert type(typed) is type(record) and json_safe(typed.to_json()) == json_safe(record.to_json())
    if not _has_nan(record.to_json()):
        assert again == record


def test_units_are_written_once_per_record_beside_its_fields():
    record = RECORDS["natural_frequency"]()
    data = record.to_json()
    assert data["units"]["rows"]["eq17"] == "Hz" and data["units"]["rows"]["payload_mass"] == "kg"
    assert all("units" not in row for row in data["rows"])


def test_a_result_of_another_kind_or_version_is_refused(tmp_path):
    record = RECORDS["natural_frequency"]()
    path = Envelope(record.KIND, record).write(tmp_path / "result.json")

    @dataclass(frozen=True)
    class Other(ResultRecord):
        KIND: ClassVar[str] = "other"
        speed: float = quantity("m/s")

    with pytest.raises(RecordError, match="not a 'other' one"):
        Other.from_json(path)
    data = json.loads(path.read_text())
    data["schema_version"] += 1
    with pytest.raises(RecordError, match="schema version"):
        type(record).from_json(data)


def _has_nan(value) -> bool:
    if isinstance(value, float):
        return math.isnan(value)
    if isinstance(value, dict):
        return any(_has_nan(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_nan(v) for v in value)
    return False
