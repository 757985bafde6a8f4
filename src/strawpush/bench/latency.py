"""d-FPC inference latency on one CPU core: what ``strawpush latency`` times.

One d-FPC control step runs the TFM over the horizon (warm-up on the ``context`` past frames,
then ``horizon`` autoregressive predictions) and the CLM on the ``horizon`` predicted frames
(minus the reference image, one batch). This module times that step, batch 1, with
``torch.set_num_threads(threads)`` (1 by default).

What a d-FPC controller runs per step, on the frames and poses of a short simulated push:

* ``online_onnxruntime``: the step as d-FPC runs it, one ONNX Runtime graph
  (:class:`~strawpush.models.fast_step.OnnxDFPCStep`): the new frame encoded once, the context
  and horizon ConvLSTM steps, one batched decode of the horizon frames, the CLM on them and on
  the new frame, with all ``horizon`` frames decoded and read;
* ``controller_onnxruntime``: the same with only the frames the default d-FPC gains read in
  the ``lab`` loop decoded and read (its delay D = 4 frames: gains on
  t+5 .. t+9, and de_5 needs e_4: t+4 .. t+9).

For comparison, the whole rollout of :func:`~strawpush.models.tfm.rollout` (every context frame
re-encoded, all frames decoded) + the CLM as one module:

* ``plain``: PyTorch, eval mode under ``torch.no_grad``;
* ``onnxruntime``: the same module exported to ONNX and run by ONNX Runtime.

The location predictor (d-FPC's ``predictor=location``, :mod:`strawpush.models.locpred`):

* ``location``: its d-FPC step, the CLM (:class:`~strawpush.control.perception.
  ContactEstimator`, ONNX Runtime) on the new frame, then
  :class:`~strawpush.control.predictors.LocationPredictor` observing the reading and pose and
  predicting the horizon (numpy), on the same push;
* ``location_onnxruntime``: its exported graph (``locpred.onnx``,
  :func:`~strawpush.models.onnx_files.locpred_onnx`) alone, batch 1, on those inputs.

(``inference_mode``, ``channels_last``, ``torch.jit`` and ``torch.compile`` were measured once and
ranked below the ONNX step: docs/models.md.)

Untrained models (random initialisation) are used when no weights are given or shipped, so the
command runs anywhere; the timing does not depend on the weights' values. The variant names,
the table and the CPU-steal reading are in :mod:`strawpush.bench.latency_report`.
"""

from __future__ import annotations

import itertools
import time
from typing import Any

import numpy as np
import torch

from strawpush.bench.latency_report import (
    LOCATION,
    ONLINE,
    TARGET_MS,
    VARIANTS,
    check_variants,
    cpu_times,
    steal_fraction,
)
from strawpush.control.base import OpenLoop, run_push
from strawpush.control.dfpc import DFPCConfig
from strawpush.control.perception import ContactEstimator
from strawpush.control.predictors import LocationPredictor
from strawpush.core.config import check_int
from strawpush.core.delays import delay_from
from strawpush.core.errors import ConfigError
from strawpush.models.checkpoints import load_model as load_weights
from strawpush.models.fast_step import OnnxDFPCStep
from strawpush.models.onnx_files import graph_bytes, locpred_onnx, ort_session
from strawpush.models.tasks import check_threads, get_task
from strawpush.models.tfm import n_parameters
from strawpush.models.weights import weights_path
from strawpush.task.push import PushTask, TaskOptions

__all__ = ["load_model", "measure", "run_latency"]


def load_model(kind: str, spec: str | None) -> tuple[Any, str]:
    """The ``kind`` ("tfm" | "clm" | "locpred") model of ``spec`` (a run folder or checkpoint;
    None: the shipped weights if there, else random; "random": random initialisation) in eval
    mode, and where it came from."""
    if spec == "random" or (spec is None and not weights_path(kind, None).exists()):
        task = get_task(kind)
        return task.build_model(task.config_type().to_dict()).eval(), "random initialisation"
    loaded = load_weights(kind, spec)
    return loaded.net, loaded.source


def _step_module(tfm: Any, clm: Any) -> Any:
    class DFPCStep(torch.nn.Module):
        """past frames/poses, planned poses, reference -> CLM location [mm] of each predicted
        frame (H,)."""

        def __init__(self) -> None:
            super().__init__()
            self.tfm, self.clm = tfm, clm

        def forward(self, past_images, past_poses, planned, reference):  # type: ignore[no-untyped-def]
            pred = self.tfm(past_images, past_poses, planned)
            return self.clm.to_mm(self.clm(pred[0] - reference))

    return DFPCStep().eval()


def _push_recording() -> tuple[Any, Any, Any]:
    """Tactile frames, measured and planned poses of a short simulated push (zone 3, the
    default scene, open loop): realistic inputs for the online variants (a random frame or
    a random pose jump of a whole standard deviation per frame drives the ConvLSTM gates into
    saturation, where denormal numbers make the CPU several times slower)."""
    t = PushTask(TaskOptions(zone=3, duration=1.0, distance=0.03))
    log = run_push(t.setup, OpenLoop(), keep_images=True)
    return log.tactile, log.ee_pose, log.planned_pose


def _online(tfm: Any, clm: Any, recording: Any, read: list[int]) -> Any:
    """One controller step as d-FPC runs it (:class:`~strawpush.models.fast_step.OnnxDFPCStep`):
    observe the new frame, predict the horizon, decode the steps ``read`` and read them and
    the new frame with the CLM."""
    frames, ee, planned = recording
    step = OnnxDFPCStep(tfm, clm, read)
    step.set_reference(frames[0])
    h, c = step.horizon, step.context
    for k in range(c):
        step.observe(frames[k], ee[k])
    ks = itertools.cycle(range(c, len(frames) - h - 1))  # steps with a full window and horizon

    def fn() -> Any:
        k = next(ks)
        return step.step(frames[k], ee[k], planned[k + 1 : k + 1 + h])

    return fn


def _location(v: str, locpred: Any, clm: Any, recording: Any, threads: int) -> Any:
    """The callable timed for location variant ``v`` (:data:`LOCATION`; ``locpred_only``: its
    numpy prediction alone, no CLM): one step of the location predictor ``locpred`` on the
    frames and poses of ``recording``."""
    frames, ee, planned = recording
    c, h = locpred.context, locpred.horizon
    est = ContactEstimator(clm)
    est.set_reference(frames[0])
    loc = est.locate_mm(frames)
    ks = itertools.cycle(range(c, len(frames) - h - 1))
    if v == "location_onnxruntime":
        sess = ort_session(locpred_onnx(locpred), threads)
        feeds = [
            {
                "loc": loc[None, k - c + 1 : k + 1].astype(np.float32),
                "past": ee[None, k - c + 1 : k + 1].astype(np.float32),
                "plan": planned[None, k + 1 : k + 1 + h].astype(np.float32),
            }
            for k in range(c, len(frames) - h - 1)
        ]
        it = itertools.cycle(feeds)
        return lambda: sess.run(None, next(it))
    pred = LocationPredictor(h, locpred)
    pred.reset(None, est)  # type: ignore[arg-type]  # it keeps readings and poses only
    for k in range(c):
        pred.observe(frames[k], ee[k], loc[k])

    def only() -> Any:
        k = next(ks)
        return pred.predict_mm(planned[k + 1 : k + 1 + h])

    def fn() -> Any:
        k = next(ks)
        pred.observe(frames[k], ee[k], float(est.locate_mm(frames[k])[0]))
        return pred.predict_mm(planned[k + 1 : k + 1 + h])

    return only if v == "locpred_only" else fn


def _time(fn: Any, repeats: int, warmup: int) -> dict[str, float]:
    """Median, 90th percentile and minimum [ms] of ``repeats`` calls of ``fn`` after
    ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    ms = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ms.append((time.perf_counter() - t) * 1e3)
    return {
        "median_ms": float(np.median(ms)),
        "p90_ms": float(np.percentile(ms, 90)),
        "min_ms": float(np.min(ms)),
    }


def _whole_step(v: str, step: Any, args: tuple, threads: int) -> Any:
    """The callable timed for whole-step variant ``v`` ("plain" | "onnxruntime")."""
    if v == "plain":

        def fn() -> Any:
            with torch.no_grad():
                return step(*args)

        return fn
    names = ["x", "p", "q", "ref"]
    sess = ort_session(graph_bytes(step, args, names, ["mm"]), threads)
    feed = {k: a.numpy() for k, a in zip(names, args, strict=True)}
    return lambda: sess.run(None, feed)


def _timed(make: Any, repeats: int, warmup: int) -> dict[str, Any]:
    """The timing of the callable ``make()`` builds, or the error: a variant that does not work
    here (e.g. the online step of a multi-cell TFM) is reported, not fatal."""
    try:
        return _time(make(), repeats, warmup)
    except Exception as e:
        return {"error": f"{type(e).__name__}: {str(e).splitlines()[0]}"}


def measure(
    tfm: Any,
    clm: Any,
    variants: tuple[str, ...] = VARIANTS,
    repeats: int = 200,
    warmup: int = 20,
    threads: int = 1,
    seed: int = 0,
    locpred: Any = None,
) -> dict[str, Any]:
    """Time one d-FPC step (TFM rollout + CLM on the predicted frames; the location
    predictor ``locpred`` and the CLM for :data:`LOCATION`) per variant (checked by
    :func:`run_latency`)."""
    if locpred is None and any(v in LOCATION for v in variants):
        raise ConfigError(
            f"latency: the variants {', '.join(LOCATION)} need a location predictor (locpred)",
            param="locpred",
        )
    torch.set_num_threads(threads)
    g = torch.Generator().manual_seed(seed)
    c, h = tfm.context, tfm.horizon
    x = torch.rand(1, c, 3, 64, 64, generator=g)
    p = tfm.pose_mean + tfm.pose_std * torch.randn(1, c, 6, generator=g)
    q = tfm.pose_mean + tfm.pose_std * torch.randn(1, h, 6, generator=g)
    ref = torch.rand(1, 3, 64, 64, generator=g)
    args = (x, p, q, ref)
    step = _step_module(tfm, clm)
    res: dict[str, Any] = {
        "threads": threads,
        "repeats": repeats,
        "context": c,
        "horizon": h,
        "torch": torch.__version__,
        "variants": {},
    }
    if any(v in ONLINE or v in LOCATION for v in variants):
        recording = _push_recording()
        # what d-FPC reads in the lab loop (the delay shifts its frames, DFPCConfig.read_frames)
        ctrl_read = [int(k) for k in DFPCConfig().read_frames(delay_from("lab").total_frames)]
        res["controller_read_steps"] = [k + 1 for k in ctrl_read]
    for v in variants:
        if v in LOCATION:
            res["locpred_context"] = locpred.context
            res["variants"][v] = _timed(
                lambda v=v: _location(v, locpred, clm, recording, threads), repeats, warmup
            )
            if v == "location" and "median_ms" in res["variants"][v]:  # the predictor alone
                res["locpred_only"] = _timed(
                    lambda: _location("locpred_only", locpred, clm, recording, threads),
                    repeats,
                    warmup,
                )
            continue
        if v in ONLINE:
            read = list(range(h)) if v.startswith("online") else ctrl_read
            res["variants"][v] = _timed(
                lambda r=read: _online(tfm, clm, recording, r), repeats, warmup
            )
            continue
        res["variants"][v] = _timed(
            lambda v=v: _whole_step(v, step, args, threads), repeats, warmup
        )
        if v == "plain" and "median_ms" in res["variants"][v]:  # the two parts apart
            with torch.no_grad():
                res["tfm_only"] = _time(lambda: tfm(x, p, q), repeats, warmup)
                dif = torch.rand(h, 3, 64, 64, generator=g)
                res["clm_only"] = _time(lambda d=dif: clm(d), repeats, warmup)
    res["yardstick"] = _yardstick(repeats, warmup)
    ok = {  # the TFM step's variants (the location predictor's are another predictor's)
        k: r["median_ms"]
        for k, r in res["variants"].items()
        if "median_ms" in r and k not in LOCATION
    }
    if ok:
        res["best"] = best = min(ok, key=ok.__getitem__)
        res["best_median_ms"] = ok[best]
        res["target_ms"] = TARGET_MS
        res["meets_target"] = ok[best] <= TARGET_MS
    return res


def run_latency(
    tfm: str | None = None,
    clm: str | None = None,
    variants: tuple[str, ...] = VARIANTS,
    repeats: int = 200,
    warmup: int = 20,
    threads: int = 1,
    locpred: str | None = None,
) -> dict[str, Any]:
    """Load the models (:func:`load_model`; the location predictor ``locpred`` only for
    :data:`LOCATION` variants) and :func:`measure`; the figures also name the weights, their
    parameter counts and the CPU time stolen meanwhile."""
    check_variants(variants)  # before loading anything
    check_int("repeats", repeats, 1, 100_000)
    check_int("warmup", warmup, 0, 10_000)
    check_threads(threads)
    tfm_model, tfm_src = load_model("tfm", tfm)
    clm_model, clm_src = load_model("clm", clm)
    loc_model, loc_src = None, None
    if any(v in LOCATION for v in variants):
        loc_model, loc_src = load_model("locpred", locpred)
    before = cpu_times()
    res = measure(
        tfm_model,
        clm_model,
        variants,
        repeats=repeats,
        warmup=warmup,
        threads=threads,
        locpred=loc_model,
    )
    res["cpu_steal_fraction"] = steal_fraction(before, cpu_times())
    res["tfm"], res["clm"] = tfm_src, clm_src
    res["tfm_parameters"] = n_parameters(tfm_model)
    res["clm_parameters"] = n_parameters(clm_model)
    if loc_model is not None:
        res["locpred"], res["locpred_parameters"] = loc_src, n_parameters(loc_model)
    return res


def _yardstick(repeats: int, warmup: int) -> dict[str, float]:
    """A fixed workload timed beside the variants - a 3x3 convolution 16 -> 64 channels on a
    (4, 16, 32, 32) input, float32, the current threads - to tell a slower phase of a shared
    machine from a slower code path: compare runs by their ratio to it."""
    g = torch.Generator().manual_seed(0)
    x = torch.rand(4, 16, 32, 32, generator=g)
    w = torch.rand(64, 16, 3, 3, generator=g)

    def fn() -> Any:
        with torch.inference_mode():
            return torch.nn.functional.conv2d(x, w, padding=1)

    return _time(fn, max(repeats, 50), max(warmup, 5))
