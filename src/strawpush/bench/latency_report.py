"""What ``strawpush latency`` reports: the variants it can time, the table of a finished
measurement, and the share of CPU time a hypervisor took meanwhile (see
:mod:`strawpush.bench.latency` for what each variant runs). Loads no torch, so front ends can
name the variants cheaply.
"""

from __future__ import annotations

from typing import Any

from strawpush.core.errors import ConfigError

__all__ = [
    "LOCATION",
    "ONLINE",
    "TARGET_MS",
    "VARIANTS",
    "check_variants",
    "cpu_times",
    "format_table",
    "parse_variants",
    "steal_fraction",
]

#: what a d-FPC controller runs per step (see strawpush.bench.latency)
ONLINE = ("online_onnxruntime", "controller_onnxruntime")
#: the location predictor's step (d-FPC's ``predictor=location``) and its exported graph
LOCATION = ("location", "location_onnxruntime")
#: every variant, the default of ``strawpush latency``
VARIANTS = (*ONLINE, "plain", "onnxruntime", *LOCATION)
TARGET_MS = 5.0


def parse_variants(s: str) -> tuple[str, ...]:
    """``"all"`` or a comma list of :data:`VARIANTS` -> the variant names, in that order."""
    if s == "all":
        return VARIANTS
    return tuple(v.strip() for v in s.split(",") if v.strip())


def check_variants(variants: tuple[str, ...]) -> None:
    """ConfigError for a name not in :data:`VARIANTS`."""
    for v in variants:
        if v not in VARIANTS:
            raise ConfigError(
                f"latency: unknown variant {v!r}; known: {', '.join(VARIANTS)}", param="variants"
            )


def _ms(x: float, width: int) -> str:
    """A time [ms] in ``width`` characters: 2 decimals, 3 under 0.1 ms (the location
    predictor's few microseconds)."""
    return f"{x:{width}.{3 if x < 0.1 else 2}f}"


def format_table(res: dict[str, Any]) -> str:
    lines = [
        f"d-FPC step on {res['threads']} thread(s): TFM rollout (context {res['context']}, "
        f"horizon {res['horizon']}) + CLM on the {res['horizon']} predicted frames; "
        f"{res['repeats']} repeats, torch {res['torch']}",
        f"{'variant':<22} {'median ms':>10} {'p90 ms':>8}",
    ]
    base = res["variants"].get("plain", {}).get("median_ms")
    for k, r in res["variants"].items():
        if "median_ms" in r:
            rel = f"  ({base / r['median_ms']:.2f}x plain)" if base else ""
            lines.append(f"{k:<22} {_ms(r['median_ms'], 10)} {_ms(r['p90_ms'], 8)}{rel}")
        else:
            lines.append(f"{k:<22} {'-':>10} {'-':>8}  ({r['error']})")
    for k, how in (
        ("tfm_only", "inference_mode"),
        ("clm_only", "inference_mode"),
        ("locpred_only", "numpy"),
    ):
        if "median_ms" in res.get(k, {}):
            r = res[k]
            lines.append(f"{k:<22} {_ms(r['median_ms'], 10)} {_ms(r['p90_ms'], 8)}  ({how})")
    if "yardstick" in res:
        lines.append(
            f"{'yardstick':<22} {res['yardstick']['median_ms']:10.3f} "
            f"{res['yardstick']['p90_ms']:8.3f}  (a fixed conv: compare runs by the ratio to it)"
        )
    if res.get("cpu_steal_fraction") is not None:
        steal = 100 * res["cpu_steal_fraction"]
        lines.append(
            f"CPU time stolen by the hypervisor during the run: {steal:.1f} % "
            "(on a shared VM timings drift with it)"
        )
    if "best" in res:
        verdict = "meets" if res["meets_target"] else "misses"
        lines.append(
            f"best TFM step: {res['best']} {res['best_median_ms']:.2f} ms median - {verdict} "
            f"the {res['target_ms']:.0f} ms target"
        )
    if any(v in res["variants"] for v in LOCATION):
        lines.append(
            f"location: the CLM on the new frame + the location predictor (context "
            f"{res['locpred_context']}, numpy, as d-FPC runs predictor=location); "
            "location_onnxruntime: its exported graph (locpred.onnx) alone"
        )
    return "\n".join(lines)


def cpu_times() -> list[int] | None:
    """The machine's aggregate CPU times from /proc/stat (Linux), or None."""
    try:
        with open("/proc/stat") as f:
            return [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None


def steal_fraction(before: list[int] | None, after: list[int] | None) -> float | None:
    """Share of the CPU time between two :func:`cpu_times` readings that the hypervisor gave
    to other guests ("steal", field 8): on a shared VM, the reason timings drift."""
    if not before or not after or len(before) < 8 or len(after) < 8:
        return None
    d = [b - a for a, b in zip(before, after, strict=False)]
    total = sum(d[:8])
    return d[7] / total if total > 0 else None
