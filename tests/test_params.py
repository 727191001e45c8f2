"""SparkleParams, the parameter table and value parsing."""
import dataclasses
import math

import pytest

from usdsparkle.core.params import PARAMETERS, SPEC_BY_FIELD, SPEC_BY_NAME, SparkleParams, parse_value


def test_defaults_are_the_paper_table_one():
    p = SparkleParams()
    assert (p.scale, p.view_influence, p.jitter, p.noise_density) == (75, 8, 100, 7.5)
    assert (p.roughness_x, p.roughness_y, p.specular, p.peak) == (0.5, 0.5, 0.045, 20)
    assert (p.falloff, p.size, p.color, p.intensity) == (1, 1, (1, 1, 1), 1)
    assert (p.seed_count, p.grid_count, p.seed, p.space, p.method) == (3, 3, 0, "object", "multigrid")
    # Not the paper's: footprint-aware filtering is the best of the quality modes on the
    # error-vs-time front (docs/quality.md); quality paper is the paper's method exactly.
    assert p.quality == "footprint"
    assert math.isclose(p.tau, 75 ** 2 / 75000)


def test_params_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SparkleParams().scale = 3


@pytest.mark.parametrize("field,value", [
    ("scale", 0), ("scale", -1), ("jitter", -0.1), ("noise_density", -1), ("roughness_x", 0),
    ("roughness_y", -1), ("size", 0), ("falloff", 0), ("intensity", -1), ("seed_count", 0),
    ("grid_count", 4), ("grid_count", 0), ("space", "screen"), ("method", "magic"),
    ("color", (1, -1, 1)), ("scale", float("nan")), ("scale", float("inf")),
    ("color_variation", 1.5), ("fade_distance", -2), ("seed_count", 2.5),
])
def test_range_checks_refuse(field, value):
    # The message names the schema input that is wrong.
    with pytest.raises(ValueError, match=rf"\b{SPEC_BY_FIELD[field].name}: "):
        SparkleParams(**{field: value})


def test_every_field_has_a_spec_and_schema_name():
    fields = [f.name for f in dataclasses.fields(SparkleParams)]
    assert fields == [p.field for p in PARAMETERS]
    assert len({p.name for p in PARAMETERS}) == len(PARAMETERS)


@pytest.mark.parametrize("name,text,expected", [
    ("scale", "80", 80.0), ("roughnessX", "0.3", 0.3), ("color", "1,0.9,0.8", (1.0, 0.9, 0.8)),
    ("seedCount", "6", 6), ("space", "world", "world"),
])
def test_parse_value(name, text, expected):
    assert parse_value(SPEC_BY_NAME[name], text) == expected


@pytest.mark.parametrize("name,text,why", [
    ("scale", "abc", "does not parse"), ("scale", "-3", "out of range"),
    ("color", "1,2", "3 components"), ("seedCount", "1.5", "does not parse"),
    ("method", "magic", "out of range"),
])
def test_parse_value_refuses(name, text, why):
    with pytest.raises(ValueError, match=why):
        parse_value(SPEC_BY_NAME[name], text)
