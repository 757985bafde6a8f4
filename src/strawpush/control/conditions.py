"""Learned weights run under the conditions they were trained under? Warn once if not.

A controller's weights carry ``trained_on`` (:mod:`strawpush.models.trained_on`).
:class:`ConditionWarner` compares it with what a push runs under (``ControlContext.delay`` and
``.finger``) and warns with one :class:`~strawpush.core.errors.TrainingConditionWarning` per
controller and condition, naming both sides (docs/delays.md). The TFM is compared in the delay
(the fields of :func:`~strawpush.core.delays.same_loop`: its predictions assume the training
loop's lag) and the finger; the CLM in the finger only (it reads each frame on its own, so when
a frame arrives does not change what it shows). Nothing is compared when it is not known: a
model given as an object, a record without a simulated loop, a push on the real robot or a
replay (``ControlContext.loop``), a push that names no finger. Weights trained on folders that
disagree (``mixed``) warn when the push matches none of them.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Iterable
from typing import Any, NamedTuple

from strawpush.core.delays import delay_from, profile_of, same_loop
from strawpush.core.errors import TrainingConditionWarning

__all__ = ["CONSEQUENCE", "ConditionWarner", "TrainedModel", "mismatches"]

#: what a mismatch means, per model and condition
CONSEQUENCE = {
    ("TFM", "delay"): "its predictions assume the training loop's lag",
    ("TFM", "finger"): "its predictions assume the training finger's images",
    ("CLM", "finger"): "its readings assume the training finger's images",
    ("location predictor", "delay"): "its predictions assume the training loop's lag",
    ("location predictor", "finger"): "its predictions assume the training finger's readings",
}


class TrainedModel(NamedTuple):
    """A model a controller runs: ``role`` ("TFM" | "CLM" | "location predictor"), ``source``
    (the weights, as a message names them) and its ``trained_on`` record (None: not recorded)."""

    role: str
    source: str
    trained_on: dict | None


def _loop_words(delay: Any) -> str:
    d = delay_from(delay)
    return f"'{profile_of(d) or 'custom'}' ({d.describe()})"


def _finger_words(finger: dict) -> str:
    unit = finger.get("unit", "nominal")  # (named when it is not the design: task.finger)
    return (
        f"membrane {finger['membrane']}, dots {finger['dots']}, renderer {finger['renderer']}"
        + ("" if unit == "nominal" else f", unit {unit}")
    )


def _trained(rec: dict, what: str) -> list[tuple[str, Any]]:
    """(folder, value) of each known training condition ``what`` ("delay" or "finger")."""
    if what not in rec.get("mixed", []):
        value = rec.get(what)
        return [] if value is None else [("", value)]
    return [
        (str(f.get("data", "")), f[what])
        for f in rec.get("folders", [])
        if f.get(what) is not None and (what == "finger" or f.get("kind") == "push")
    ]


def _message(model: TrainedModel, what: str, trained: list, running: Any) -> str:
    words = _loop_words if what == "delay" else _finger_words
    groups: dict[str, list[str]] = {}  # the words of each trained value: its folders
    for folder, value in trained:
        groups.setdefault(words(value), []).append(folder)
    if len(groups) == 1:
        was = next(iter(groups))
        text = f"the {was} loop" if what == "delay" else f"the finger ({was})"
    else:
        each = "; ".join(f"{w} in {', '.join(fs)}" for w, fs in groups.items())
        text = f"several loops ({each})" if what == "delay" else f"several fingers ({each})"
    if what == "delay":
        text = f"data recorded under {text} but runs under {words(running)}"
    else:
        text = f"images of {text} but runs on the finger ({words(running)})"
    return (
        f"the {model.role} in {model.source} was trained on {text}; "
        f"{CONSEQUENCE[(model.role, what)]}"
    )


def mismatches(
    model: TrainedModel, delay: Any, finger: dict | None = None, loop: str = "sim"
) -> list[tuple[tuple, str]]:
    """(key, message) of each condition ``model`` runs under other than it was trained under
    (``delay``: the push's loop delay, a :func:`~strawpush.core.delays.delay_from` spec, on a
    ``loop`` "sim" | "real" | "replay"; ``finger``: membrane/dots/renderer or None)."""
    rec = model.trained_on
    if not isinstance(rec, dict):
        return []
    out = []
    for what in (w for role, w in CONSEQUENCE if role == model.role):  # module docstring
        if what == "delay":
            if loop != "sim":
                continue
            trained = [(f, d) for f, d in _trained(rec, "delay") if isinstance(d, dict)]
            running: Any = delay_from(delay)
            if not trained or any(same_loop(d, running) for _, d in trained):
                continue
            key_of = json.dumps(running.to_dict(), sort_keys=True)
        else:
            trained = _trained(rec, "finger")
            running = finger
            if finger is None or not trained or any(f == finger for _, f in trained):
                continue
            key_of = json.dumps(finger, sort_keys=True)
        key = (model.role, model.source, what, key_of)
        out.append((key, _message(model, what, trained, running)))
    return out


class ConditionWarner:
    """Warns once per condition (:func:`mismatches`) over the life of one controller."""

    def __init__(self, models: Iterable[TrainedModel]):
        self.models = list(models)
        self._warned: set[tuple] = set()

    def check(self, delay: Any, finger: dict | None = None, loop: str = "sim") -> list[str]:
        """Warn of each mismatch not warned of before; returns the new messages."""
        new = []
        for m in self.models:
            for key, msg in mismatches(m, delay, finger, loop):
                if key not in self._warned:
                    self._warned.add(key)
                    warnings.warn(msg, TrainingConditionWarning, stacklevel=3)
                    new.append(msg)
        return new
