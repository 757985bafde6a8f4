"""The one controller registry: controllers by name, with their configuration.

``make_controller("pd", kp=12)`` builds a registered controller (:data:`CONTROLLERS`) with the
fields of its config (:class:`~strawpush.control.pd.PDConfig`,
:class:`~strawpush.control.dfpc.DFPCConfig`). A name of the form ``module:Class`` names a
:class:`~strawpush.control.base.Controller` subclass of an importable module, built without
arguments (``strawpush record --controller my_lab.ctrl:MyController``); anything else there (a
function, a class that is not a Controller) is a ConfigError before it is called.

:func:`weights_warner` checks the training conditions of the weights the named controllers read
(:data:`WEIGHTS_READ`) without building them: the benchmark warns once per run this way, before
its trials (which run in worker processes), not once per worker.

``oracle_dfpc`` and ``oracle_frames`` (:mod:`strawpush.control.oracle`, settings of
:class:`~strawpush.control.dfpc.DFPCConfig`) are :data:`PRIVILEGED`: they read the simulator's
future, run only on a sim robot, and every table marks them.
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path
from typing import Any

from strawpush.control.base import Controller
from strawpush.control.conditions import ConditionWarner, TrainedModel
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.control.open_loop import OpenLoop
from strawpush.control.oracle import OracleDFPC, OracleFrames
from strawpush.control.pd import PDConfig, PDController
from strawpush.core.errors import ConfigError
from strawpush.models.weights import DEFAULT_CLM_WEIGHTS, DEFAULT_TFM_WEIGHTS, weights_label

__all__ = [
    "CONTROLLERS",
    "PRIVILEGED",
    "WEIGHTS_READ",
    "controller_names",
    "is_privileged",
    "load_controller_class",
    "make_controller",
    "weights_warner",
]

#: the controller names understood by ``make_controller``, ``strawpush bench`` and ``record``
CONTROLLERS = ("open_loop", "pd", "dfpc", "oracle_dfpc", "oracle_frames")
#: the controllers that read the simulator's ground truth (sim only; marked in every table)
PRIVILEGED = ("oracle_dfpc", "oracle_frames")

#: the learned weights each registered controller reads (the others read none)
WEIGHTS_READ: dict[str, tuple[str, ...]] = {
    "pd": ("clm",),
    "dfpc": ("tfm", "clm"),
    "oracle_frames": ("clm",),
}

_CONFIGS: dict[str, type] = {
    "pd": PDConfig,
    "dfpc": DFPCConfig,
    "oracle_dfpc": DFPCConfig,
    "oracle_frames": DFPCConfig,
}


def is_privileged(name: str) -> bool:
    """Whether controller ``name`` reads the simulator's ground truth (:data:`PRIVILEGED`)."""
    return name in PRIVILEGED


def controller_names() -> list[str]:
    """The registered names (``make_controller`` also takes ``module:Class``)."""
    return sorted(CONTROLLERS)


def load_controller_class(spec: str) -> type[Controller]:
    """The Controller subclass a ``module:Class`` spec names; a ConfigError if the module or the
    attribute is missing or the attribute is not a Controller subclass."""
    mod, _, attr = spec.partition(":")
    try:
        obj = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError, ValueError) as e:
        raise ConfigError(f"controller {spec!r} cannot be imported ({e})") from e
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        what = type(obj).__name__ if not isinstance(obj, type) else f"class {obj.__name__}"
        raise ConfigError(f"controller {spec!r} is a {what}, not a Controller subclass")
    return obj


def make_controller(name: str, clm: Any = None, tfm: Any = None, **config: Any) -> Controller:
    """A controller by name. ``clm``/``tfm``: weights (run folder, .pt, loaded model, or None =
    shipped defaults); ``config``: fields of :class:`~strawpush.control.pd.PDConfig` or
    :class:`~strawpush.control.dfpc.DFPCConfig`. ``name`` may also be a ``module:Class`` spec of
    a Controller subclass taking no arguments. Unknown names or fields are a ConfigError."""
    if ":" in name:
        if clm is not None or tfm is not None or config:
            raise ConfigError(
                "clm / tfm and settings apply to registered controllers, not module:Class",
                param="clm",
            )
        return load_controller_class(name)()
    if name == "open_loop":
        if config:
            raise ConfigError(f"open_loop takes no configuration, got {sorted(config)}")
        return OpenLoop()
    if name in _CONFIGS:
        cls = _CONFIGS[name]
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(config) - fields)
        if unknown:
            raise ConfigError(f"{name}: unknown settings {unknown}; allowed: {sorted(fields)}")
        cfg = cls(**config)
        if name == "pd":
            return PDController(cfg, clm=clm)
        if name == "oracle_dfpc":
            return OracleDFPC(cfg)
        if name == "oracle_frames":
            return OracleFrames(cfg, clm=clm)
        return DFPCController(cfg, tfm=tfm, clm=clm)
    raise ConfigError(
        f"unknown controller {name!r}; available: {', '.join(controller_names())} "
        "(or a module:Class path)"
    )


def weights_warner(names: Any, clm: Any = None, tfm: Any = None) -> ConditionWarner:
    """A :class:`~strawpush.control.conditions.ConditionWarner` over the weights (``clm`` /
    ``tfm``: run folders or ``.pt`` files, None: the shipped ones) that the controllers
    ``names`` read (:data:`WEIGHTS_READ`), each once; the records are read, nothing is built."""
    from strawpush.models.checkpoints import read_trained_on  # loads torch

    given = {"clm": (clm, DEFAULT_CLM_WEIGHTS), "tfm": (tfm, DEFAULT_TFM_WEIGHTS)}
    kinds = sorted({k for n in names for k in WEIGHTS_READ.get(n, ())}, reverse=True)
    models = []
    for kind in kinds:  # the TFM first
        spec, shipped = given[kind]
        if spec is not None and not isinstance(spec, (str, Path)):
            continue  # a loaded model: no record
        path = Path(spec) if spec is not None else shipped
        rec = read_trained_on(path, kind)
        models.append(TrainedModel(kind.upper(), weights_label(path), rec))
    return ConditionWarner(models)
