"""The one controller registry: every controller once, with all that describes it.

A :class:`ControllerEntry` holds a controller's name, factory, config class, the weights it
reads, whether it is privileged (reads the simulator's future: sim only) and how tables and
plots show it; ``bench``, ``sweep``, ``delay-sweep``, ``record``, the report and the plots read
only the registry. :func:`controller_entry` also resolves a user's own controller: a
``module:Class`` path to a :class:`~strawpush.control.base.Controller` subclass (built without
arguments), or an entry point of :data:`ENTRY_POINT_GROUP` whose object is such a class or a
:class:`ControllerEntry`; anything else is a ConfigError before it is called
(docs/controllers.md, "Your own controller").
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from strawpush.control.base import Controller, OpenLoop
from strawpush.control.conditions import ConditionWarner, TrainedModel
from strawpush.control.dfpc import DFPCConfig, DFPCController
from strawpush.control.pd import PDConfig, PDController
from strawpush.core.config import Config
from strawpush.core.errors import ConfigError
from strawpush.core.plugins import checked_class, load_named
from strawpush.models.weights import weights_label, weights_path

__all__ = [
    "ENTRY_POINT_GROUP",
    "PRIVILEGED",
    "ControllerEntry",
    "controller_entry",
    "controller_names",
    "is_privileged",
    "make_controller",
    "register_controller",
    "weights_warner",
]

#: the entry-point group an installed package registers its controllers under
ENTRY_POINT_GROUP = "strawpush.controllers"


@dataclass(frozen=True)
class ControllerEntry:
    """A controller and how the benchmark shows it.

    ``build(config, clm, tfm)``: the controller, from an instance of ``config`` (a
    :class:`~strawpush.core.config.Config` subclass; None when the controller has no settings)
    and the weights (run folder, ``.pt``, loaded model, or None: the shipped ones).
    ``weights``: the learned weights it reads (``"clm"``, ``"tfm"``). ``privileged``: reads the
    simulator's future (sim only; tables mark it). ``label``, ``color``, ``line``: its legend
    text, matplotlib colour and line style; ``order``: its place in tables.
    """

    name: str
    build: Callable[[Any, Any, Any], Controller]
    config: type[Config] | None = None
    weights: tuple[str, ...] = ()
    privileged: bool = False
    label: str = ""
    color: str | None = None
    line: str = "-"
    order: int = 50

    def make(self, clm: Any = None, tfm: Any = None, **settings: Any) -> Controller:
        """The controller with ``settings`` (fields of :attr:`config`, checked by it: an unknown
        key or a value out of range is a ConfigError naming the controller)."""
        if self.config is None and settings:
            raise ConfigError(
                f"{self.name} takes no settings, got {sorted(settings)}", param="settings"
            )
        try:
            config = None if self.config is None else self.config.from_dict(settings)
        except ConfigError as e:
            raise ConfigError(f"{self.name}: {e}", param="settings") from None
        ctrl = self.build(config, clm, tfm)
        ctrl.spec = self.name
        return ctrl


_REGISTRY: dict[str, ControllerEntry] = {}
_RESOLVED: dict[str, ControllerEntry] = {}  # module:Class and entry-point names, once resolved


def register_controller(entry: ControllerEntry) -> ControllerEntry:
    """Add ``entry`` under its name (a name already taken is a ConfigError)."""
    if entry.name in _REGISTRY and _REGISTRY[entry.name] != entry:
        raise ConfigError(f"a controller named {entry.name!r} is registered already")
    _REGISTRY[entry.name] = entry
    return entry


def _oracle(predictor: str, c: DFPCConfig, clm: Any) -> DFPCController:
    """d-FPC with an oracle predictor (``oracle_dfpc``: ``oracle``; ``oracle_frames``: itself),
    the name's settings otherwise (another ``predictor`` is a ConfigError)."""
    if c.predictor not in ("tfm", predictor):  # tfm: the default, not set
        raise ConfigError(
            f"this oracle is d-FPC with predictor={predictor}, got predictor={c.predictor}: "
            "run dfpc with that predictor instead",
            param="predictor",
        )
    return DFPCController(c.replace(predictor=predictor), clm=clm)


for _e in (
    ControllerEntry(
        "open_loop",
        lambda c, clm, tfm: OpenLoop(),
        label="open loop",
        color="tab:grey",
        line=":",
        order=0,
    ),
    ControllerEntry(
        "pd",
        lambda c, clm, tfm: PDController(c, clm=clm),
        PDConfig,
        ("clm",),
        label="PD",
        color="tab:blue",
        order=1,
    ),
    ControllerEntry(
        "dfpc",
        lambda c, clm, tfm: DFPCController(c, tfm=tfm, clm=clm),
        DFPCConfig,
        ("tfm", "clm"),
        label="d-FPC (TFM)",
        color="tab:red",
        order=2,
    ),
    ControllerEntry(
        "oracle_frames",
        lambda c, clm, tfm: _oracle("oracle_frames", c, clm),
        DFPCConfig,
        ("clm",),
        privileged=True,
        label="oracle frames",
        color="tab:olive",
        line="--",
        order=3,
    ),
    ControllerEntry(
        "oracle_dfpc",
        lambda c, clm, tfm: _oracle("oracle", c, clm),
        DFPCConfig,
        privileged=True,
        label="oracle d-FPC",
        color="tab:green",
        line="--",
        order=4,
    ),
):
    register_controller(_e)

#: the built-in controllers that read the simulator's ground truth (sim only; marked in tables)
PRIVILEGED = tuple(n for n, e in _REGISTRY.items() if e.privileged)


def controller_names() -> list[str]:
    """The registered names (:func:`controller_entry` also resolves ``module:Class`` and entry
    points)."""
    return sorted(_REGISTRY)


def controller_entry(name: str) -> ControllerEntry:
    """The entry of controller ``name``: a registered one, a ``module:Class`` or an entry point
    of :data:`ENTRY_POINT_GROUP` (each resolved once per process); else a ConfigError listing
    what exists."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    if name not in _RESOLVED:
        _RESOLVED[name] = _resolve(name)
    return _RESOLVED[name]


def _resolve(name: str) -> ControllerEntry:
    obj = load_named(name, "controller", ENTRY_POINT_GROUP, controller_names(), "controllers")
    if isinstance(obj, ControllerEntry) and ":" not in name:  # an entry point's own entry
        return dataclasses.replace(obj, name=name)
    cls = checked_class(name, "controller", obj, Controller)
    return ControllerEntry(name, lambda c, clm, tfm: cls(), label=cls.__name__)


def is_privileged(name: str) -> bool:
    """Whether controller ``name`` reads the simulator's ground truth."""
    return controller_entry(name).privileged


def make_controller(name: str, clm: Any = None, tfm: Any = None, **config: Any) -> Controller:
    """A controller by name (:func:`controller_entry`). ``clm``/``tfm``: weights (run folder,
    .pt, loaded model, or None = shipped defaults), for the controllers that read them;
    ``config``: fields of its config (:class:`~strawpush.control.pd.PDConfig`,
    :class:`~strawpush.control.dfpc.DFPCConfig`). Unknown names or fields are a ConfigError."""
    return controller_entry(name).make(clm=clm, tfm=tfm, **config)


def weights_warner(names: Any, clm: Any = None, tfm: Any = None) -> ConditionWarner:
    """A :class:`~strawpush.control.conditions.ConditionWarner` over the weights (``clm`` /
    ``tfm``: run folders or ``.pt`` files, None: the shipped ones) that the controllers
    ``names`` read (their entries' ``weights``), each once; the records are read, nothing is
    built."""
    from strawpush.models.checkpoints import read_trained_on  # loads torch

    given = {"clm": clm, "tfm": tfm}
    kinds = sorted({k for n in names for k in controller_entry(n).weights}, reverse=True)
    models = []
    for kind in kinds:  # the TFM first
        spec = given[kind]
        if spec is not None and not isinstance(spec, (str, Path)):
            continue  # a loaded model: no record
        rec = read_trained_on(kind, spec)
        models.append(TrainedModel(kind.upper(), weights_label(weights_path(kind, spec)), rec))
    return ConditionWarner(models)
