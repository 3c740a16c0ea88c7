"""Geometry: frames and rigid transforms, the pinhole camera, geodesy and horizon geometry.

Pure functions and small immutable classes over NumPy arrays, SI units and radians (latitudes
and longitudes in degrees, names ending in ``_deg``). Frames follow REP 103: ``base_link``
x forward, y left, z up; world ENU; camera optical frame z forward, x right, y down.

* :mod:`.transforms`: :class:`RigidTransform` (``T_a_b`` maps frame-b points into frame a).
* :mod:`.camera`: :class:`PinholeCamera` with the OpenCV distortion model.
* :mod:`.geodesy`: local tangent planes (ENU/NED), geodesic range/bearing, headings.
* :mod:`.horizon`: horizon dip, image horizon, flat-water and horizon-offset ranging.
* :mod:`.angles`: the one angle wrap, :func:`wrap_angle` to ``[-pi, pi)`` (and ``wrap_two_pi``).
* :mod:`.boxes`: image-box IoU, :func:`box_iou` (two boxes or two sets of boxes).
* :mod:`.attitude`: the IMU attitude (mount removed) merged into each GNSS fix.
"""

from seawatch.geometry.angles import wrap_angle, wrap_two_pi
from seawatch.geometry.boxes import box_iou
from seawatch.geometry.camera import PinholeCamera
from seawatch.geometry.geodesy import (
    LocalTangentPlane,
    bearing_ned_to_enu_yaw,
    destination,
    offset_111km,
    offset_111km_error_m,
    range_bearing,
    yaw_enu_to_bearing,
)
from seawatch.geometry.horizon import (
    EARTH_RADIUS_M,
    STANDARD_REFRACTION_COEFFICIENT,
    HorizonLine,
    camera_world_from_optical,
    effective_earth_radius,
    horizon_dip,
    horizon_distance,
    horizon_image_points,
    horizon_line,
    pixel_to_water,
    range_bearing_on_water,
    range_from_horizon_offset,
    range_sigma_from_pixel_sigma,
)
from seawatch.geometry.transforms import (
    OPTICAL_FROM_BODY_ROTATION,
    RigidTransform,
    camera_optical_from_body,
)

__all__ = [
    "EARTH_RADIUS_M",
    "OPTICAL_FROM_BODY_ROTATION",
    "STANDARD_REFRACTION_COEFFICIENT",
    "box_iou",
    "HorizonLine",
    "LocalTangentPlane",
    "PinholeCamera",
    "RigidTransform",
    "bearing_ned_to_enu_yaw",
    "camera_optical_from_body",
    "camera_world_from_optical",
    "destination",
    "effective_earth_radius",
    "horizon_dip",
    "horizon_distance",
    "horizon_image_points",
    "horizon_line",
    "offset_111km",
    "offset_111km_error_m",
    "pixel_to_water",
    "range_bearing",
    "range_bearing_on_water",
    "range_from_horizon_offset",
    "range_sigma_from_pixel_sigma",
    "wrap_angle",
    "wrap_two_pi",
    "yaw_enu_to_bearing",
]
