"""Musculoskeletal models from data: ilqr.models.from_file / from_dict."""

from __future__ import annotations

import json
import math
import pathlib
import pickle
import subprocess
import sys

import numpy as np
import pytest

import ilqr

MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"


def test_the_papers_arm_file_solves_the_reach_as_the_built_in_arm() -> None:
    arm = ilqr.models.from_file(MODELS / "paper_arm.json")
    assert (arm.state_dim, arm.control_dim, arm.joints) == (10, 6, 2)
    assert arm.muscles == ["EF", "EE", "SF", "SE", "BF", "BE"]
    loaded = ilqr.solve(ilqr.problems.muscle_arm_reach(dynamics=arm))
    built_in = ilqr.solve(ilqr.problems.muscle_arm_reach())
    assert (loaded.nit, loaded.status) == (built_in.nit, built_in.status)
    assert loaded.cost == pytest.approx(built_in.cost, rel=1e-12)
    np.testing.assert_allclose(loaded.u, built_in.u, rtol=0, atol=1e-10)


def test_from_dict_equals_from_file_and_pickles() -> None:
    text = (MODELS / "three_segment_arm.json").read_text()
    a = ilqr.models.from_file(MODELS / "three_segment_arm.json")
    b = ilqr.models.from_dict(json.loads(text))
    assert (a.state_dim, a.control_dim, a.joints) == (14, 8, 3)
    c = pickle.loads(pickle.dumps(b))
    x0 = np.zeros(14)
    x0[:3] = [0.2, 0.5, 0.0]
    results = []
    for model in (a, b, c):
        p = ilqr.Problem(
            model,
            ilqr.QuadraticCost(
                Q=np.zeros(14),
                R=np.full(8, 1e-4),
                Qf=np.r_[np.ones(3), np.zeros(11)],
                x_target=np.r_[[1.0, 1.5, 0.3], np.zeros(11)],
            ),
            x0=x0,
            horizon=50,
            dt=0.01,
            bounds=(0.0, 1.0),
            initial_control=0.1,
        )
        results.append(ilqr.solve(p))
    assert results[0].success
    assert np.abs(results[0].x[-1, :3] - [1.0, 1.5, 0.3]).max() < 0.05
    for r in results[1:]:
        np.testing.assert_array_equal(r.u, results[0].u)


def test_a_torque_driven_chain_from_a_dict() -> None:
    pendulum_like = ilqr.models.from_dict(
        {
            "segments": [{"mass": 1.0, "length": 0.5, "com": 0.25, "inertia": 0.1}],
            "joint_range": [[-3.0, 3.0]],
        }
    )
    assert (pendulum_like.state_dim, pendulum_like.control_dim) == (2, 1)
    assert pendulum_like.muscles == []
    p = ilqr.Problem(
        pendulum_like,
        ilqr.QuadraticCost(Q=[0.0, 0.0], R=[1e-3], Qf=[1.0, 1.0], x_target=[1.0, 0.0]),
        x0=[0.0, 0.0],
        horizon=40,
        dt=0.01,
    )
    r = ilqr.solve(p)
    assert r.success and abs(r.x[-1, 0] - 1.0) < 1e-2


@pytest.mark.parametrize(
    ("edit", "what"),
    [
        (lambda d: d["segments"][0].pop("com"), "missing field `com`"),
        (lambda d: d["muscles"][1]["moment_arms"][0].update(joint=4), "joint 4 does not exist"),
        (
            lambda d: (d["muscles"][0].pop("max_force"), d["muscles"][0].update(pcsa=-3.0)),
            r'muscles\[0\]\.pcsa \(muscle "flexor"\): must be non-negative, got -3\.0',
        ),
        (lambda d: d["joint_range"][0].reverse(), "joint_range"),
        (lambda d: d["muscles"][0].update(tendon=1.0), "unknown field `tendon`"),
        (
            lambda d: d["muscles"][1]["moment_arms"][0].update(polynomial=[0.01]),
            "gives both",
        ),
        (
            lambda d: d["muscles"][1]["moment_arms"][0].update(a=None, polynomial=[0.01] * 7),
            "got 7",
        ),
        (lambda d: d["muscles"][1].pop("length_at_max"), "give either length_at_min"),
    ],
)
def test_malformed_models_name_the_field(edit, what) -> None:  # type: ignore[no-untyped-def]
    d = json.loads((MODELS / "elbow.json").read_text())
    edit(d)
    with pytest.raises(ValueError, match=what):
        ilqr.models.from_dict(d)


def test_file_errors_name_the_file(tmp_path: pathlib.Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"segments": [}')
    with pytest.raises(ValueError, match="bad.json"):
        ilqr.models.from_file(bad)
    with pytest.raises(FileNotFoundError):
        ilqr.models.from_file(tmp_path / "missing.json")
    with pytest.raises(TypeError, match="model"):
        ilqr.models.from_dict("elbow")  # type: ignore[arg-type]


def test_the_docstring_examples_run() -> None:
    import doctest

    result = doctest.testmod(ilqr.models)
    assert result.attempted > 0 and result.failed == 0


def test_polynomial_arms_and_tendon_geometry_from_a_dict() -> None:
    """A constant arm written as a polynomial, and lengths written as the tendon
    geometry that maps onto the same normalised lengths, are the same model: the
    same solve."""
    d = json.loads((MODELS / "elbow.json").read_text())
    extensor = d["muscles"][1]
    assert extensor["moment_arms"][0] == {"joint": 0, "a": -0.019}
    # L_MT(θ) = 0.2 + 0.019 θ; (L_MT − 0.1) / L0 is 0.8 at θ = 0 with L0 = 0.125
    lo, hi = extensor["length_at_min"], extensor["length_at_max"]
    assert (lo, d["joint_range"][0][0]) == (0.8, 0.0)
    optimal = 0.1 / lo
    span = d["joint_range"][0][1]
    variant = json.loads(json.dumps(d))
    variant["muscles"][1] = {
        "name": "extensor",
        "moment_arms": [{"joint": 0, "polynomial": [-0.019, 0.0]}],
        "max_force": extensor["max_force"],
        "optimal_fiber_length": optimal,
        "tendon_slack_length": 0.1,
        "length_at_zero": 0.2,
    }
    # the same lengths at the range's upper end need the same excursion slope
    hi_variant = (0.2 + 0.019 * span - 0.1) / optimal
    variant_range = json.loads(json.dumps(d))
    variant_range["muscles"][1]["length_at_max"] = hi_variant
    results = []
    for model in (ilqr.models.from_dict(variant), ilqr.models.from_dict(variant_range)):
        p = ilqr.Problem(
            model,
            ilqr.QuadraticCost(
                Q=np.zeros(4), R=np.full(2, 1e-4), Qf=[1.0, 0, 0, 0], x_target=[1.5, 0, 0, 0]
            ),
            x0=[0.5, 0.0, 0.0, 0.0],
            horizon=50,
            dt=0.01,
            bounds=(0.0, 1.0),
            initial_control=0.1,
        )
        results.append(ilqr.solve(p))
    assert hi != pytest.approx(hi_variant)  # the geometry is not the file's range
    a, b = results
    assert a.success and abs(a.x[-1, 0] - 1.5) < 0.05
    assert (a.nit, a.status) == (b.nit, b.status)
    np.testing.assert_allclose(a.u, b.u, rtol=0, atol=1e-9)


def test_from_file_takes_a_path_only() -> None:
    """Issue 34, item 4: an int or a bool is not taken as a file descriptor
    (``from_file(1)`` read and closed stdout, ``from_file(0)`` stdin)."""
    script = (
        "import sys, ilqr\n"
        "for fd in (0, 1, 2, True, False):\n"
        "    try:\n"
        "        ilqr.models.from_file(fd)\n"
        "    except TypeError as e:\n"
        "        assert 'path: expected a str or os.PathLike, got ' in str(e), e\n"
        "    else:\n"
        "        raise SystemExit('no TypeError for %r' % (fd,))\n"
        "print('stdout is open')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], input="", capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout == "stdout is open\n"
    for bad in (2.5, None, b"models/elbow.json", ["models/elbow.json"]):
        with pytest.raises(TypeError, match="path: expected a str or os.PathLike"):
            ilqr.models.from_file(bad)  # type: ignore[arg-type]
    with open(MODELS / "elbow.json") as f, pytest.raises(TypeError, match="got TextIOWrapper"):
        ilqr.models.from_file(f)  # type: ignore[arg-type]
    # str and every os.PathLike
    assert ilqr.models.from_file(str(MODELS / "elbow.json")).joints == 1
    assert ilqr.models.from_file(MODELS / "elbow.json").joints == 1


def _elbow() -> dict:  # type: ignore[type-arg]
    return json.loads((MODELS / "elbow.json").read_text())


def _edited(edit) -> dict:  # type: ignore[no-untyped-def,type-arg]
    d = _elbow()
    edit(d)
    return d


def _geometry(m: dict, slack: float, at_zero: float) -> None:  # type: ignore[type-arg]
    del m["length_at_min"], m["length_at_max"]
    m.update(optimal_fiber_length=0.1, tendon_slack_length=slack, length_at_zero=at_zero)


@pytest.mark.parametrize(
    ("edit", "expected", "absent"),
    [
        # NaN and infinities: the field, not "expected value at line 1 column 24"
        (
            lambda d: d["segments"][0].update(mass=math.nan),
            "segments[0].mass: must be a finite number, got NaN",
            "column",
        ),
        (
            lambda d: d["muscles"][1]["moment_arms"][0].update(a=-math.inf),
            'muscles[1].moment_arms[0].a (muscle "extensor"): must be a finite number, '
            "got -Infinity",
            "column",
        ),
        (
            lambda d: d.update(max_velocity=math.inf),
            "max_velocity: must be a finite number, got Infinity",
            "column",
        ),
        (
            lambda d: d["muscles"][0].update(length_at_max=10**400),
            'muscles[0].length_at_max (muscle "flexor"): must be a finite number, got 1000000',
            "0" * 50,
        ),
        # a negative specific tension is its own, not max_force's
        (
            lambda d: (
                d["muscles"][0].pop("max_force"),
                d["muscles"][0].update(pcsa=18.0),
                d.update(specific_tension=-31.8),
            ),
            "specific_tension: must be positive, got -31.8",
            "max_force",
        ),
        # tendon slack above the length at zero: not length_at_min, a field not given
        (
            lambda d: _geometry(d["muscles"][1], 0.35, 0.3),
            'muscles[1].tendon_slack_length (muscle "extensor"): 0.35 m leaves no fibre',
            "length_at_min",
        ),
        (
            lambda d: d["muscles"][1].update(length_at_max=1e308),
            'muscles[1].length_at_max (muscle "extensor"): the normalised lengths 0.8 and 1e308 L0',
            "moment_arms",
        ),
        (
            lambda d: d["segments"][0].update(mass=1e308),
            "segments[0].inertia: 0.045 (about the proximal joint) must exceed mass · com² = "
            "2.56e306",
            "0" * 10,
        ),
        (
            lambda d: d["muscles"][0].update(name=5),
            "muscles[0].name: expected a string, got 5",
            "line",
        ),
    ],
)
def test_errors_name_the_field_the_dict_gives(edit, expected, absent) -> None:  # type: ignore[no-untyped-def]
    """Issue 34, item 6."""
    with pytest.raises(ValueError) as e:
        ilqr.models.from_dict(_edited(edit))
    message = str(e.value)
    assert expected in message
    assert absent not in message
    assert len(message) < 300


def test_errors_quote_a_few_dozen_characters_of_a_value() -> None:
    """Issue 34, item 6: a 10 MB value, muscle name or key makes a short message."""
    long = "x" * 10_000_000
    for edit in (
        lambda d: d["muscles"][0].update(max_force=long),
        lambda d: d["muscles"][0].update(name=long, max_force=-1.0),
        lambda d: d["muscles"][0].update({long: 1.0}),
        lambda d: d.update(curves=long),
    ):
        with pytest.raises(ValueError) as e:
            ilqr.models.from_dict(_edited(edit))
        assert len(str(e.value)) < 400
        assert "x" * 40 + "…" in str(e.value).replace('"', "").replace("`", "")


def test_whole_file_errors_say_what_is_wrong_and_name_the_file(tmp_path: pathlib.Path) -> None:
    """Issue 34, item 6: a byte-order mark is skipped; invalid UTF-8 and a top
    level that is not an object are ValueErrors naming the file and saying so."""
    text = (MODELS / "elbow.json").read_text()
    bom = tmp_path / "bom.json"
    bom.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert ilqr.models.from_file(bom).muscles == ["flexor", "extensor"]
    latin1 = tmp_path / "latin1.json"
    latin1.write_bytes(text.replace('"extensor"', '"exténsor"').encode("latin-1"))
    with pytest.raises(ValueError, match=r"latin1\.json: .*is not UTF-8 text: byte 0xe9 at line"):
        ilqr.models.from_file(latin1)
    listed = tmp_path / "list.json"
    listed.write_text(f"[{text}]")
    with pytest.raises(ValueError, match=r"list\.json: .*the file must be a JSON object"):
        ilqr.models.from_file(listed)
    nan = tmp_path / "nan.json"
    nan.write_text(text.replace('"mass": 1.0', '"mass": NaN'))
    with pytest.raises(ValueError, match=r"nan\.json: .*segments\[0\]\.mass: must be a finite"):
        ilqr.models.from_file(nan)
    # bytes straight to the class, as from_file passes them
    assert ilqr.models.ChainModel.from_json(b"\xef\xbb\xbf" + text.encode()).joints == 1
    with pytest.raises(TypeError, match="text: expected a str or bytes"):
        ilqr.models.ChainModel.from_json(1)  # type: ignore[arg-type]
