"""Tactile images rendered with MuJoCo's offscreen OpenGL camera (the ``offscreen`` backend).

:class:`OffscreenTactileRenderer` is the analytic :class:`~strawpush.sim.tactile.TactileRenderer`
(``render(travel)``, ``reference``, its ``dots``, ``lens`` and background) with its own marker
layer: the same dot field (:mod:`strawpush.sim.dots`) through the same lens
(:class:`~strawpush.sim.tactile.FisheyeLens`), drawn by OpenGL in a small private MuJoCo model of
the finger's inside - one mocap body per dot carrying a thin white disc that faces the camera,
narrowed around the axis by ``sin(alpha) / alpha`` so that the fisheye images it as the analytic
circle, and the LED ``tactile_led`` at the camera ``tactile_cam`` with the analytic brightness
law. The marker layer (coverage times irradiance on black, rendered through a pinhole covering
the fisheye's field and remapped onto the fisheye) is mapped through ``marker_color`` and
composited over the analytic background by :meth:`TactileRenderer.compose`. docs/tactile.md
("Two backends") gives the steps, why each is so and where the two backends differ (overlapping
dots at the tip of the ``pins`` pattern).

Needs an OpenGL context without a display: ``MUJOCO_GL=egl`` or ``MUJOCO_GL=osmesa``. Whether
one can be made is probed once in a child process (:mod:`strawpush.core.gl`); without one the
constructor raises a one-line ConfigError that names the ``analytic`` backend, which needs none.
"""

from __future__ import annotations

import cv2
import mujoco
import numpy as np

from strawpush.core import constants as C
from strawpush.core.config import check_int
from strawpush.core.errors import ConfigError
from strawpush.core.gl import require_offscreen_gl
from strawpush.scene.finger import FingerGeometry
from strawpush.sim.tactile import TactileRenderer, TactileStyle

__all__ = ["RENDER_BACKENDS", "OffscreenTactileRenderer"]

#: tactile image backends: analytic (NumPy splatting, no GL) | offscreen (MuJoCo OpenGL);
#: :meth:`strawpush.task.finger.Finger.make_renderer` picks one
RENDER_BACKENDS = ("analytic", "offscreen")
_SIDES = 12  # disc polygon sides
_DISC_THICKNESS = 1e-5  # [m]
_MAX_ANGLE = np.deg2rad(80.0)  # a pinhole cannot cover rays beyond this from the axis


class OffscreenTactileRenderer(TactileRenderer):
    """Pin travels -> tactile images rendered by MuJoCo's offscreen OpenGL camera: the analytic
    renderer (its dots, lens, background and interface) with the marker layer drawn by OpenGL.

    Args:
        geometry: finger geometry (pin grid).
        style: appearance and dot pattern (the analytic backend's :class:`TactileStyle`).
        supersample: render and resample at this many times the image's pixel density (1-8).
    """

    def __init__(
        self,
        geometry: FingerGeometry | None = None,
        style: TactileStyle | None = None,
        supersample: int = 3,
    ):
        supersample = check_int("supersample", supersample, 1, 8)
        super().__init__(geometry, style)
        seen = float(np.rad2deg(self.lens.max_angle()))
        if seen > np.rad2deg(_MAX_ANGLE):
            raise ConfigError(
                f"offscreen tactile backend: the lens sees rays {seen:.0f} deg from its axis"
                f", more than a pinhole render covers "
                f"({np.rad2deg(_MAX_ANGLE):.0f}); narrow tactile.fov_half_angle or use the "
                "analytic backend"
            )
        self.supersample = supersample
        self._setup_maps()
        self._model, self._data, self._renderer = self._make_gl()

    def close(self) -> None:
        """Free the OpenGL context (also done when the renderer is garbage-collected)."""
        self._renderer.close()

    # --- frame --------------------------------------------------------------------------------
    def _render_clean(self, travel: np.ndarray) -> np.ndarray:
        pts = self.dots.positions(travel)
        d = self._data
        d.mocap_pos[:] = pts
        d.mocap_quat[:] = _disc_quats(pts, self._cam)
        mujoco.mj_kinematics(self._model, d)
        mujoco.mj_camlight(self._model, d)  # the LED's world direction
        r = self._renderer
        r.update_scene(d, camera=C.FINGER_CAMERA)
        for cam in r.scene.camera:
            cam.pos[:] = self._cam
            cam.forward[:] = (1.0, 0.0, 0.0)
            cam.up[:] = (0.0, 1.0, 0.0)
            cam.frustum_center, cam.frustum_width = self._frustum[0], self._frustum[1]
            cam.frustum_bottom, cam.frustum_top = self._frustum[2], self._frustum[3]
            cam.frustum_near, cam.frustum_far = self._near, self._far
        r.render(out=self._pinhole)
        # the white-lit layer is grey: one channel carries it
        fine = cv2.remap(self._pinhole[..., 1], self._map_u, self._map_v, cv2.INTER_LINEAR)
        s = self.style.size
        level = cv2.resize(fine, (s, s), interpolation=cv2.INTER_AREA)
        return self.compose(level)

    # --- set-up -------------------------------------------------------------------------------
    def _setup_maps(self) -> None:
        """The pinhole that covers every fisheye sub-pixel's ray, and the remap tables."""
        s, k = self.style.size, self.supersample
        sub = (np.arange(s * k) + 0.5) / k
        uu, vv = np.meshgrid(sub, sub)
        ray = self.lens.rays(np.stack([uu, vv], axis=-1))
        tx, ty = ray[..., 2] / ray[..., 0], ray[..., 1] / ray[..., 0]  # right = +z, up = +y
        x0, x1, y0, y1 = tx.min(), tx.max(), ty.min(), ty.max()
        dens = k * self.lens.f  # pinhole px per unit tangent: >= the fisheye's density
        w, h = int(np.ceil(dens * (x1 - x0))) + 2, int(np.ceil(dens * (y1 - y0))) + 2
        x0, y1 = x0 - 1.0 / dens, y1 + 1.0 / dens
        x1, y0 = x0 + w / dens, y1 - h / dens
        self._pin_size = (w, h)
        self._map_u = ((tx - x0) * dens - 0.5).astype(np.float32)
        self._map_v = ((y1 - ty) * dens - 0.5).astype(np.float32)  # row 0 = top
        g = self.geometry
        self._cam = np.array([self.lens.camera_x, 0.0, 0.0])
        self._near = 0.25 * (g.x_base - self.lens.camera_x)
        self._far = 2.0 * (g.x_tip - self.lens.camera_x) + 0.05
        n = self._near
        self._frustum = (0.5 * n * (x0 + x1), 0.5 * n * (x1 - x0), n * y0, n * y1)
        self._pinhole = np.empty((h, w, 3), np.uint8)

    def _make_gl(self):
        require_offscreen_gl("the offscreen tactile backend (the analytic one needs no OpenGL)")
        model = mujoco.MjModel.from_xml_string(self._xml())
        w, h = self._pin_size
        return model, mujoco.MjData(model), mujoco.Renderer(model, h, w, max_geom=self.n_dots + 8)

    def _xml(self) -> str:
        """The finger's inside as a small MJCF model (finger frame = world frame)."""
        st, lens = self.style, self.lens
        w, h = self._pin_size
        cam = f"{lens.camera_x:.9g} 0 0"
        q = 1.0 / (st.led_gain * st.marker_ref_dist**2)  # inverse square scaled to led_gain
        meshes, dots = _disc_meshes(self)
        return f"""<mujoco model="tactile_optics">
  <compiler balanceinertia="true"/>
  <visual><quality shadowsize="0" offsamples="0"/>
    <headlight active="0" ambient="0 0 0" diffuse="0 0 0" specular="0 0 0"/>
    <global offwidth="{w}" offheight="{h}"/><rgba fog="0 0 0 1" haze="0 0 0 1"/></visual>
  <asset><material name="white" rgba="1 1 1 1" specular="0" shininess="0" reflectance="0"/>
    {meshes}</asset>
  <worldbody>
    <camera name="{C.FINGER_CAMERA}" pos="{cam}" xyaxes="0 0 1 0 1 0"/>
    <light name="{C.FINGER_LIGHT}" pos="{cam}" dir="1 0 0" castshadow="false" cutoff="90"
      exponent="{st.led_beam_power:.6g}" attenuation="0 0 {q:.9g}" diffuse="1 1 1"
      ambient="0 0 0" specular="0 0 0"/>
    {dots}
  </worldbody>
</mujoco>"""


def _disc_meshes(analytic: TactileRenderer) -> tuple[str, str]:
    """MJCF mesh assets and mocap bodies of the dots: flat polygons (local x: radial in the
    image, y: around the axis, +z: toward the camera) that the lens images as the analytic
    backend's circles (the polygon's area is the circle's)."""
    lens, pts = analytic.lens, analytic.dots.rest
    dist = lens.distance(pts)
    alpha = np.arccos(np.clip((pts[:, 0] - lens.camera_x) / dist, -1.0, 1.0))
    squeeze = np.sinc(alpha / np.pi)  # sin(alpha) / alpha
    poly = np.sqrt(np.pi / (0.5 * _SIDES * np.sin(2 * np.pi / _SIDES)))
    radial = analytic.dot_radius_px(pts) * dist / lens.f * poly  # imaged radius -> metres
    ang = 2 * np.pi * np.arange(_SIDES) / _SIDES
    faces = " ".join(f"0 {j} {j + 1}" for j in range(1, _SIDES - 1))
    meshes, dots = [], []
    for i, (a, b) in enumerate(zip(radial, radial * squeeze, strict=True)):
        ring = np.stack([a * np.cos(ang), b * np.sin(ang), np.zeros(_SIDES)], axis=1)
        v = np.concatenate([ring, ring - [0.0, 0.0, _DISC_THICKNESS]])
        verts = " ".join(f"{t:.9g}" for t in v.ravel())
        meshes.append(f'<mesh name="dot{i}" vertex="{verts}" face="{faces}" inertia="shell"/>')
        dots.append(
            f'<body mocap="true"><geom type="mesh" mesh="dot{i}" material="white" contype="0" '
            'conaffinity="0"/></body>'
        )
    return "\n    ".join(meshes), "\n    ".join(dots)


def _disc_quats(pts: np.ndarray, cam: np.ndarray) -> np.ndarray:
    """Quaternions (w, x, y, z) of the discs at ``pts``: local +z toward the camera at
    ``cam``, local x radial in the image (away from the optical axis)."""
    n = cam - pts
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    perp = pts.copy()
    perp[:, 0] = 0.0
    rho = np.linalg.norm(perp, axis=1, keepdims=True)
    perp = np.where(rho > 1e-9, perp / np.maximum(rho, 1e-12), (0.0, 1.0, 0.0))  # on the axis
    ex = perp - np.einsum("ij,ij->i", perp, n)[:, None] * n
    ex /= np.linalg.norm(ex, axis=1, keepdims=True)
    return _mat2quat(np.stack([ex, np.cross(n, ex), n], axis=2))


def _mat2quat(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices (n, 3, 3), vectorised (the largest
    of the four candidate components is taken, so every branch is well conditioned)."""
    t = np.stack(
        [
            1 + m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2],
            1 + m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2],
            1 - m[:, 0, 0] + m[:, 1, 1] - m[:, 2, 2],
            1 - m[:, 0, 0] - m[:, 1, 1] + m[:, 2, 2],
        ],
        axis=1,
    )
    k = t.argmax(1)
    s = 0.5 / np.sqrt(t[np.arange(len(m)), k])
    a, b, c = m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]
    d, e, f = m[:, 0, 1] + m[:, 1, 0], m[:, 0, 2] + m[:, 2, 0], m[:, 1, 2] + m[:, 2, 1]
    tk = t[np.arange(len(m)), k]
    q = np.select(
        [k[:, None] == 0, k[:, None] == 1, k[:, None] == 2],
        [
            np.stack([tk, a, b, c], 1),
            np.stack([a, tk, d, e], 1),
            np.stack([b, d, tk, f], 1),
        ],
        np.stack([c, e, f, tk], 1),
    )
    return q * s[:, None]
