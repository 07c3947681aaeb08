"""Scenario TOML files: the paper's file is the paper's scenario; bad keys are named."""

from __future__ import annotations

from pathlib import Path

import pytest

from swmr.errors import ParameterError
from swmr.maneuver import QuinticTrajectory, Scenario, SpeedProfile
from swmr.scenario_file import load_scenario

PAPER_TOML = Path(__file__).resolve().parents[1] / "scenarios" / "paper.toml"


def test_paper_toml_is_the_paper_scenario():
    assert load_scenario(PAPER_TOML) == Scenario.paper()


def _write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_unknown_key_names_key_and_line(tmp_path):
    path = _write(tmp_path, 'name = "x"\nduration_s = 1.0\n\n[terrain]\nkind = "flat"\nlevle = 0.0\n')
    with pytest.raises(ParameterError, match=r"s.toml:6: terrain.levle .* not a known key"):
        load_scenario(path)


def test_wrong_type_names_key_and_line(tmp_path):
    path = _write(tmp_path, 'name = "x"\nduration_s = "long"\n')
    with pytest.raises(ParameterError, match=r"s.toml:2: duration_s = 'long' must be a finite number"):
        load_scenario(path)


def test_robot_overrides_and_bad_robot_values(tmp_path):
    good = _write(tmp_path, '[robot.suspension]\nstiffness = 6e5\n')
    assert load_scenario(good).robot.suspension.stiffness == 6e5
    bad = _write(tmp_path, '[robot.suspension]\nstiffness = -6e5\n')
    with pytest.raises(ParameterError, match=r"s.toml:2: robot.suspension.stiffness = -600000.0 must be > 0"):
        load_scenario(bad)


def test_arm_trajectory_in_degrees(tmp_path):
    path = _write(tmp_path, '[[arms]]\nname = "armL"\ntimes_s = [0.0, 1.0]\npositions_deg = [[0, 0, 0], [90, 0, 0]]\n')
    sc = load_scenario(path)
    q, qd, qdd = sc.arm_trajectory("armL")(1.0)
    assert q[0] == pytest.approx(3.141592653589793 / 2, rel=1e-15)
    with pytest.raises(ParameterError, match=r"arms\[0\].name"):
        load_scenario(_write(tmp_path, '[[arms]]\nname = "armX"\ntimes_s = [0.0]\npositions_deg = [[0, 0, 0]]\n'))


def test_quintic_is_smooth_and_hits_waypoints():
    """Position, velocity and acceleration continuous; rest at waypoints; derivatives consistent."""
    traj = QuinticTrajectory((1.0, 2.0, 4.0), ((0.0,), (1.0,), (-0.5,)))
    for t, expected in ((1.0, 0.0), (2.0, 1.0), (4.0, -0.5)):
        q, qd, qdd = traj(t)
        assert q[0] == pytest.approx(expected, abs=1e-15)
        assert abs(qd[0]) < 1e-12 and abs(qdd[0]) < 1e-12
    h = 1e-6
    for t in (1.3, 2.7, 3.9):
        qp, qdp, _ = traj(t + h)
        qm, qdm, _ = traj(t - h)
        _, qd, qdd = traj(t)
        # central differences of a quintic: truncation ~h^2, round-off ~1e-16/h
        assert (qp - qm)[0] / (2 * h) == pytest.approx(qd[0], abs=1e-8)
        assert (qdp - qdm)[0] / (2 * h) == pytest.approx(qdd[0], abs=1e-7)


def test_speed_profile_position_is_the_integral_of_speed():
    sp = SpeedProfile(times=(1.0, 3.0), speeds=(2.0, 6.0))
    h = 1e-6
    for t in (0.5, 1.5, 2.2, 3.5):
        assert (sp(t + h)[0] - sp(t - h)[0]) / (2 * h) == pytest.approx(sp(t)[1], abs=1e-8)
        assert (sp(t + h)[1] - sp(t - h)[1]) / (2 * h) == pytest.approx(sp(t)[2], abs=1e-7)
    assert sp(3.0)[0] == pytest.approx(2.0 * 1.0 + 2.0 * 4.0, abs=1e-12)  # 1 s at 2 m/s, mean 4 m/s for 2 s


# --- hypothesis: any TOML document at random keys of a valid scenario -----------------------------

import datetime as _dt  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

PAPER_DOC = tomllib.loads(PAPER_TOML.read_text())
KNOWN_KEYS = sorted({
    "name", "duration_s", "dt_s", "output_dt_s", "prescribed_arms", "robot", "terrain", "speed", "keeper", "arms",
    "kind", "level", "right", "left", "blend", "start", "length", "bump_height", "y_min", "y_max", "file",
    "rise", "flat_end", "quintic_length", "wavelength", "times_s", "speeds_m_s", "start_x", "enabled",
    "speed_frequency", "positions_deg", "positions", "base", "wheel", "suspension", "tire", "gravity", "mass",
    "size", "inertia", "stiffness", "damping", "preload", "stroke", "link_masses", "link_lengths", "joint_types",
    "mount", "home", "joint_limits", "link_inertias",
})
keys = st.one_of(st.sampled_from(KNOWN_KEYS), st.from_regex(r"[a-z_]{1,6}", fullmatch=True))
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, -1.0, 0.005, 8.0, 1e-9, 1e300, "paper", "flat", "bump", "heightmap", "armL", "revolute"]),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=8),
    st.datetimes(timezones=st.one_of(st.none(), st.just(_dt.timezone.utc))),
    st.dates(),
    st.times(),
)
toml_values = st.recursive(
    scalars, lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=4)), max_leaves=12
)


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_value(key)


def _toml_value(value) -> str:
    """``value`` as an inline TOML value."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        # JSON's escapes are TOML's (\uXXXX, \n, \", \\); not its surrogate pairs, and TOML wants DEL escaped
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, (_dt.datetime, _dt.date, _dt.time)):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _toml_document(doc: dict) -> str:
    """``doc`` as TOML with [tables] and [[arrays of tables]] at the top level, inline below."""
    lines, blocks = [], []
    for key, value in doc.items():
        if isinstance(value, dict):
            blocks.append(f"[{_toml_key(key)}]\n" + "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in value.items()))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for item in value:
                blocks.append(f"[[{_toml_key(key)}]]\n" + "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in item.items()))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}\n")
    return "".join(lines) + "\n" + "\n".join(blocks)


@st.composite
def mutated_scenarios(draw):
    """The paper's scenario document with 1-3 values (anything TOML can hold) put at random keys,
    at any depth of its tables and arrays of tables."""
    doc = json.loads(json.dumps(PAPER_DOC))  # a deep copy (the paper's document holds no dates)
    for _ in range(draw(st.integers(1, 3))):
        table = doc
        while True:  # walk down through tables (and arrays of tables) for a while
            children = [k for k, v in table.items() if isinstance(v, (dict, list))] if isinstance(table, dict) else []
            if not children or draw(st.booleans()):
                break
            child = table[draw(st.sampled_from(children))]
            if isinstance(child, list):
                if not child or not all(isinstance(c, dict) for c in child):
                    break
                child = child[draw(st.integers(0, len(child) - 1))]
            table = child
        if isinstance(table, dict):
            table[draw(st.one_of(st.sampled_from(sorted(table)) if table else keys, keys))] = draw(toml_values)
    return doc


@pytest.mark.slow
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(doc=mutated_scenarios())
def test_any_toml_gives_a_scenario_or_an_error_naming_a_key(tmp_path, doc):
    """Random values of every TOML type at random keys: load_scenario returns a Scenario or raises a
    ParameterError naming the file (and a key, when the TOML is valid): never another exception."""
    text = _toml_document(doc)
    path = tmp_path / "s.toml"
    path.write_text(text, encoding="utf-8")
    try:
        tomllib.loads(text)
        valid = True
    except tomllib.TOMLDecodeError:  # e.g. a table given twice by the emitter: not what is tested
        valid = False
    try:
        sc = load_scenario(path)
    except ParameterError as err:
        message = str(err)
        if valid:
            assert re.match(r"^s\.toml(:\d+)?: [\w.\[\]-]+ = ", message) or message.startswith(str(path)), message
        else:
            assert message.startswith("s.toml: is not valid TOML"), message
    else:
        assert valid and isinstance(sc, Scenario)
