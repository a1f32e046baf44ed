"""`--help` documents each field with its own comment (tyro reads the comments of the config dataclasses).

tyro takes a field's inline comment, else the comment lines just above it. A field without an inline comment that
follows a wrapped inline comment therefore shows the previous field's second line as its help (``--ppo.lr`` once
read "the PointNet's activations then stay in cache").
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import typing

import pytest

from dwqpp.training.config import TrainCfg

_FIELD = re.compile(r"^(\s+)(\w+)\s*:\s*[^#]+?(#.*)?$")   # indent, name, inline comment
_COMMENT = re.compile(r"^(\s+)#")


def _config_classes(cls: type, seen: set[type]) -> set[type]:
    if cls not in seen:
        seen.add(cls)
        hints = typing.get_type_hints(cls)
        for f in dataclasses.fields(cls):
            for t in (hints[f.name], *typing.get_args(hints[f.name])):
                if dataclasses.is_dataclass(t):
                    _config_classes(t, seen)
    return seen


def stolen_help(cls: type) -> list[tuple[str, str]]:
    """(field with a wrapped inline comment, next field without one) pairs: the second shows the first's wrap; and
    (field, "its own next line") for a declaration over several lines whose comment tyro cuts at the first."""
    lines = inspect.getsource(cls).splitlines()
    names = {f.name for f in dataclasses.fields(cls)}
    pairs = []
    for i, line in enumerate(lines):
        m = _FIELD.match(line)
        if m and m.group(2) in names and m.group(3):
            # a declaration over several lines whose comment goes on: tyro shows the first line's comment only
            code = line[: line.index("#")]
            if code.count("(") > code.count(")") and "#" in lines[i + 1]:
                pairs.append((m.group(2), "its own next line"))
            continue
        if not m or m.group(2) not in names:
            continue
        j = i - 1
        while j >= 0 and (c := _COMMENT.match(lines[j])) and len(c.group(1)) > len(m.group(1)):
            j -= 1                                    # comment lines indented past the field: a wrapped comment
        prev = _FIELD.match(lines[j]) if j < i - 1 else None
        if prev and prev.group(2) in names and prev.group(3):
            pairs.append((prev.group(2), m.group(2)))
    return pairs


def cut_help(cls: type) -> list[str]:
    """Fields whose inline comment goes on over the next lines: tyro shows the first line only, cut mid-sentence."""
    lines = inspect.getsource(cls).splitlines()
    names = {f.name for f in dataclasses.fields(cls)}
    cut = []
    for i, line in enumerate(lines[:-1]):
        m, c = _FIELD.match(line), _COMMENT.match(lines[i + 1])
        if (m and m.group(2) in names and m.group(3) and c and len(c.group(1)) > len(m.group(1))
                and not _FIELD.match(lines[i + 1])):
            cut.append(m.group(2))
    return cut


CLASSES = sorted(_config_classes(TrainCfg, set()), key=lambda c: c.__name__)


def test_checker_finds_a_wrapped_comment():
    @dataclasses.dataclass
    class Bad:
        a: int = 1      # first line of a
                        # second line of a
        b: int = 2
        c: int = 3      # c's own

    @dataclasses.dataclass
    class Wrapped:
        a: tuple = (1,      # a comment over
                    2)      # two lines

    assert stolen_help(Bad) == [("a", "b")]
    assert cut_help(Bad) == ["a"]
    assert stolen_help(Wrapped) == [("a", "its own next line")]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_no_field_shows_its_neighbours_help(cls):
    assert stolen_help(cls) == []


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_no_field_help_is_cut_mid_sentence(cls):
    assert cut_help(cls) == [], "write a comment longer than its line above the field, not after it"


@pytest.mark.parametrize("recipe", ["dreamwaqpp", "dreamwaq"])
def test_recipe_help_lists_the_presets_and_whole_comments(recipe, capsys, monkeypatch):
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parents[2] / "recipes"))
    module = __import__(recipe)
    with pytest.raises(SystemExit):
        module.parse(["--help"])
    words = " ".join(capsys.readouterr().out.replace("│", " ").split())
    from dwqpp.training.presets import PRESETS

    assert f"--preset {{{','.join(sorted(PRESETS))}}}" in words
    assert "sampled latents collapsed to the prior" in words          # a comment's second line reaches --help


def test_ppo_lr_help_is_its_own(capsys):
    import tyro

    with pytest.raises(SystemExit):
        tyro.cli(TrainCfg, args=["--help"])
    out = capsys.readouterr().out
    after = out[out.index("--ppo.lr FLOAT") + len("--ppo.lr FLOAT"):][:300]
    words = " ".join(after.replace("│", " ").split())
    assert words.startswith("Adam step size"), words
