"""ElSpider names, geometry and model loading (paper Sec. III-C, Table 2).

Every name and geometric constant of the robot is defined here once; the MJCF in
``assets/elspider/`` uses the same numbers (its README lists their sources).

Conventions:
    * World frame: x forward, y left, z up.
    * Leg frame: origin at the coxa joint on the trunk rim, x radial (outwards), z up.
    * Joint zero (``home``): coxa radial, thigh horizontal, shank vertical (pointing down).
    * Positive thigh and shank angles rotate about the leg's +y axis, i.e. a positive thigh angle
      lowers the knee and a positive shank angle swings the foot towards the trunk.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from hexapod_env.checks import check_real
from hexapod_env.model.terrain import Course, RoughGround, Terrain
from hexapod_env.resources import ASSETS

ASSET_DIR = ASSETS / "elspider"
ROBOT_XML = ASSET_DIR / "elspider.xml"
SCENE_XML = ASSET_DIR / "scene.xml"

LEG_NAMES: tuple[str, ...] = ("LF", "LM", "LH", "RF", "RM", "RH")
"""Legs in the paper's order: left front/middle/hind, right front/middle/hind."""
JOINT_TYPES: tuple[str, ...] = ("coxa", "thigh", "shank")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{jt}" for leg in LEG_NAMES for jt in JOINT_TYPES)
N_LEGS = len(LEG_NAMES)
N_JOINTS = len(JOINT_NAMES)

MOUNT_ANGLE_DEG: dict[str, float] = {
    "LF": 30.0,
    "LM": 90.0,
    "LH": 150.0,
    "RF": -30.0,
    "RM": -90.0,
    "RH": -150.0,
}
"""Leg mounting angle about the trunk z axis [deg] (DESIGN section 1)."""

JOINT_RANGE: dict[str, tuple[float, float]] = {
    "coxa": (-0.785398, 0.785398),
    "thigh": (-1.308997, 1.308997),
    "shank": (-1.570796, 1.570796),
}
"""Joint position limits per joint type [rad] (±45°, ±75°, ±90°); the MJCF uses the same."""


@dataclass(frozen=True)
class Geometry:
    """Link lengths and masses of Table 2.

    Attributes:
        trunk_radius: Radius of the trunk rim where the coxa joints sit [m].
        trunk_height: Height of the trunk cylinder (not in the paper; chosen) [m].
        coxa_length: Coxa link length [m].
        thigh_length: Thigh link length [m].
        shank_length: Shank link length, knee to foot centre [m].
        foot_radius: Radius of the spherical foot [m].
        trunk_mass: [kg]. coxa_mass: [kg]. thigh_mass: [kg]. shank_mass: [kg]. foot_mass: [kg].
    """

    trunk_radius: float = 0.4
    trunk_height: float = 0.2
    coxa_length: float = 0.18
    thigh_length: float = 0.5
    shank_length: float = 0.5
    foot_radius: float = 0.025
    trunk_mass: float = 121.9
    coxa_mass: float = 3.6
    thigh_mass: float = 22.0
    shank_mass: float = 7.2
    foot_mass: float = 0.2

    @property
    def total_mass(self) -> float:
        """Total robot mass [kg] (Table 2: 319.9 kg; the paper's text says ~330 kg)."""
        leg = self.coxa_mass + self.thigh_mass + self.shank_mass + self.foot_mass
        return self.trunk_mass + N_LEGS * leg

    @property
    def home_height(self) -> float:
        """Trunk-centre height above flat ground in the ``home`` stance [m]."""
        return self.shank_length + self.foot_radius


GEOMETRY = Geometry()


def joint_limits() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper position limits of all 18 joints in :data:`JOINT_NAMES` order [rad]."""
    lo = np.array([JOINT_RANGE[jt][0] for _ in LEG_NAMES for jt in JOINT_TYPES])
    hi = np.array([JOINT_RANGE[jt][1] for _ in LEG_NAMES for jt in JOINT_TYPES])
    return lo, hi


def leg_index(leg: str) -> int:
    """Index of a leg in :data:`LEG_NAMES`.

    Raises:
        ValueError: if ``leg`` is not one of LF LM LH RF RM RH.
    """
    try:
        return LEG_NAMES.index(leg)
    except ValueError:
        raise ValueError(f"leg must be one of {LEG_NAMES}, got {leg!r}") from None


def leg_indices(legs) -> list[int]:
    """Indices of several legs, validating every name (see :func:`leg_index`)."""
    return [leg_index(leg) for leg in legs]


def mount_rotation(leg: str) -> np.ndarray:
    """Rotation from a leg frame to the trunk frame (about z by the mounting angle)."""
    a = np.deg2rad(MOUNT_ANGLE_DEG[LEG_NAMES[leg_index(leg)]])
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mount_position(leg: str, geometry: Geometry = GEOMETRY) -> np.ndarray:
    """Coxa-joint position in the trunk frame [m]."""
    return mount_rotation(leg)[:, 0] * geometry.trunk_radius


MAX_SLOPE_DEG = 30.0
"""Steepest terrain the scene is built for [deg] (the paper studies 0–20°)."""


def check_slope(slope_deg: float) -> float:
    """Validate a terrain slope [deg] (0–30) and return it as float."""
    return check_real("slope_deg", slope_deg, 0.0, MAX_SLOPE_DEG, unit="deg")


def check_friction(friction: float) -> float:
    """Validate a Coulomb friction coefficient (0, 2] and return it as float."""
    return check_real("friction", friction, 0.0, 2.0, low_open=True)


def terrain_rotation(slope_deg: float) -> np.ndarray:
    """Rotation of the terrain frame (x uphill, z along the normal) in the world.

    The slope rises along world +x: the normal is (-sin a, 0, cos a).
    """
    a = np.deg2rad(check_slope(slope_deg))
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def terrain_normal(slope_deg: float) -> np.ndarray:
    """Unit terrain normal in the world frame."""
    return terrain_rotation(slope_deg)[:, 2].copy()


def scene_xml(slope_deg: float = 0.0, friction: float = 0.8, course: Terrain | None = None) -> str:
    """MJCF text of a scene: the robot over a plane tilted by ``slope_deg`` about y, or over a
    terrain course.

    Args:
        slope_deg: Terrain slope, uphill towards +x [deg], within [0, 30]; must be 0 with a
            course.
        friction: Coulomb friction coefficient of the ground, within (0, 2].
        course: A :class:`~hexapod_env.model.terrain.Course` or
            :class:`~hexapod_env.model.terrain.RoughGround`; None or a flat one keeps the
            plane (the same text as without it). Otherwise the plane is replaced by one box
            per segment, a flat lead-in box before the course and a flat run-out after it
            (:func:`course_geoms`), or for rough ground by a heightfield over the plane
            (:func:`rough_geoms`; its heights are written by :func:`load_model`), all with the
            plane's material, contact settings and friction.

    Raises:
        ValueError: for a slope or friction out of range, or a slope with a course.
    """
    slope = check_slope(slope_deg)
    mu = check_friction(friction)
    template = SCENE_XML.read_text()
    if course is not None and not course.is_plane:
        if slope != 0.0:
            raise ValueError(f"slope_deg must be 0 with a terrain course, got {slope_deg!r}")
        start = template.index('<geom name="floor"')
        end = template.index("/>", start) + 2
        if isinstance(course, RoughGround):
            asset, geoms = rough_geoms(course, mu)
            template = template.replace("</asset>", f"  {asset}\n  </asset>", 1)
            start = template.index('<geom name="floor"')
            end = template.index("/>", start) + 2
            return template[:start] + geoms + template[end:]
        return template[:start] + course_geoms(course, mu) + template[end:]
    # The robot file sets compiler angle="radian", which applies to the whole scene.
    tilt = -np.deg2rad(slope)
    return template.replace('euler="0 0 0"', f'euler="0 {tilt:.17g} 0"', 1).replace(
        'friction="0.8 0.005 0.0001"', f'friction="{mu:.12g} 0.005 0.0001"', 1
    )


COURSE_RUN = 50.0
"""Length of the flat boxes before and after a course's segments [m]."""
COURSE_HALF_WIDTH = 5.0
"""Half-width of the course boxes along y [m]."""
COURSE_THICKNESS = 0.5
"""Thickness of the course boxes below their top face [m]."""


def course_geoms(course: Course, friction: float) -> str:
    """MJCF geoms of a course: one box per planar piece, its top face the piece.

    The pieces are the flat lead-in (``floor``, :data:`COURSE_RUN` long, ending at the
    course's start), each segment (``floor_1``, ``floor_2``, ...) and the flat run-out. Boxes
    of neighbouring pieces meet along the kink line, so the ground is continuous in height.
    """
    xs = [course.breaks[0] - COURSE_RUN, *course.breaks.tolist(), course.end + COURSE_RUN]
    zs = [0.0, *course.heights.tolist(), float(course.heights[-1])]
    geoms = []
    for i in range(len(xs) - 1):
        dx, dz = xs[i + 1] - xs[i], zs[i + 1] - zs[i]
        angle = np.arctan2(dz, dx)
        length = np.hypot(dx, dz)
        # Box centre: the top face's midpoint moved half the thickness along -normal.
        normal = (-np.sin(angle), np.cos(angle))
        cx = 0.5 * (xs[i] + xs[i + 1]) - 0.5 * COURSE_THICKNESS * normal[0]
        cz = 0.5 * (zs[i] + zs[i + 1]) - 0.5 * COURSE_THICKNESS * normal[1]
        name = "floor" if i == 0 else f"floor_{i}"
        geoms.append(
            f'<geom name="{name}" type="box" size="{0.5 * length:.17g} {COURSE_HALF_WIDTH:g} '
            f'{0.5 * COURSE_THICKNESS:g}" pos="{cx:.17g} 0 {cz:.17g}" euler="0 {-angle:.17g} 0" '
            f'material="groundplane" condim="3" priority="1" '
            f'friction="{friction:.12g} 0.005 0.0001"/>'
        )
    return "\n    ".join(geoms)


ROUGH_BASE = 0.2
"""Depth of the rough ground's heightfield below its lowest point [m]."""


def rough_geoms(ground: RoughGround, friction: float) -> tuple[str, str]:
    """MJCF ``(asset, geoms)`` of rough ground: the heightfield ``rough`` (heights written
    after compiling, :func:`write_rough_heights`) as the geom ``floor``, covering
    :meth:`~hexapod_env.model.terrain.RoughGround.grid`'s extent (no ground beyond it)."""
    x, y, z = ground.grid()
    lo, hi = float(z.min()), float(z.max())
    rx, ry = 0.5 * (x[-1] - x[0]), 0.5 * (y[-1] - y[0])
    top = max(hi - lo, 1e-6)
    asset = (
        f'<hfield name="rough" nrow="{len(y)}" ncol="{len(x)}" '
        f'size="{rx:.17g} {ry:.17g} {top:.17g} {ROUGH_BASE:g}"/>'
    )
    contact = f'condim="3" priority="1" friction="{friction:.12g} 0.005 0.0001"'
    geoms = (
        f'<geom name="floor" type="hfield" hfield="rough" pos="{0.5 * (x[0] + x[-1]):.17g} 0 '
        f'{lo:.17g}" material="groundplane" {contact}/>'
    )
    return asset, geoms


def write_rough_heights(model: mujoco.MjModel, ground: RoughGround) -> None:
    """Write rough ground's heights into the compiled heightfield ``rough`` (rows along y,
    columns along x, as a fraction of its elevation range)."""
    _, _, z = ground.grid()
    lo, hi = z.min(), z.max()
    i = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_HFIELD, "rough"))
    start, n = model.hfield_adr[i], model.hfield_nrow[i] * model.hfield_ncol[i]
    model.hfield_data[start : start + n] = ((z - lo) / max(hi - lo, 1e-6)).ravel()


def ground_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Ids of the ground's geoms: ``floor`` and, over a course, ``floor_1``, ``floor_2``, ..."""
    ids = []
    while True:
        name = "floor" if not ids else f"floor_{len(ids)}"
        i = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name))
        if i < 0:
            break
        ids.append(i)
    if not ids:
        raise ValueError("model has no ground geom named 'floor'")
    return np.array(ids, dtype=int)


@functools.lru_cache(maxsize=32)
def _compiled(slope_deg: float, friction: float, course: Terrain | None = None) -> mujoco.MjModel:
    assets = {"elspider.xml": ROBOT_XML.read_bytes()}
    if course is None:
        return mujoco.MjModel.from_xml_string(scene_xml(slope_deg, friction), assets)
    model = mujoco.MjModel.from_xml_string(scene_xml(slope_deg, friction, course), assets)
    if isinstance(course, RoughGround):
        write_rough_heights(model, course)
    return model


def load_model(
    slope_deg: float = 0.0, friction: float = 0.8, course: Terrain | None = None
) -> mujoco.MjModel:
    """Compile the scene for a slope and friction (or a course) into a fresh
    :class:`mujoco.MjModel`.

    Compilation is cached; each call returns an independent copy. The flat course compiles
    the plane scene itself.
    """
    if course is not None and not isinstance(course, Course | RoughGround):
        raise TypeError(
            f"course must be a Course, a RoughGround or None, got {type(course).__name__}"
        )
    if course is not None and course.is_plane:
        course = None
    return _compiled(check_slope(slope_deg), check_friction(friction), course).__copy__()


def home_qpos(model: mujoco.MjModel, slope_deg: float = 0.0, x: float = 0.0) -> np.ndarray:
    """Free-joint and joint positions of the ``home`` stance standing on the terrain.

    The trunk is aligned with the terrain frame (pitched nose-up on a slope) and its centre
    sits :attr:`Geometry.home_height` above the plane along the normal, at distance ``x`` [m]
    along the slope from the origin.
    """
    rot = terrain_rotation(slope_deg)
    qpos = model.key("home").qpos.copy()
    qpos[0:3] = rot @ np.array([x, 0.0, GEOMETRY.home_height])
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    qpos[3:7] = quat
    return qpos


class RobotIndex:
    """Named index look-ups into a compiled model (resolved once, by name).

    Attributes:
        joint_qpos: qpos address of each joint in :data:`JOINT_NAMES` order.
        joint_dof: qvel address of each joint.
        actuator: actuator id of each joint's motor.
        foot_site: site id of each foot, in :data:`LEG_NAMES` order.
        foot_geom: geom id of each foot sphere.
        trunk_body: body id of the trunk.
    """

    def __init__(self, model: mujoco.MjModel):
        def ids(kind, names):
            out = np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=int)
            if (out < 0).any():
                missing = [n for n, i in zip(names, out, strict=True) if i < 0]
                raise ValueError(f"model lacks {kind.name} {missing}")
            return out

        joints = ids(mujoco.mjtObj.mjOBJ_JOINT, JOINT_NAMES)
        self.joint_qpos = model.jnt_qposadr[joints].copy()
        self.joint_dof = model.jnt_dofadr[joints].copy()
        self.actuator = ids(mujoco.mjtObj.mjOBJ_ACTUATOR, JOINT_NAMES)
        self.foot_site = ids(mujoco.mjtObj.mjOBJ_SITE, [f"{leg}_foot" for leg in LEG_NAMES])
        self.foot_geom = ids(mujoco.mjtObj.mjOBJ_GEOM, [f"{leg}_foot" for leg in LEG_NAMES])
        self.trunk_body = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "trunk"))
        self._leg_of_geom = {int(g): i for i, g in enumerate(self.foot_geom)}
        # The controller relies on the canonical layout: free joint first, then legs in order.
        expected = np.arange(7, 7 + N_JOINTS)
        if not np.array_equal(self.joint_qpos, expected) or not np.array_equal(
            self.joint_dof, expected - 1
        ):
            raise ValueError("model joints are not in LEG_NAMES x JOINT_TYPES order")
        if not np.array_equal(self.actuator, np.arange(N_JOINTS)):
            raise ValueError("model actuators are not in JOINT_NAMES order")

    def feet_in_contact(self, data: mujoco.MjData) -> np.ndarray:
        """1.0 for each foot in a contact of ``data``, else 0.0, (6,) in :data:`LEG_NAMES`
        order."""
        flags = np.zeros(N_LEGS)
        legs = self._leg_of_geom
        for geom in data.contact.geom.ravel().tolist():
            leg = legs.get(geom)
            if leg is not None:
                flags[leg] = 1.0
        return flags
