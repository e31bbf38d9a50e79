"""Fuzz tests (hypothesis) of the model files (issue 34, item 7): the shipped
files with a value replaced by junk (floats with NaN and infinities, ints up to
10**400, text, long strings, lists, dicts, None, booleans), a field or element
removed or an unknown field added, through ``ilqr.models.from_dict``; and their
bytes with bytes inserted or cut, through ``ilqr.models.from_file``.

Properties: every call returns a model or raises ValueError (TypeError only for
from_dict's non-dict); a message is at most 400 characters and names where it
is as a path into the model (``muscles[1].moment_arms[0].joint``) that exists
in it, or for text that is not JSON or not UTF-8 its line and column; a file's
message names the file.

``ILQR_FUZZ_EXAMPLES`` sets the number of examples as for test_fuzz.py (default
300; the byte mutations run half as many).
"""

from __future__ import annotations

import json
import os
import pathlib
import re
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ilqr

EXAMPLES = int(os.environ.get("ILQR_FUZZ_EXAMPLES", "300"))
SETTINGS = dict(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=list(HealthCheck),
)
MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"
FILES = sorted(MODELS.glob("*.json"))
LONGEST = 400
#: the fields a file must have (a missing one is named without a path)
REQUIRED = ("segments", "joint_range")


def paths(v: Any, prefix: tuple = ()) -> list[tuple]:  # type: ignore[type-arg]
    """Every path into ``v`` (the root excluded)."""
    out: list[tuple] = []  # type: ignore[type-arg]
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, x in items:
        out.append(prefix + (k,))
        out.extend(paths(x, prefix + (k,)))
    return out


def resolve(v: Any, path: tuple) -> bool:  # type: ignore[type-arg]
    for step in path:
        if isinstance(step, int) and isinstance(v, list) and 0 <= step < len(v):
            v = v[step]
        elif isinstance(step, str) and isinstance(v, dict) and step in v:
            v = v[step]
        else:
            return False
    return True


PATH = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])*(?:\.[A-Za-z_][A-Za-z0-9_]*(?:\[\d+\])*)*)")


def leading_path(rest: str) -> tuple | None:  # type: ignore[type-arg]
    """The path a message (after ``model file: ``) starts with, if any."""
    m = PATH.match(rest)
    if m is None or not rest[m.end() :].startswith((": ", " (muscle ")):
        return None
    steps: list[Any] = []
    for part in m.group(1).split("."):
        key, *indices = part.split("[")
        steps.append(key)
        steps.extend(int(i.rstrip("]")) for i in indices)
    return tuple(steps)


def check_message(message: str, model: Any) -> None:
    """Short, and names its place in ``model`` (None: the text is not JSON)."""
    assert len(message) <= LONGEST, f"{len(message)} characters: {message[:500]}"
    assert "model file: " in message, message
    rest = message.split("model file: ", 1)[1]
    # from_file's messages name the file before the place
    path = leading_path(rest)
    if path is not None and model is not None:
        assert resolve(model, path), f"the path of {message!r} is not in the model"
        return
    if model is None:
        assert re.search(r"at line \d+ column \d+", rest) or rest.startswith(
            "is not UTF-8 text: byte 0x"
        ), message
    elif not isinstance(model, dict):
        assert rest.startswith("the file must be a JSON object"), message
    else:
        missing = [f for f in REQUIRED if model.get(f) is None]
        assert any(rest == f"missing field `{f}`" for f in missing) or rest.startswith(
            "unknown field `"
        ), message


JUNK = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, 0.0, -1.0, 1e15, 10**400, -(10**400), 2**64]),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.none(),
    st.text(max_size=20),
    st.sampled_from(["paper", "degroote", "x" * 100_000]),
    st.lists(st.floats(allow_nan=True), max_size=4),
    st.lists(st.lists(st.floats(min_value=-3, max_value=3), max_size=3), max_size=3),
    st.dictionaries(st.text(max_size=10), st.integers(), max_size=2),
)


def load(path: pathlib.Path) -> Any:
    return json.loads(path.read_text())


@settings(max_examples=EXAMPLES, **SETTINGS)
@given(
    file=st.sampled_from(FILES),
    choice=st.integers(min_value=0),
    action=st.sampled_from(["replace", "replace", "remove", "add"]),
    junk=JUNK,
    key=st.one_of(st.text(max_size=12), st.just("k" * 50_000)),
)
def test_random_dicts_raise_value_errors_naming_their_field(file, choice, action, junk, key):  # type: ignore[no-untyped-def]
    model = load(file)
    if action == "add":
        objects = [()] + [p for p in paths(model) if isinstance(get(model, p), dict)]
        target = get(model, objects[choice % len(objects)])
        target[key] = junk
    else:
        all_paths = paths(model)
        path = all_paths[choice % len(all_paths)]
        parent, last = get(model, path[:-1]), path[-1]
        if action == "remove":
            del parent[last]
        else:
            parent[last] = junk
    try:
        result = ilqr.models.from_dict(model)
    except ValueError as e:
        check_message(str(e), json.loads(json.dumps(model)))
    else:
        assert result.state_dim == 2 * result.joints + len(result.muscles)


def get(v: Any, path: tuple) -> Any:  # type: ignore[type-arg]
    for step in path:
        v = v[step]
    return v


@settings(max_examples=max(EXAMPLES // 2, 10), **SETTINGS)
@given(
    file=st.sampled_from(FILES),
    at=st.integers(min_value=0),
    insert=st.binary(min_size=0, max_size=3),
    cut=st.booleans(),
    bom=st.booleans(),
)
def test_random_bytes_raise_value_errors_naming_the_file(
    tmp_path_factory, file, at, insert, cut, bom
):  # type: ignore[no-untyped-def]
    data = file.read_bytes()
    at %= len(data) + 1
    data = data[:at] if cut else data[:at] + insert + data[at:]
    if bom:
        data = b"\xef\xbb\xbf" + data
    path = tmp_path_factory.mktemp("fuzz") / "model.json"
    path.write_bytes(data)
    try:
        text = data.removeprefix(b"\xef\xbb\xbf").decode("utf-8")
        model = json.loads(text)
    except ValueError:
        model = None
    try:
        ilqr.models.from_file(path)
    except ValueError as e:
        message = str(e)
        assert message.startswith(f"{path}: "), message
        check_message(message, model)
