"""Parameters: the flat MAVLink table, TOML overrides, their errors, and the round trips."""

from __future__ import annotations

import dataclasses
import math
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from amsim import params as pm
from amsim.params import Params, ParamsError, dump_toml, flatten, kernel, load_toml, with_values

SETTINGS = settings(derandomize=True, deadline=None, max_examples=60)
TABLE = pm.param_table()
NAMES = [i.name for i in TABLE]
#: the sections the numba kernels are compiled against
KERNEL_SECTIONS = ("air", "ground", "water", "fly", "drive", "sail", "limits")


def _write(tmp_path, text, name="p.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------- the table


def test_mavlink_names_are_short_unique_and_well_formed():
    assert len(NAMES) == len(set(NAMES))
    for name in NAMES:
        assert len(name) <= 16, name
        assert re.fullmatch(r"[A-Z][A-Z0-9_]*", name), name


def test_every_field_is_in_the_table_with_unit_doc_and_a_valid_default():
    p = Params()
    fields = {(s, f.name) for s in pm.SECTIONS for f in dataclasses.fields(getattr(p, s))}
    assert fields == {(i.section, i.attr) for i in TABLE}
    assert {f.name for f in dataclasses.fields(Params)} == set(pm.SECTIONS)
    for i in TABLE:
        assert i.unit and i.doc, i.name
        assert i.min <= i.default <= i.max, i.name
        assert pm.info(i.name) == i


@pytest.mark.parametrize(("name", "value"), [
    # Table 2
    ("AIR_MASS", 3.9), ("AIR_IXX", 0.082), ("AIR_IYY", 0.082), ("AIR_IZZ", 0.140),
    ("AIR_ARM", 0.2), ("AIR_G", 9.8), ("AIR_B", 8.4e-4), ("AIR_D", 4.4e-5),
    ("GND_WHEEL_R", 0.12), ("GND_TRACK", 0.24), ("WTR_PUMP_BY", 0.12),
    ("WTR_X_UDOT", -2.45), ("WTR_Y_VDOT", -6.06), ("WTR_N_RDOT", -0.12),
    ("WTR_X_U", -5.7), ("WTR_Y_V", -4.3), ("WTR_N_R", -0.32), ("WTR_RHO", 1000.0),
    # Table 3
    ("FLY_KP_Z", 2.5), ("FLY_KP_ZD", 300.0), ("FLY_KP_X", 0.5), ("FLY_KP_XD", 0.102),
    ("FLY_KP_Y", 0.5), ("FLY_KP_YD", 0.102), ("FLY_KP_PHI", 5.15), ("FLY_KP_PHID", 1.6),
    ("FLY_KP_THE", 5.15), ("FLY_KP_THED", 1.6), ("FLY_KP_PSI", 2.0), ("FLY_KP_PSID", 1.0),
    ("DRV_KP_T", 2.0), ("DRV_KP_H", 1.0), ("SAIL_KP_T", 2.0), ("SAIL_KP_A", 1.0),
    ("SAIL_KP_H", 1.0), ("SAIL_KP_PSI", 1.0), ("SAIL_KP_PSID", 0.2),
    # Table 4
    ("LIM_THR_MAX", 47.04), ("LIM_MXY_MAX", 3.0), ("LIM_MZ_MAX", 3.0), ("LIM_XY_MAX", 10.0),
    ("LIM_ALT_MAX", 5.0), ("LIM_DRV_SPD", 2.0), ("GND_WHEEL_MAX", 26.0), ("LIM_SAIL_F", 2.0),
    ("LIM_SAIL_M", 0.9), ("LIM_SAIL_SPD", 2.0),
])
def test_defaults_are_the_papers(name, value):
    assert flatten(Params())[name] == value


@pytest.mark.parametrize("section", KERNEL_SECTIONS)
def test_kernel_tuple_mirrors_its_section(section):
    group = getattr(Params(), section)
    k = kernel(group)
    assert k._fields == tuple(f.name for f in dataclasses.fields(group))
    for f in k._fields:
        assert getattr(k, f) == getattr(group, f)
        assert type(getattr(k, f)) is float


# ---------------------------------------------------------------- flatten / with_values


def test_flatten_with_values_round_trip_default():
    p = Params()
    assert with_values(p, flatten(p)) == p
    assert with_values(p, {}) == p


def _in_range(info):
    if info.integer:
        return st.integers(int(info.min), int(info.max)).map(float)
    return st.floats(max(info.min, -1e6), min(info.max, 1e6), allow_nan=False)


changes = st.lists(st.sampled_from(TABLE), min_size=1, max_size=8, unique_by=lambda i: i.name
                   ).flatmap(lambda infos: st.fixed_dictionaries(
                       {i.name: _in_range(i) for i in infos}))


@SETTINGS
@given(changes)
def test_with_values_sets_exactly_the_values_given(values):
    base = Params()
    p = with_values(base, values)
    flat = flatten(p)
    for name, v in flatten(base).items():
        assert flat[name] == values.get(name, v)
    assert with_values(Params(), flat) == p
    assert flatten(base) == flatten(Params())  # base untouched


def test_params_are_frozen():
    p = Params()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.air.mass_kg = 1.0  # type: ignore[misc]


@pytest.mark.parametrize(("values", "match"), [
    ({"NOPE": 1.0}, "unknown parameter 'NOPE'"),
    ({"AIR_MASS": "heavy"}, r"AIR_MASS: 'heavy' is not a number"),
    ({"AIR_MASS": None}, r"AIR_MASS: None is not a number"),
    ({"AIR_MASS": math.nan}, r"AIR_MASS: nan is not finite"),
    ({"AIR_MASS": math.inf}, r"AIR_MASS: inf is not finite"),
    ({"AIR_MASS": 0.0}, r"AIR_MASS: 0 is outside 0\.1 \.\. 100 kg"),
    ({"AIR_MASS": 3.0, "FLY_KP_Z": -1.0}, r"FLY_KP_Z: -1 is outside"),
    ({"WTR_CA_MODEL": 0.5}, r"WTR_CA_MODEL: 0\.5 is not a whole number"),
    ({"WTR_CA_MODEL": 3.0}, r"WTR_CA_MODEL: 3 is outside 0 \.\. 2"),
])
def test_with_values_rejects(values, match):
    with pytest.raises(ParamsError, match=match):
        with_values(Params(), values)


@pytest.mark.parametrize("name", ["AIR_MASS", "FLY_KP_Z", "LIM_TILT_MAX"])
def test_range_bounds_are_inclusive(name):
    i = pm.info(name)
    for v in (i.min, i.max):
        if math.isfinite(v):
            assert flatten(with_values(Params(), {name: v}))[name] == v


# ---------------------------------------------------------------- TOML


def test_load_toml_sections(tmp_path):
    path = _write(tmp_path, "[fly]\nK_pz = 3.0\nK_pX = 1\n\n[air]\nmass_kg = 4.1\n")
    p = load_toml(path)
    assert p.fly.K_pz == 3.0 and p.fly.K_pX == 1.0 and type(p.fly.K_pX) is float
    assert p.air.mass_kg == 4.1
    assert dataclasses.replace(p, fly=Params().fly, air=Params().air) == Params()


def test_load_toml_flat_params_table(tmp_path):
    path = _write(tmp_path, "[params]\nFLY_KP_Z = 3.0\nWTR_X_U = -6.5\n")
    p = load_toml(path)
    assert p.fly.K_pz == 3.0 and p.water.X_u_kg_s == -6.5


def test_load_toml_mixed_and_base(tmp_path):
    base = with_values(Params(), {"AIR_IZZ": 0.2})
    path = _write(tmp_path, "[params]\nFLY_KP_Z = 3.0\n[ground]\ntrack_m = 0.3\n")
    p = load_toml(path, base)
    assert (p.fly.K_pz, p.ground.track_m, p.air.Izz_kg_m2) == (3.0, 0.3, 0.2)


def test_load_toml_empty_file_is_the_default(tmp_path):
    assert load_toml(_write(tmp_path, "")) == Params()


@pytest.mark.parametrize(("text", "key"), [
    ("[flying]\nK_pz = 3.0\n", r"\[flying\]: unknown section"),
    ("[fly]\nK_pzz = 3.0\n", r"\[fly\] K_pzz: unknown parameter"),
    ("[fly]\nmass_kg = 3.0\n", r"\[fly\] mass_kg: unknown parameter"),
    ("[params]\nFLY_KP_ZZ = 3.0\n", r"\[params\] FLY_KP_ZZ: unknown parameter"),
    ('[fly]\nK_pz = "fast"\n', r"K_pz.*'fast' is not a number"),
    ('[fly]\nK_pz = "3.0"\n', r"K_pz.*'3\.0' is not a number"),
    ("[fly]\nK_pz = true\n", r"K_pz.*True is not a number"),
    ("[fly]\nK_pz = [1.0]\n", r"K_pz.*is not a number"),
    ('[params]\nFLY_KP_Z = "3"\n', r"FLY_KP_Z.*'3' is not a number"),
    ("[fly]\nK_pz = nan\n", r"(K_pz|FLY_KP_Z).*not finite"),
    ("[fly]\nK_pz = -1.0\n", r"(K_pz|FLY_KP_Z).*-1 is outside 0 \.\. 1000"),
    ("[params]\nAIR_MASS = 1000.0\n", r"AIR_MASS.*1000 is outside 0\.1 \.\. 100 kg"),
    ("mass_kg = 3.0\n", r"\[mass_kg\] must be a table"),
    ("[fly]\nK_pz = \n", r"not valid TOML"),
    ("[fly\nK_pz = 1\n", r"not valid TOML"),
])
def test_load_toml_errors_name_the_file_and_key(tmp_path, text, key):
    path = _write(tmp_path, text, name="bad-params.toml")
    with pytest.raises(ParamsError, match=re.escape(str(path)) + r": .*" + key):
        load_toml(path)


def test_load_toml_missing_file(tmp_path):
    path = tmp_path / "nowhere.toml"
    with pytest.raises(ParamsError, match=re.escape(str(path)) + r": cannot read"):
        load_toml(path)


def test_load_toml_applies_nothing_on_error(tmp_path):
    base = Params()
    path = _write(tmp_path, "[fly]\nK_pz = 3.0\nK_pX = -5.0\n")
    with pytest.raises(ParamsError):
        load_toml(path, base)
    assert base == Params()


def test_dump_load_round_trip_default(tmp_path):
    text = dump_toml(Params())
    assert text.count("\n") == len(NAMES) + 2
    assert load_toml(_write(tmp_path, text)) == Params()


@SETTINGS
@given(changes)
def test_dump_load_round_trip(tmp_path_factory, values):
    p = with_values(Params(), values)
    path = tmp_path_factory.mktemp("dump") / "p.toml"
    path.write_text(dump_toml(p), encoding="utf-8")
    back = load_toml(path)
    assert back == p
    assert flatten(back) == flatten(p)


def test_docs_parameters_md_is_the_generated_table():
    from pathlib import Path

    doc = Path(__file__).resolve().parent.parent / "docs" / "parameters.md"
    assert doc.read_text() == pm.parameters_markdown(), "regenerate docs/parameters.md (see " \
        "amsim.params.parameters_markdown)"
