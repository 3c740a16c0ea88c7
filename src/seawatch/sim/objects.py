"""Catalogue of simulated object types and their geometry.

Each object type is made of a few analytic *primitives* in the object's own frame (x forward,
y left, z up, origin at the waterline below the object's centre):

* ``frustum``: a vertical truncated cone (``radius_bottom``, ``radius_top``, ``z0``..``z1``);
  a cylinder when both radii are equal, a cone when the top radius is 0;
* ``sphere``: ``radius`` about ``center``;
* ``prism``: a horizontal polygon (``polygon``, ``K x 2``, counter-clockwise) extruded from
  ``z0`` to ``z1``; boxes, boat hulls, sign panels, piers and land are prisms.

The same primitives serve every sensor: the camera renders their tessellation
(:func:`primitive_mesh`), the lidar intersects rays with them exactly, the radars use their
extent and the type's cross-section. A sign additionally carries a ``symbol`` (triangle, circle
or cross) painted on the panel's faces.

The 16 target types are those of the WAM-V paper (section III.E: red, green, blue, black,
white and yellow buoys; red, green and blue triangle, circle and cross signs) plus a generic
``float``; the other types are boat, sailboat, kayak, ship, swimmer, bottle, can, foam_box and pillar. Land is
not a catalogue type: land polygons come from the scenario (see ``world.LandMass``).

Radar cross-sections are typical X-band values (ITU-R M.1313 and the IMO/IEC 62388 reference
targets: a 10 m2 small boat, 100+ m2 ship); the 77 GHz values are smaller for small objects
(a PET bottle is about 0.01 m2). Lidar reflectivity is the fraction of the emitted power
returned by a Lambertian surface (0..1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Primitive",
    "ObjectType",
    "CATALOGUE",
    "TARGET_TYPES",
    "object_type",
    "primitive_mesh",
    "type_names",
]

Colour = tuple[float, float, float]

RED: Colour = (0.80, 0.08, 0.06)
GREEN: Colour = (0.05, 0.55, 0.15)
BLUE: Colour = (0.05, 0.20, 0.75)
BLACK: Colour = (0.05, 0.05, 0.06)
WHITE: Colour = (0.92, 0.92, 0.90)
YELLOW: Colour = (0.95, 0.80, 0.05)
ORANGE: Colour = (0.95, 0.40, 0.05)
GREY: Colour = (0.55, 0.55, 0.55)
DARK_GREY: Colour = (0.30, 0.30, 0.32)
SILVER: Colour = (0.75, 0.76, 0.78)
HULL_WHITE: Colour = (0.85, 0.86, 0.87)
WOOD: Colour = (0.45, 0.33, 0.22)
SKIN: Colour = (0.85, 0.62, 0.50)
CLEAR_PLASTIC: Colour = (0.75, 0.82, 0.85)


@dataclass(frozen=True)
class Primitive:
    """One analytic solid in the object frame; see the module docstring."""

    kind: str
    colour: Colour
    z0: float = 0.0
    z1: float = 1.0
    radius_bottom: float = 0.0
    radius_top: float = 0.0
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    polygon: tuple[tuple[float, float], ...] = ()
    symbol: str | None = None
    symbol_colour: Colour | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("frustum", "sphere", "prism"):
            raise ValueError(f"Primitive.kind: unknown primitive {self.kind!r}")
        if self.kind == "sphere" and self.radius <= 0:
            raise ValueError("Primitive.radius: a sphere needs a radius > 0")
        if self.kind in ("frustum", "prism") and self.z1 <= self.z0:
            raise ValueError("Primitive.z1: must be above z0")
        if self.kind == "frustum" and (self.radius_bottom < 0 or self.radius_top < 0 or
                                       self.radius_bottom + self.radius_top <= 0):
            raise ValueError("Primitive.radius_bottom/top: need radii >= 0, not both 0")
        if self.kind == "prism" and len(self.polygon) < 3:
            raise ValueError("Primitive.polygon: a prism needs at least 3 vertices")

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds ``(min_xyz, max_xyz)`` in the object frame."""
        if self.kind == "sphere":
            c = np.asarray(self.center, float)
            return c - self.radius, c + self.radius
        if self.kind == "frustum":
            r = max(self.radius_bottom, self.radius_top)
            cx, cy, _ = self.center
            return np.array([cx - r, cy - r, self.z0]), np.array([cx + r, cy + r, self.z1])
        poly = np.asarray(self.polygon, float)
        return (np.array([*poly.min(axis=0), self.z0]), np.array([*poly.max(axis=0), self.z1]))


@dataclass(frozen=True)
class ObjectType:
    """A kind of object the world can hold."""

    name: str
    category: str  # buoy, sign, vessel, person, debris, structure
    primitives: tuple[Primitive, ...]
    lidar_reflectivity: float
    rcs_m2: float  # X-band marine radar cross-section
    rcs_mmwave_m2: float  # 77 GHz cross-section
    has_ais: bool = False
    label: str = ""  # detector class; defaults to name
    default_speed_mps: float = 0.0
    safety_radius_m: float = 3.0
    notes: str = ""
    _bounds: tuple = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.name)
        lows, highs = zip(*(p.bounds() for p in self.primitives), strict=True)
        object.__setattr__(self, "_bounds", (np.min(lows, axis=0), np.max(highs, axis=0)))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned 3D bounds in the object frame (the object's 3D box)."""
        return self._bounds

    @property
    def size(self) -> np.ndarray:
        """``(length, width, height)`` in metres: the extent of the 3D box."""
        low, high = self._bounds
        return high - low

    @property
    def bounding_radius(self) -> float:
        """Radius of a vertical cylinder about the origin that holds the whole object."""
        low, high = self._bounds
        corners = np.array([[low[0], low[1]], [low[0], high[1]], [high[0], low[1]], [high[0], high[1]]])
        return float(np.max(np.hypot(corners[:, 0], corners[:, 1])))


def _box(lx: float, ly: float, z0: float, z1: float, colour: Colour, cx: float = 0.0, cy: float = 0.0,
         **kwargs) -> Primitive:
    hx, hy = lx / 2, ly / 2
    poly = ((cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy))
    return Primitive("prism", colour, z0=z0, z1=z1, polygon=poly, **kwargs)


def _hull(length: float, beam: float, z0: float, z1: float, colour: Colour, bow_fraction: float = 0.3
          ) -> Primitive:
    """A convex boat hull: a rectangle with a pointed bow (pentagon), counter-clockwise."""
    hx, hy = length / 2, beam / 2
    shoulder = hx - bow_fraction * length
    poly = ((-hx, -hy), (shoulder, -hy), (hx, 0.0), (shoulder, hy), (-hx, hy))
    return Primitive("prism", colour, z0=z0, z1=z1, polygon=poly)


def _buoy(name: str, colour: Colour) -> ObjectType:
    # A RobotX/Polyform-style spherical marker buoy (about 0.5 m) floating half submerged...
    # the WAM-V paper's "surface buoys": here a 0.6 m sphere whose centre sits 0.2 m above the
    # waterline, topped by nothing (the coloured sphere is what the detector sees).
    return ObjectType(
        name=name,
        category="buoy",
        primitives=(Primitive("sphere", colour, center=(0.0, 0.0, 0.2), radius=0.3),),
        lidar_reflectivity=0.35,
        rcs_m2=0.5,
        rcs_mmwave_m2=0.3,
        label=name,
        safety_radius_m=5.0,
    )


def _sign(shape: str, colour: Colour) -> ObjectType:
    # RobotX-style placard: a white 1.2 m square panel on a small float, symbol on both faces.
    panel = _box(0.06, 1.2, 0.9, 2.1, WHITE, symbol=shape, symbol_colour=colour)
    float_ = _box(1.0, 1.4, 0.0, 0.35, DARK_GREY)
    post = Primitive("frustum", GREY, z0=0.35, z1=0.9, radius_bottom=0.06, radius_top=0.06)
    colour_name = {RED: "red", GREEN: "green", BLUE: "blue"}[colour]
    return ObjectType(
        name=f"sign_{shape}_{colour_name}",
        category="sign",
        primitives=(float_, post, panel),
        lidar_reflectivity=0.6,
        rcs_m2=2.0,
        rcs_mmwave_m2=1.0,
        safety_radius_m=3.0,
    )


def _post(colour_name: str, colour: Colour, reflectivity: float) -> ObjectType:
    # RobotX gate posts: tall coloured cylinders (Taylor Made Sur-Mark, 1.8 m); the detector
    # sees them as buoys of their colour
    return ObjectType(
        f"post_{colour_name}", "buoy",
        (Primitive("frustum", colour, z0=-0.2, z1=1.8, radius_bottom=0.2, radius_top=0.2),),
        lidar_reflectivity=reflectivity, rcs_m2=1.0, rcs_mmwave_m2=0.8, label=f"buoy_{colour_name}",
        safety_radius_m=3.0,
    )


def _build_catalogue() -> dict[str, ObjectType]:
    types: list[ObjectType] = []
    for cname, colour in (("red", RED), ("green", GREEN), ("blue", BLUE), ("black", BLACK),
                          ("white", WHITE), ("yellow", YELLOW)):
        types.append(_buoy(f"buoy_{cname}", colour))
    for shape in ("triangle", "circle", "cross"):
        for colour in (RED, GREEN, BLUE):
            types.append(_sign(shape, colour))
    types += [
        ObjectType(
            "float", "buoy",
            (Primitive("frustum", ORANGE, z0=-0.1, z1=0.25, radius_bottom=0.35, radius_top=0.35),),
            lidar_reflectivity=0.4, rcs_m2=0.4, rcs_mmwave_m2=0.3, safety_radius_m=3.0,
            notes="generic surface float (the 16th target type)",
        ),
        _post("red", RED, 0.5),
        _post("green", GREEN, 0.5),
        _post("white", WHITE, 0.7),
        ObjectType(
            "sphere_black", "buoy",
            (Primitive("sphere", BLACK, center=(0.0, 0.0, 0.35), radius=0.5),),
            lidar_reflectivity=0.1, rcs_m2=0.8, rcs_mmwave_m2=0.6, label="buoy_black",
            safety_radius_m=3.0, notes="the obstacle-field spheres of the WAM-V paper (3 m radius)",
        ),
        ObjectType(
            "boat", "vessel",
            (_hull(6.0, 2.3, -0.3, 0.9, HULL_WHITE), _box(1.8, 1.6, 0.9, 1.9, WHITE, cx=-0.6)),
            lidar_reflectivity=0.6, rcs_m2=10.0, rcs_mmwave_m2=10.0, has_ais=False,
            label="boat", default_speed_mps=4.0, safety_radius_m=10.0,
        ),
        ObjectType(
            "sailboat", "vessel",
            (_hull(9.0, 3.0, -0.5, 1.1, HULL_WHITE),
             Primitive("frustum", GREY, z0=1.1, z1=12.0, radius_bottom=0.09, radius_top=0.06),
             _box(2.5, 2.0, 1.1, 1.8, WHITE, cx=-1.0)),
            lidar_reflectivity=0.6, rcs_m2=15.0, rcs_mmwave_m2=10.0, has_ais=True,
            label="sailboat", default_speed_mps=2.5, safety_radius_m=12.0,
        ),
        ObjectType(
            "kayak", "vessel",
            (_hull(4.0, 0.65, -0.1, 0.25, YELLOW, bow_fraction=0.4),
             Primitive("frustum", SKIN, z0=0.25, z1=0.95, radius_bottom=0.2, radius_top=0.15)),
            lidar_reflectivity=0.5, rcs_m2=0.5, rcs_mmwave_m2=0.5,
            label="kayak", default_speed_mps=1.2, safety_radius_m=6.0,
        ),
        ObjectType(
            "ship", "vessel",
            (_hull(60.0, 11.0, -3.0, 5.0, DARK_GREY, bow_fraction=0.2),
             _box(10.0, 10.0, 5.0, 13.0, WHITE, cx=-20.0)),
            lidar_reflectivity=0.4, rcs_m2=2000.0, rcs_mmwave_m2=1000.0, has_ais=True,
            label="ship", default_speed_mps=6.0, safety_radius_m=50.0,
        ),
        ObjectType(
            "swimmer", "person",
            (Primitive("sphere", SKIN, center=(0.0, 0.0, 0.08), radius=0.12),
             Primitive("frustum", ORANGE, z0=-0.3, z1=0.0, radius_bottom=0.22, radius_top=0.22)),
            lidar_reflectivity=0.2, rcs_m2=0.05, rcs_mmwave_m2=0.1,
            label="person", default_speed_mps=0.5, safety_radius_m=8.0,
        ),
        ObjectType(
            "bottle", "debris",
            (Primitive("frustum", CLEAR_PLASTIC, z0=-0.03, z1=0.05, radius_bottom=0.035, radius_top=0.035),),
            lidar_reflectivity=0.15, rcs_m2=0.001, rcs_mmwave_m2=0.01,
            label="bottle", safety_radius_m=0.5,
            notes="floating 0.5 l PET bottle lying on its side, approximated by a short float",
        ),
        ObjectType(
            "can", "debris",
            (Primitive("frustum", SILVER, z0=-0.02, z1=0.045, radius_bottom=0.033, radius_top=0.033),),
            lidar_reflectivity=0.5, rcs_m2=0.005, rcs_mmwave_m2=0.05,
            label="can", safety_radius_m=0.5,
            notes="floating 0.33 l aluminium drink can on its side (metal: 5x a bottle's 77 GHz RCS)",
        ),
        ObjectType(
            "foam_box", "debris",
            (_box(0.35, 0.25, -0.03, 0.12, WHITE),),
            lidar_reflectivity=0.6, rcs_m2=0.002, rcs_mmwave_m2=0.005,
            label="box", safety_radius_m=0.8,
            notes="floating polystyrene food box (low dielectric constant: half a bottle's 77 GHz RCS)",
        ),
        ObjectType(
            "pillar", "structure",
            (Primitive("frustum", WOOD, z0=-1.0, z1=2.5, radius_bottom=0.25, radius_top=0.25),),
            lidar_reflectivity=0.3, rcs_m2=5.0, rcs_mmwave_m2=3.0,
            label="pillar", safety_radius_m=2.0,
        ),
    ]
    return {t.name: t for t in types}


CATALOGUE: dict[str, ObjectType] = _build_catalogue()

#: the WAM-V paper's 16 surface-target types (section III.E), in its order
TARGET_TYPES: tuple[str, ...] = (
    "buoy_red", "buoy_green", "buoy_blue", "buoy_black", "buoy_white", "buoy_yellow",
    "sign_triangle_red", "sign_triangle_green", "sign_triangle_blue",
    "sign_circle_red", "sign_circle_green", "sign_circle_blue",
    "sign_cross_red", "sign_cross_green", "sign_cross_blue",
    "float",
)


def type_names() -> list[str]:
    return sorted(CATALOGUE)


def object_type(name: str) -> ObjectType:
    try:
        return CATALOGUE[name]
    except KeyError:
        raise ValueError(f"unknown object type {name!r}; known: {', '.join(type_names())}") from None


def primitive_mesh(primitive: Primitive, segments: int = 16) -> tuple[np.ndarray, list[np.ndarray]]:
    """Tessellate a primitive into convex planar faces (for rendering).

    Returns ``(vertices (V, 3), faces)`` where each face is an index array of a convex polygon
    listed counter-clockwise when seen from outside (so the outward normal follows the right
    hand rule). The non-convex top/bottom cap of a concave prism is returned whole (its renderer
    fills it with ``cv2.fillPoly``, which handles concave polygons).
    """
    if primitive.kind == "sphere":
        rings, cx, cy, cz = max(segments // 2, 4), *primitive.center
        sphere_verts = [(cx, cy, cz + primitive.radius)]
        for i in range(1, rings):
            theta = math.pi * i / rings
            for j in range(segments):
                phi = 2 * math.pi * j / segments
                sphere_verts.append((cx + primitive.radius * math.sin(theta) * math.cos(phi),
                                     cy + primitive.radius * math.sin(theta) * math.sin(phi),
                                     cz + primitive.radius * math.cos(theta)))
        sphere_verts.append((cx, cy, cz - primitive.radius))
        faces: list[np.ndarray] = []
        bottom_index = len(sphere_verts) - 1

        def ring(i, j):
            return 1 + (i - 1) * segments + (j % segments)

        for j in range(segments):
            faces.append(np.array([0, ring(1, j), ring(1, j + 1)]))
            for i in range(1, rings - 1):
                faces.append(np.array([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)]))
            faces.append(np.array([ring(rings - 1, j), bottom_index, ring(rings - 1, j + 1)]))
        return np.asarray(sphere_verts, float), faces

    if primitive.kind == "frustum":
        cx, cy, _ = primitive.center
        angles = 2 * math.pi * np.arange(segments) / segments
        cos, sin = np.cos(angles), np.sin(angles)
        bottom = np.column_stack([cx + primitive.radius_bottom * cos, cy + primitive.radius_bottom * sin,
                                  np.full(segments, primitive.z0)])
        top = np.column_stack([cx + primitive.radius_top * cos, cy + primitive.radius_top * sin,
                               np.full(segments, primitive.z1)])
        verts = np.vstack([bottom, top])
        faces = [np.array([j, (j + 1) % segments, segments + (j + 1) % segments, segments + j])
                 for j in range(segments)]
        faces.append(np.arange(segments, 2 * segments))  # top, counter-clockwise from above
        faces.append(np.arange(segments)[::-1].copy())  # bottom, seen from below
        return verts, faces

    poly = np.asarray(primitive.polygon, float)
    k = len(poly)
    verts = np.vstack([np.column_stack([poly, np.full(k, primitive.z0)]),
                       np.column_stack([poly, np.full(k, primitive.z1)])])
    faces = [np.array([j, (j + 1) % k, k + (j + 1) % k, k + j]) for j in range(k)]
    faces.append(np.arange(k, 2 * k))
    faces.append(np.arange(k)[::-1].copy())
    return verts, faces
