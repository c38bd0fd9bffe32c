"""Property test: mutated demonstration files never crash an importer or the command line.

Valid files of every importer (the planar published format, the published Sawyer format of the
pouring and biased-sampling domains, and ours) are made from the built-in synthetic
demonstrators, then mutated by hypothesis: a value replaced by any JSON value (huge integers,
NaN, infinities, strings, nested containers), a key or list element deleted, a value wrapped
in many lists, the text cut short or a byte changed. ``demos inspect`` on the mutated file must
either succeed or fail with exit code 2 and one ``error:`` line naming the file; the importer
itself may raise nothing but ``DemonstrationFormatError``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ipd_drake.cli as cli
from ipd_drake.lfd.demonstrations import DemonstrationFormatError
from ipd_drake.lfd.importers import load_demonstration_file

EXAMPLES = 200  # per importer
T0 = 1_700_000_000.0

LEAVES = st.one_of(
    st.none(), st.booleans(), st.integers(), st.integers(min_value=10**300, max_value=10**420),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=6),
    st.sampled_from([0, -1, 1e300, -1e300, 7, 2**63, "1"]))
JSON = st.recursive(LEAVES, lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(max_size=5), inner, max_size=3), max_leaves=8)
# Values that have broken importers before, drawn often: integers no float holds, NaN,
# infinities, absurd magnitudes, wrong types; DEEP is replaced by arrays nested 20 000 deep.
DEEP = "__deep__"
EXTREMES = st.sampled_from([10**401, -(10**401), 10**309, float("nan"), float("inf"),
                            float("-inf"), 1e300, -1e300, 0, -1, 99, True, None, "1", [], {},
                            [[1.0]], DEEP])
VALUES = st.one_of(EXTREMES, EXTREMES, JSON)


def _subsample(records: list, count: int = 12) -> list:
    """About ``count`` ticks spread over the whole demonstration (annotations kept)."""
    step = max(1, len(records) // count)
    return records[::step]


def _planar_file() -> tuple[object, str]:
    from ipd_drake.domains.planar.synthetic import generate_planar_demonstrations
    from ipd_drake.domains.planar.world import world_to_screen

    (demo,) = generate_planar_demonstrations(1, rng=np.random.default_rng(1))
    screen = world_to_screen(demo.configurations)
    return _subsample([
        {"robot": {"time": T0 + float(t), "x": float(x), "y": float(y), "theta": float(th)},
         "applied_constraints": {f"c{i}": i in ids for i in (1, 2, 3)}}
        for t, (x, y, th), ids in zip(demo.times, screen, demo.active_constraints)]), "planar"


def _sawyer_file() -> tuple[object, str]:
    from ipd_drake.domains.pouring.synthetic import generate_pouring_demonstrations

    (demo,) = generate_pouring_demonstrations(1, rng=np.random.default_rng(1))
    return _subsample([
        {"time": T0 + float(t),
         "robot": {"position": [0.5, 0.1, 0.3], "orientation": [0.0, 0.0, 0.0, 1.0],
                   "joint_angle": [float(v) for v in q]},
         "applied_constraints": list(ids)}
        for t, q, ids in zip(demo.times, demo.configurations, demo.active_constraints)]), \
        "pouring"


def _own_file() -> tuple[object, str]:
    from ipd_drake.domains.planar.synthetic import generate_planar_demonstrations
    from ipd_drake.lfd.demonstrations import demonstration_to_dict

    (demo,) = generate_planar_demonstrations(1, rng=np.random.default_rng(2))
    data = demonstration_to_dict(demo)
    keep = slice(None, None, max(1, demo.num_ticks // 12))
    for key in ("times", "configurations", "active_constraints"):
        data[key] = data[key][keep]
    data["metadata"] = {"note": "small"}
    return data, "planar"


GOOD = {}


def _good(kind: str):
    if kind not in GOOD:
        GOOD[kind] = {"planar": _planar_file, "sawyer": _sawyer_file, "own": _own_file}[kind]()
    return GOOD[kind]


def _paths(tree, prefix=()):
    """Every path (tuple of keys / indices) in a JSON tree, the root included."""
    out = [prefix]
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, (*prefix, i))
    return out


def _leaf_paths(tree):
    return [p for p in _paths(tree) if not isinstance(_get(tree, p), (dict, list))]


def _get(tree, path):
    for k in path:
        tree = tree[k]
    return tree


def _replace(tree, path, make):
    if not path:
        return make(tree)
    copy = tree.copy()
    copy[path[0]] = _replace(tree[path[0]], path[1:], make)
    return copy


def _delete(tree, path):
    if len(path) == 1:
        copy = tree.copy()
        del copy[path[0]]
        return copy
    copy = tree.copy()
    copy[path[0]] = _delete(tree[path[0]], path[1:])
    return copy


@st.composite
def mutated_text(draw, kind: str) -> bytes:
    tree, _ = _good(kind)
    for _ in range(draw(st.integers(1, 3))):
        leaves = _leaf_paths(tree)
        paths = leaves if leaves and draw(st.integers(0, 4)) else _paths(tree)
        path = draw(st.sampled_from(paths))
        how = draw(st.sampled_from(["replace", "replace", "delete", "wrap"]))
        if how == "replace" or (how == "delete" and not path):
            value = draw(VALUES)
            tree = _replace(tree, path, lambda _old, v=value: v)
        elif how == "delete":
            tree = _delete(tree, path)
        else:
            depth = draw(st.integers(1, 60))

            def wrap(old, depth=depth):
                for _ in range(depth):
                    old = [old]
                return old
            tree = _replace(tree, path, wrap)
    text = json.dumps(tree).replace(json.dumps(DEEP), "[" * 20_000 + "]" * 20_000).encode()
    if draw(st.booleans()) and draw(st.booleans()):  # a quarter: damage the bytes too
        if draw(st.booleans()):
            text = text[:draw(st.integers(0, len(text)))]
        else:
            at = draw(st.integers(0, max(0, len(text) - 1)))
            text = text[:at] + bytes([draw(st.integers(0, 255))]) + text[at + 1:]
    return text


def _check_contract(text: bytes, domain: str, published_format: str, tmp: Path, capsys):
    path = tmp / "participant_1" / "mutated.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(text)
    try:
        load_demonstration_file(path, domain=domain, published_format=published_format)
    except DemonstrationFormatError as e:
        assert str(path) in str(e)
    code = cli.main(["demos", "inspect", str(path), "--domain", domain, "--json"])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    assert code in (0, 2), err
    if code == 2:
        errors = [line for line in err.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and str(path) in errors[0], err
        assert "--debug" not in err, err
    else:
        json.loads(out)


SETTINGS = settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow, HealthCheck.data_too_large])


@pytest.mark.parametrize("kind, published_format", [
    ("planar", "cairo_2d_sim"), ("sawyer", "cairo_sawyer"), ("own", "cairo_2d_sim")])
def test_mutated_files_give_a_clear_error_or_a_demonstration(kind, published_format,
                                                            tmp_path, capsys):
    domain = _good(kind)[1]

    @SETTINGS
    @given(text=mutated_text(kind))
    def check(text):
        _check_contract(text, domain, published_format, tmp_path, capsys)

    check()
