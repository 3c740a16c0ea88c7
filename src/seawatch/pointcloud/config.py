"""Per-sensor processing parameters of the point-cloud stages (pydantic, ``extra="forbid"``).

Defaults reproduce the papers: the WAM-V lidar crop (60 m, +-45 degrees,
usv-vision-lidar-fusion-wamv III.E.f) and the asv_perception land-mass hull-area limits
(1000 m2 lidar, 3000 m2 radar, asv-perception-camera-lidar-radar III.A).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "HullBox",
    "LandPolygon",
    "ChartMaskConfig",
    "LidarProcessingConfig",
    "RadarProcessingConfig",
]

_Positive = Annotated[float, Field(gt=0)]
_NonNegative = Annotated[float, Field(ge=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class HullBox(_Model):
    """The own vessel's box in the sensor frame (m): points inside are own-hull returns."""

    x_min_m: float = -3.5
    x_max_m: float = 1.5
    y_min_m: float = -1.4
    y_max_m: float = 1.4
    z_min_m: float = -3.0
    z_max_m: float = 1.0


class LandPolygon(_Model):
    """A known land polygon; vertices ``[x, y]`` in the world ENU frame (m) or
    ``[lon_deg, lat_deg]`` when ``geodetic`` (GeoJSON order)."""

    name: str = "land"
    vertices: list[tuple[float, float]] = Field(min_length=3)
    geodetic: bool = False


class ChartMaskConfig(_Model):
    """Masking by charted land (beyond asv_perception, which named it as future work)."""

    enabled: bool = False
    polygons: list[LandPolygon] = Field(default_factory=list)
    geojson_path: str | None = Field(None, description="GeoJSON file with (Multi)Polygon land")
    margin_m: _NonNegative = Field(5.0, description="polygons are grown by this much (GNSS error)")


class _Common(_Model):
    min_range_m: _NonNegative = 0.5
    max_range_m: _Positive = 60.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 45.0
    voxel_size_m: _NonNegative = Field(0.0, description="0 disables voxel downsampling")
    outlier_method: str = Field("radius", pattern="^(none|radius|statistical)$")
    outlier_radius_m: _Positive = 0.8
    outlier_min_neighbors: int = Field(1, ge=0)
    outlier_k: int = Field(8, ge=1, description="neighbours of the statistical filter")
    outlier_std_ratio: _Positive = 2.0
    cluster_distance_m: _Positive = 0.8
    cluster_min_points: int = Field(3, ge=1)
    cluster_max_points: int = Field(50_000, ge=1)
    land_max_area_m2: _Positive = 1000.0
    chart: ChartMaskConfig = ChartMaskConfig()
    range_sigma_m: _Positive = 0.03
    bearing_sigma_rad: _Positive = 0.003


class LidarProcessingConfig(_Common):
    """Lidar chain: crop, outliers, water/spray/hull removal, clustering, land filter."""

    voxel_size_m: _NonNegative = 0.1
    water_level_m: float = Field(-1.9, description="sea surface height in the sensor frame (m)")
    water_margin_m: _NonNegative = Field(0.25, description="points below level + margin are sea")
    spray_radius_m: _NonNegative = Field(5.0, description="spray only this close to the sensor")
    spray_max_intensity: _NonNegative = Field(30.0, description="spray returns are weak (0-255)")
    spray_max_height_m: float = Field(1.0, description="above water level")
    hull_box: HullBox | None = HullBox()


class RadarProcessingConfig(_Common):
    """Marine radar chain: spokes to cloud, accumulation, clustering, land filter."""

    min_range_m: _NonNegative = 15.0
    max_range_m: _Positive = 2000.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 180.0
    intensity_threshold: _NonNegative = 40.0
    azimuth_offset_deg: float = 0.0
    outlier_method: str = Field("none", pattern="^(none|radius|statistical)$")
    cluster_distance_m: _Positive = 4.0
    cluster_min_points: int = Field(3, ge=1)
    cluster_max_points: int = Field(200_000, ge=1)
    land_max_area_m2: _Positive = 3000.0
    accumulate_sweeps: int = Field(1, ge=1)
    range_sigma_m: _Positive = 1.0
    bearing_sigma_rad: _Positive = 0.02
    # CFAR along range on the spokes (applied together with intensity_threshold)
    cfar_method: str = Field("ca", pattern="^(none|ca|go|so)$",
                             description="cell-averaging, greatest-of, smallest-of, or none")
    cfar_guard_cells: int = Field(3, ge=0, description="guard cells on each side of the cell")
    cfar_training_cells: int = Field(16, ge=1, description="training cells on each side")
    cfar_pfa: Annotated[float, Field(gt=0, lt=1)] = 1e-5
    cfar_scale: _Positive | None = Field(
        None, description="power threshold factor; default from cfar_pfa (CA-CFAR formula)")
    intensity_db_per_count: _Positive = Field(
        64.0 / 255.0, description="dB per intensity count (dynamic range / 255)")
    # range-dependent chart margin: r * beamwidth / 2 + range resolution (beam smearing)
    chart_beam_margin: bool = True
    beamwidth_deg: _Positive = 5.2
    range_resolution_m: _Positive = 2.93
