"""Membrane models compared: slide vs start offset, jump location, friction, shear, speed.

    python experiments/membrane_slide.py [--out DIR] [--quick]

Prints, for the pin lattice (``MembraneConfig(model="pins")``, the old finger's) and the sheared
shell (the default ``MembraneConfig()``):

1. open-loop zone-3 linear pushes started 0..6 mm apart along the cone axis (more than one pin
   pitch, 5 mm): the slide per offset, its spread (max - min) / mean in %, and where the largest
   per-frame jump sits, with the slope of that location against the start offset (1 = it moves
   with the stem; 0 or 2.5 = it sits at pad rows);
2. the slide in zones 1 / 2 / 3 and the fraction of frames in contact, and the shell's slide
   against its friction coefficient;
3. the marker shear of the shell when a rod on a mocap body is pressed 1.5 mm into the ridge and
   dragged along the generatrix (shear vs drag force, until gross slip), reversed, released;
4. the time of a whole push (physics + IK + 60 Hz images) for both models, single and cluster
   scene, in the same run: x real time and the ratio.

It writes ``membrane_slide.png`` (slide traces per offset, both models; the shear vs drag force).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from strawpush.core import constants as C
from strawpush.scene import MembraneConfig, SceneConfig, drag_rig
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.physics import Physics
from strawpush.task.push import PushTask, TaskOptions

GEOM = FingerGeometry()
PINS = MembraneConfig(model="pins")
SHEAR = MembraneConfig()  # the default membrane, the sheared shell
MODELS = {"pins": PINS, "shear": SHEAR}


@dataclass(frozen=True)
class MembraneOptions(TaskOptions):
    """TaskOptions with a whole membrane config (the task options carry only its stiffness; this
    one replaces the scene's membrane, stiffness included)."""

    membrane: MembraneConfig = PINS

    def scene_config(self) -> SceneConfig:
        cfg = super().scene_config()
        return replace(cfg, membrane=self.membrane)


def push(mem: MembraneConfig, zone: int = 3, offset: float = 0.0, scene_kind: str = "single"):
    """One open-loop linear push: (contact location per frame [mm], wall time [s], sim time)."""
    task = PushTask(
        MembraneOptions(zone=zone, contact_offset=offset, scene=scene_kind, membrane=mem)
    )
    loc = []
    t0 = time.perf_counter()
    task.observe()
    while task.k < task.trajectory.n_steps:
        loc.append(task.step(0.0).contact.location_mm)
    return np.asarray(loc), time.perf_counter() - t0, task.trajectory.n_steps / C.TACTILE_FPS


def slide(loc: np.ndarray) -> float:
    a = loc[np.isfinite(loc)]
    return float(a.max() - a.min())


def largest_jump_at(loc: np.ndarray) -> float:
    """Where the largest per-frame move starts [mm from the lens]."""
    d = np.abs(np.diff(loc))
    k = int(np.nanargmax(d))
    return float(loc[k])


def offsets_study(offsets_mm):
    out = {}
    for name, mem in MODELS.items():
        locs = [push(mem, 3, 1e-3 * o)[0] for o in offsets_mm]
        s = np.array([slide(x) for x in locs])
        j = np.array([largest_jump_at(x) for x in locs])
        slope = float(np.polyfit(offsets_mm, j, 1)[0])
        spread = 100 * (s.max() - s.min()) / s.mean()
        print(f"[{name}] slide per offset {list(offsets_mm)} mm: {np.round(s, 2).tolist()} mm")
        print(f"[{name}]   spread {spread:.1f} %   largest jump at {np.round(j, 1).tolist()} mm")
        print(f"[{name}]   jump location slope {slope:.2f} mm per mm of start offset")
        out[name] = locs
    return out


def zones_study():
    for name, mem in MODELS.items():
        row = []
        for zone in (1, 2, 3):
            loc = push(mem, zone)[0]
            row.append(
                f"zone {zone}: {slide(loc):.1f} mm ({np.isfinite(loc).mean():.2f} in contact)"
            )
        print(f"[{name}] open-loop slide  " + "  ".join(row))
    for f in (0.12, 0.2, 0.3, 0.5):
        s = [slide(push(replace(SHEAR, friction=f), z)[0]) for z in (1, 2, 3)]
        print(f"[shear] friction {f:.2f}: slide zones 1/2/3 = {'/'.join(f'{v:.1f}' for v in s)} mm")


class DragRig:
    """The fixed finger (arm held at home) and a drag rod (:mod:`strawpush.scene.drag_rig`)
    on the sheared shell; the rod is plant 0 so ``contact_state`` reports it."""

    def __init__(self, mem: MembraneConfig = SHEAR, rod_radius: float = 0.0015):
        spec, self.ridge = drag_rig.drag_rig_spec(mem, rod_radius)
        self.physics = Physics(spec.compile())
        self.rod = self.physics.model.body(drag_rig.DRAG_TARGET).mocapid[0]
        self.pins = GEOM.pins()
        self.rod_radius = rod_radius

    def place(self, depth: float, along: float) -> None:
        """Rod at ``depth`` [m] into the rest surface, ``along`` [m] down the generatrix."""
        self.physics.data.mocap_pos[self.rod] = drag_rig.rod_target(
            self.ridge, self.rod_radius, depth, along
        )

    def shear(self) -> tuple[float, float]:
        """(patch shear along the generatrix [m], friction force on the shell along it [N])."""
        sh = drag_rig.patch_shear(self.physics.pin_displacement(), self.pins)
        _, _, friction = self.physics.shell.contacts(self.physics.data)
        f_ax = float(friction.sum(axis=0) @ self.ridge.axial) if len(friction) else 0.0
        return sh, f_ax

    def run(self, path_m, depth_m, substeps: int = 3):
        """Follow (along, depth) per 60 Hz frame.

        Rows: along, depth, shear, friction along the generatrix, in contact."""
        ph = self.physics
        ph.reset()
        rows = []
        for a, dp in zip(path_m, depth_m, strict=True):
            self.place(dp, a)
            ph.step(substeps)
            sh, fa = self.shear()
            rows.append((a, dp, sh, fa, ph.contact_state().in_contact))
        return np.asarray(rows, dtype=float)


def drag_protocol(n_press=30, n_hold=20, n_drag=90, drag=0.004, depth=0.0015):
    """Press, hold, drag +drag, back to -drag, return to 0, release: (along, depth) per frame."""
    a = np.concatenate(
        [
            np.zeros(n_press + n_hold),
            np.linspace(0, drag, n_drag),
            np.linspace(drag, -drag, 2 * n_drag),
            np.linspace(-drag, -drag, n_hold),
            np.full(n_press + n_hold, -drag),
        ]
    )
    d = np.concatenate(
        [
            np.linspace(-0.001, depth, n_press),
            np.full(n_hold + 3 * n_drag + n_hold, depth),
            np.linspace(depth, -0.002, n_press),
            np.full(n_hold, -0.002),
        ]
    )
    return a, d


def shear_study():
    rig = DragRig()
    a, d = drag_protocol()
    rows = rig.run(a, d)
    k = 30 + 20  # start of the drag
    fwd = rows[k : k + 90]
    print("[shear] rod 3 mm, pressed 1.5 mm, dragged 4 mm along the generatrix at 2.7 mm/s:")
    for i in range(0, 90, 10):
        r = fwd[i]
        print(
            f"[shear]   rod at {1000 * r[0]:5.2f} mm  friction {r[3]:+.3f} N  "
            f"patch shear {1000 * r[2]:+.3f} mm"
        )
    back = rows[k + 90 : k + 270]
    print(
        f"[shear]   reversed drag: shear {1000 * back[-1, 2]:+.3f} mm at friction "
        f"{back[-1, 3]:+.3f} N; after release {1000 * rows[-1, 2]:+.4f} mm "
        f"(in contact: {bool(rows[-1, 4])})"
    )
    free = DragRig(replace(SHEAR, friction=0.0)).run(a, d)
    print(f"[shear]   frictionless membrane: max |shear| {1000 * np.abs(free[:, 2]).max():.4f} mm")
    return rows


def speed_study(repeats=5):
    """x real time of each model, the models alternated within each repeat (so a load that
    comes and goes hits both alike), best of ``repeats``; run it on one free core
    (``taskset -c 0``)."""
    for kind in ("single", "cluster"):
        walls: dict[str, list[float]] = {name: [] for name in MODELS}
        for mem in MODELS.values():
            push(mem, 3, scene_kind=kind)  # build and cache the model first
        for _ in range(repeats):
            for name, mem in MODELS.items():
                _, w, sim = push(mem, 3, scene_kind=kind)
                walls[name].append(w)
        rt = {name: sim / min(w) for name, w in walls.items()}
        for name in MODELS:
            best = min(walls[name])
            print(f"[{name}] {kind}: {best:.3f} s per {sim:.2f} s push = {rt[name]:.1f}x RT")
        print(f"[speed] {kind}: shear / pins = {rt['shear'] / rt['pins']:.2f}x")


def plot(locs, offsets_mm, rows, out: Path) -> None:
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    for i, name in enumerate(("pins", "shear")):
        for o, loc in zip(offsets_mm, locs[name], strict=True):
            t = np.arange(len(loc)) / C.TACTILE_FPS
            ax[i].plot(t, loc, label=f"start +{o} mm")
        for r in GEOM.row_x():
            ax[i].axhline(1000 * r, color="0.85", lw=0.6, zorder=0)
        ax[i].set(title=f"{name}: zone-3 linear push", xlabel="t [s]", ylabel="contact [mm]")
        ax[i].legend(fontsize=7)
    ax[2].plot(rows[:, 3], 1000 * rows[:, 2], ".-", ms=2)
    ax[2].set(title="shell: patch shear vs friction force", xlabel="friction along generatrix [N]")
    ax[2].set_ylabel("marker shear along generatrix [mm]")
    fig.tight_layout()
    fig.savefig(out / "membrane_slide.png", dpi=110)
    print(f"wrote {out / 'membrane_slide.png'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("experiments/out"))
    ap.add_argument("--quick", action="store_true", help="fewer offsets, no friction sweep")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    offsets = [0, 2, 4, 6] if args.quick else [0, 1, 2, 3, 4, 5, 6]
    locs = offsets_study(offsets)
    if not args.quick:
        zones_study()
    rows = shear_study()
    speed_study(1 if args.quick else 5)
    plot(locs, offsets, rows, args.out)


if __name__ == "__main__":
    main()
