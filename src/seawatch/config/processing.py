"""Processing parameters of the sensor chains (pydantic, ``extra="forbid"``).

Two levels:

* the stage parameters the point-cloud chain takes (:class:`LidarProcessingConfig`,
  :class:`RadarProcessingConfig`), the camera quality gate (:class:`QualityConfig`); their
  defaults reproduce the papers: the WAM-V lidar crop (60 m, +-45 degrees,
  usv-vision-lidar-fusion-wamv III.E.f) and the asv_perception land-mass hull-area limits
  (1000 m2 lidar, 3000 m2 radar, asv-perception-camera-lidar-radar III.A);
* the ``processing:`` section of a platform config (:class:`ProcessingConfig`), one entry per
  sensor kind, whose defaults are the values ``seawatch run`` uses. Fields left unset there
  (``None``) are taken from the sensor's own config (its range, field of view, angular
  resolution): :meth:`ProcessingConfig.lidar_for`, :meth:`~ProcessingConfig.marine_radar_for`
  and :meth:`~ProcessingConfig.mmwave_for` are the one mapping from a sensor's config to its
  processing settings.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, field_validator

from seawatch.config.base import StrictModel

__all__ = [
    "HullBox",
    "LandPolygon",
    "ChartMaskConfig",
    "LidarProcessingConfig",
    "RadarProcessingConfig",
    "QualityConfig",
    "LidarChainConfig",
    "MarineRadarChainConfig",
    "MmWaveChainConfig",
    "CameraChainConfig",
    "ProcessingConfig",
]

_Positive = Annotated[float, Field(gt=0)]
_NonNegative = Annotated[float, Field(ge=0)]
_Fraction = Annotated[float, Field(ge=0, lt=1)]
_Model = StrictModel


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
    # max_range_m, azimuth_limit_deg and bearing_sigma_rad: a number in the stage configs
    # (which narrow them), optional (``None``: the sensor's own value) in some chain configs;
    # declared here so that every model keeps its field order.
    min_range_m: _NonNegative = 0.5
    max_range_m: _Positive | None = 60.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] | None = 45.0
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
    bearing_sigma_rad: _Positive | None = 0.003


class _LidarFields(_Common):
    """The fields of :class:`LidarProcessingConfig` and :class:`LidarChainConfig`."""

    voxel_size_m: _NonNegative = 0.1
    water_level_m: float = Field(-1.9, description="sea surface height in the sensor frame (m)")
    water_margin_m: _NonNegative = Field(0.25, description="points below level + margin are sea")
    spray_radius_m: _NonNegative = Field(5.0, description="spray only this close to the sensor")
    spray_max_intensity: _NonNegative = Field(30.0, description="spray returns are weak (0-255)")
    spray_max_height_m: float = Field(1.0, description="above water level")
    hull_box: HullBox | None = HullBox()


class LidarProcessingConfig(_LidarFields):
    """Lidar chain: crop, outliers, water/spray/hull removal, clustering, land filter."""

    max_range_m: _Positive = 60.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 45.0
    bearing_sigma_rad: _Positive = 0.003


class _RadarFields(_Common):
    """The fields of :class:`RadarProcessingConfig` and :class:`MmWaveChainConfig`."""

    min_range_m: _NonNegative = 15.0
    intensity_threshold: _NonNegative = 40.0
    azimuth_offset_deg: float = 0.0
    outlier_method: str = Field("none", pattern="^(none|radius|statistical)$")
    cluster_distance_m: _Positive = 4.0
    cluster_min_points: int = Field(3, ge=1)
    cluster_max_points: int = Field(200_000, ge=1)
    land_max_area_m2: _Positive = 3000.0
    accumulate_sweeps: int = Field(1, ge=1)
    range_sigma_m: _Positive = 1.0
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


class RadarProcessingConfig(_RadarFields):
    """Marine radar chain: spokes to cloud, accumulation, clustering, land filter."""

    max_range_m: _Positive = 2000.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 180.0
    bearing_sigma_rad: _Positive = 0.02


class QualityConfig(_Model):
    """Quality gate settings (WAM-V III.C)."""

    threshold_e: float = Field(40.0, gt=0, description="denoise when the no-reference E exceeds this "
                               "(grey levels; calibrated to salt-and-pepper 0.1 minus a margin, see "
                               "seawatch.camera.quality)")
    denoiser: Literal["median", "nlmeans", "bm3d", "none"] = Field(
        "median", description="median / nlmeans: real time; bm3d: the paper's, seconds per frame")
    median_ksize: int = Field(3, ge=3, description="median filter aperture, px (odd)")
    nlmeans_h: float = Field(10.0, gt=0, description="cv2.fastNlMeansDenoisingColored filter strength")
    bm3d_sigma: float = Field(25.0, gt=0, description="BM3D noise standard deviation, grey levels")


class LidarChainConfig(_LidarFields):
    """``processing.lidar``: the lidar chain of every lidar of the platform."""

    max_range_m: _Positive | None = Field(None, description="crop (m); unset: the sensor's max_range_m")
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] | None = Field(
        None, description="pass-through half-angle about x (deg); unset: the sensor's azimuth_limit_deg")
    bearing_sigma_rad: _Positive = 0.003
    chart_margin_m: _NonNegative = Field(
        2.0, description="charted land (a simulated scenario's) grown by this much before masking")


class MarineRadarChainConfig(RadarProcessingConfig):
    """``processing.marine_radar``: spokes -> CFAR -> cloud -> clusters -> land filter."""

    chart_margin_m: _NonNegative = Field(10.0, description="charted land grown by this much (m)")


class MmWaveChainConfig(_RadarFields):
    """``processing.mmwave_radar``: the point list of a 77 GHz radar through the radar cloud chain.

    Range crop (the water clutter of the lower beam edge lies within a few metres), planar
    clustering, land filter; no CFAR (the radar's own firmware ran it).
    """

    min_range_m: _NonNegative = 3.0
    max_range_m: _Positive | None = Field(None, description="crop (m); unset: the sensor's max_range_m")
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] | None = Field(
        None, description="half-angle (deg); unset: half the sensor's azimuth_fov_deg")
    cluster_distance_m: _Positive = 1.5
    cluster_min_points: int = Field(2, ge=1)
    land_max_area_m2: _Positive = 200.0
    range_sigma_m: _Positive = 0.3
    bearing_sigma_rad: _Positive | None = Field(
        None, description="bearing noise (rad); unset: half the sensor's azimuth_resolution_deg")
    cfar_method: str = Field("none", pattern="^(none|ca|go|so)$")
    chart_beam_margin: bool = False
    chart_margin_m: _NonNegative = Field(2.0, description="charted land grown by this much (m)")


class CameraChainConfig(_Model):
    """``processing.camera``: which frames the camera chain processes and how (see
    :mod:`seawatch.pipeline.chains.camera`)."""

    rate_hz: _NonNegative = Field(
        2.0, description="frames processed per second of stream time (0: every frame)")
    latency_s: _NonNegative = Field(
        0.5, description="stream time between a frame and the fusion tick its detections enter "
        "the tracker (the result does not depend on the machine's speed)")
    detect_scale: Annotated[float, Field(ge=0.1, le=1.0)] = Field(
        0.5, description="the detector runs on the image downscaled by this factor")
    horizon_method: Literal["gradient", "ettinger", "hough"] = "gradient"
    min_horizon_confidence: _Fraction = Field(
        0.2, description="a horizon estimate below this confidence degrades the frame")
    reflection_removal: bool = Field(False, description="WAM-V III.B reflection removal (0.27 s per 1280x720 frame)")
    eq32_margin_px: _NonNegative = Field(2.0, description="WAM-V eq. 32 margin above the horizon, px")
    quality: QualityConfig = QualityConfig()


class ProcessingConfig(_Model):
    """The ``processing:`` section of a platform config: per sensor kind, the chain settings.

    ``chains`` holds the parameters of chains added by name in ``pipeline.chains`` (each
    chain's own model validates them when the pipeline is built).
    """

    lidar: LidarChainConfig = LidarChainConfig()
    marine_radar: MarineRadarChainConfig = MarineRadarChainConfig()
    mmwave_radar: MmWaveChainConfig = MmWaveChainConfig()
    camera: CameraChainConfig = CameraChainConfig()
    chains: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="chain name -> parameters of a chain added in pipeline.chains")

    @field_validator("chains")
    @classmethod
    def _chain_names(cls, value: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        for name in value:
            if not name:
                raise ValueError("chain names must be non-empty")
        return value

    def lidar_for(self, sensor) -> LidarProcessingConfig:
        """The lidar chain's stage parameters for a :class:`~seawatch.config.LidarConfig`."""
        data = _stage_fields(self.lidar, LidarProcessingConfig)
        if data["max_range_m"] is None:
            data["max_range_m"] = sensor.max_range_m
        if data["azimuth_limit_deg"] is None:
            data["azimuth_limit_deg"] = sensor.azimuth_limit_deg
        return LidarProcessingConfig(**data)

    def marine_radar_for(self, sensor) -> RadarProcessingConfig:
        """The marine radar chain's parameters for a :class:`~seawatch.config.MarineRadarConfig`."""
        return RadarProcessingConfig(**_stage_fields(self.marine_radar, RadarProcessingConfig))

    def mmwave_for(self, sensor) -> RadarProcessingConfig:
        """The radar cloud chain's parameters for a :class:`~seawatch.config.MmWaveRadarConfig`."""
        data = _stage_fields(self.mmwave_radar, RadarProcessingConfig)
        if data["max_range_m"] is None:
            data["max_range_m"] = sensor.max_range_m
        if data["azimuth_limit_deg"] is None:
            data["azimuth_limit_deg"] = min(180.0, sensor.azimuth_fov_deg / 2)
        if data["bearing_sigma_rad"] is None:
            data["bearing_sigma_rad"] = math.radians(sensor.azimuth_resolution_deg) / 2
        return RadarProcessingConfig(**data)

    def chart_margin_m(self, kind: str) -> float:
        """How far charted land is grown before masking the chain of sensor type ``kind``."""
        section: dict[str, LidarChainConfig | MarineRadarChainConfig | MmWaveChainConfig] = {
            "lidar": self.lidar, "marine_radar": self.marine_radar, "mmwave_radar": self.mmwave_radar,
        }
        return float(section[kind].chart_margin_m)


def _stage_fields(section: _Model, stage_model: type[_Model]) -> dict[str, Any]:
    """The fields of a config section that the stage model takes (``chart_margin_m`` is not one)."""
    data = section.model_dump()
    return {k: data[k] for k in stage_model.model_fields}
