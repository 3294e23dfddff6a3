"""Mutated input files for the readers' robustness check: every malformed file must be one ``InputError``.

``mutate(text, rng)`` returns one mutation of a file's text: a span cut, doubled or overwritten with
punctuation, a number replaced by an extreme one (4,300+ digits, 1e400, 2**64, NaN, a string, an array),
a value nested thousands deep, a JSON field replaced by another type or dropped, or a line's fields
shuffled.  ``run_case`` reads it with a reader and says what happened: ``ok``, ``input_error`` (one line
naming the file) or ``bug`` (any other exception, or an error message that is not one line naming the
file).  ``tests/io/test_fuzz.py`` runs a few hundred cases; ``bench/fuzz.py`` runs thousands.
"""

from __future__ import annotations

import json
import random
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from mavplan.errors import InputError

_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?(?![\w.])")
_EXTREMES = ["1" + "0" * 400, "9" * 4301, "9" * 5000, "-" + "7" * 4400, "1e400", "-1e39", "3.5e38", "nan", "inf",
             "-inf", "NaN", "0", "-0", "1.5", "4294967296", "18446744073709551616", "-2147483649", '"5"', "[]",
             "{}", "true", "null", "[[[[1]]]]", "[1, 2]", "1e-400", "0x10", "+1", ".5", "5."]
_PUNCT = ["[", "]", "{", "}", ",", ":", '"', "=", "\n", "\t", " ", "-", ".", "e", "#", "\\", "\x00", "é", "\ufeff"]


@dataclass(frozen=True)
class Outcome:
    """``kind``: ``ok``, ``input_error`` or ``bug``; ``detail``: the error's first line (or exception type)."""

    kind: str
    detail: str = ""


def _deep(n: int, rng: random.Random) -> str:
    o, c = rng.choice([("[", "]"), ('{"a":', "}")])
    return o * n + "1" + c * n


def _json_mutation(doc: Any, rng: random.Random) -> str | None:
    """Replace, drop or retype one value at a random place of a parsed JSON document; the new text."""
    paths: list[tuple[Any, Any]] = []

    def walk(node: Any, depth: int) -> None:
        if depth > 6:
            return
        if isinstance(node, dict):
            for k in list(node)[:40]:
                paths.append((node, k))
                walk(node[k], depth + 1)
        elif isinstance(node, list):
            for i in rng.sample(range(len(node)), min(len(node), 8)):
                paths.append((node, i))
                walk(node[i], depth + 1)

    walk(doc, 0)
    if not paths:
        return None
    parent, key = rng.choice(paths)
    token = "@@MUTATION@@"
    action = rng.random()
    if action < 0.15 and isinstance(parent, dict):
        del parent[key]
        return json.dumps(doc)
    parent[key] = token
    value = rng.choice(_EXTREMES + [_deep(rng.choice([50, 5000, 100_000]), rng), '"text"', '{"x": 1}'])
    return json.dumps(doc).replace(json.dumps(token), value, 1)


def mutate(text: str, rng: random.Random) -> str:
    """One random mutation of ``text`` (see the module docstring)."""
    choice = rng.random()
    if choice < 0.35:
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            return text[: m.start()] + rng.choice(_EXTREMES) + text[m.end():]
    if choice < 0.55 and text.lstrip().startswith("{"):
        try:
            doc = json.loads(text)
        except (ValueError, RecursionError):
            doc = None
        if doc is not None:
            out = _json_mutation(doc, rng)
            if out is not None:
                return out
    if choice < 0.65:  # a value nested thousands deep where a number stood (TOML arrays, JSON arrays)
        numbers = list(_NUMBER.finditer(text))
        if numbers:
            m = rng.choice(numbers)
            return text[: m.start()] + _deep(rng.choice([100, 5000, 100_000]), rng).replace(
                '{"a":', "[" if "=" in text else '{"a":') + text[m.end():]
    if choice < 0.75:
        lines = text.split("\n")
        k = rng.randrange(len(lines))
        fields = re.split(r"(\s+|,)", lines[k])
        rng.shuffle(fields)
        action = rng.random()
        if action < 0.3:
            lines.insert(k, lines[k])
        elif action < 0.6:
            lines[k] = "".join(fields)
        else:
            del lines[k]
        return "\n".join(lines)
    i = rng.randrange(len(text) + 1)
    j = min(len(text), i + rng.randrange(1, 40))
    action = rng.random()
    if action < 0.35:
        return text[:i] + text[j:]
    if action < 0.6:
        return text[:i] + text[i:j] * rng.randrange(2, 5) + text[j:]
    return text[:i] + "".join(rng.choice(_PUNCT) for _ in range(rng.randrange(1, 6))) + text[j:]


def run_case(reader: Callable[[Path], Any], path: Path) -> Outcome:
    """Read ``path`` with ``reader``: ``ok``, a one-line ``input_error`` naming the file, or a ``bug``."""
    try:
        reader(path)
    except InputError as exc:
        msg = str(exc)
        if "\n" in msg or str(path) not in msg:
            return Outcome("bug", f"InputError not one line naming the file: {msg[:200]!r}")
        return Outcome("input_error", msg[len(str(path)):][:120])
    except Exception as exc:  # noqa: BLE001 - this is what the check looks for
        return Outcome("bug", f"{type(exc).__name__}: {str(exc)[:200]}")
    return Outcome("ok")
