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
    "MmWaveProcessingConfig",
    "MmWaveChainConfig",
    "CameraChainConfig",
    "AisProcessingConfig",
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
    water_level_m: float | None = Field(
        -1.9, description="sea surface height in the sensor frame of a level boat (m): minus the "
        "lidar's height above the waterline (-1.9: the WAM-V paper's mount)")
    water_margin_m: _NonNegative = Field(0.25, description="points below level + margin are sea")
    water_plane_from_attitude: bool = Field(
        True, description="when the chain knows the sensor's pose, the sea is the plane of world "
        "up through water_level_m (the boat's roll and pitch tilt it in the sensor frame)")
    spray_radius_m: _NonNegative = Field(5.0, description="spray only this close to the sensor")
    spray_max_intensity: _NonNegative = Field(30.0, description="spray returns are weak (0-255)")
    spray_max_height_m: float = Field(1.0, description="above water level")
    hull_box: HullBox | None = HullBox()
    cluster_planar: bool = Field(
        False, description="cluster (and count outlier neighbours) on x, y only: the parts of one "
        "floating object that rings far apart hit (hull, cabin, mast) join")
    mast_max_width_m: _NonNegative = Field(
        0.0, description="a cluster at most this wide (xy, m) and mast_min_height_m tall, behind "
        "another cluster within mast_reach_m, joins it (a sailboat's mast; 0 disables)")
    mast_min_height_m: _NonNegative = Field(2.0, description="height span of a mast cluster (m)")
    mast_reach_m: _Positive = Field(6.0, description="how far behind its hull a mast may stand (m)")


class LidarProcessingConfig(_LidarFields):
    """Lidar chain: crop, outliers, water/spray/hull removal, clustering, land filter."""

    water_level_m: float = Field(
        -1.9, description="sea surface height in the sensor frame of a level boat (m): minus the "
        "lidar's height above the waterline (-1.9: the WAM-V paper's mount)")
    max_range_m: _Positive = 60.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 45.0
    bearing_sigma_rad: _Positive = 0.003


class _RadarFields(_Common):
    """The fields of :class:`RadarProcessingConfig` and :class:`MmWaveChainConfig`."""

    min_range_m: _NonNegative = 15.0
    intensity_threshold: _NonNegative | None = 40.0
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
    beamwidth_deg: _Positive | None = 5.2
    range_resolution_m: _Positive | None = 2.93


class _MarineRadarFields(_RadarFields):
    """The sweep detector of :mod:`seawatch.pointcloud.radar_detect` (marine radar only)."""

    cfar_method: str = Field("so", pattern="^(none|ca|go|so)$",
                             description="blobs: ca (mean of the four arms) or so (smaller of the range "
                             "and azimuth estimates; keeps targets beside land); cluster: along range")
    detector: Literal["blobs", "cluster"] = Field(
        "blobs", description="blobs: background, CFAR over range and azimuth and blobs on the polar "
        "image; cluster: threshold, CFAR along range, Euclidean clusters of the cells")
    background_percentile: Annotated[float, Field(ge=0, le=100)] = Field(
        50.0, description="per range cell, this percentile over the spokes is the clutter + noise level")
    min_excess_db: _NonNegative = Field(
        6.0, description="a cell must exceed its range's background by this much (dB)")
    cfar_threshold_db: _NonNegative = Field(
        14.0, description="blobs detector: the CFAR threshold factor: a cell must exceed the mean "
        "intensity of its training cells by this (dB; log-CFAR)")
    cfar_azimuth_guard_beams: _NonNegative = Field(
        1.5, description="azimuth guard on each side, in beamwidths (covers the target's own smear)")
    cfar_azimuth_training_beams: _Positive = Field(1.0, description="azimuth training on each side, beamwidths")
    blob_peak_drop_db: _Positive | None = Field(
        10.0, description="a blob keeps the cells within this of its peak (dB; the beam's skirts "
        "join neighbours), then splits into its cores; unset: keep every cell")
    blob_peak_beams: _NonNegative = Field(
        0.5, description="a blob's strongest cell must be the image's maximum within this many "
        "beamwidths along the ring and blob_peak_cells along the spoke (land spill is not; 0: off)")
    blob_peak_cells: int = Field(2, ge=0, description="range cells of the own-peak test")
    blob_min_beam_fraction: _NonNegative = Field(
        0.6, description="blobs narrower than this many beamwidths are clutter spikes or noise")
    blob_min_cells: int = Field(4, ge=1, description="blobs with fewer cells are dropped")
    blob_max_length_m: _Positive = Field(
        120.0, description="longest target along the beam (m; a 60 m ship end-on plus its smear); longer: land")
    blob_max_width_m: _Positive = Field(
        100.0, description="widest target across the beam beyond one beamwidth of smear (m; a 60 m ship "
        "broadside); wider: land")
    chart_beam_arc: _NonNegative = Field(
        1.0, description="blobs detector with chart_beam_margin: a cell is land when charted land lies "
        "on its range ring within this many beamwidths (the beam smears land across bearing only)")
    land_memory: bool = Field(True, description="mask land learnt from persistent returns (needs the pose)")
    land_memory_cell_m: _Positive = Field(5.0, description="world grid cell of the land memory (m)")
    land_memory_decay: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.8, description="per revolution weight of the past in a cell's persistence")
    land_memory_min_persistence: Annotated[float, Field(gt=0, le=1)] = 0.6
    land_memory_min_revolutions: int = Field(4, ge=1, description="revolutions before anything is land")
    land_memory_min_area_m2: _Positive = Field(
        1500.0, description="persistent regions smaller than this are moored boats, buoys: not land")
    land_memory_drift_revolutions: int = Field(
        3, ge=0, description="a persistent region is land only where the return on it (connected hit cells) "
        "moved its centroid at most land_memory_max_drift_m over this many revolutions (a slow ship's "
        "moves; 0: no test)")
    land_memory_max_drift_m: _NonNegative = Field(
        5.0, description="largest centroid drift of land over land_memory_drift_revolutions (m)")


class RadarProcessingConfig(_MarineRadarFields):
    """Marine radar chain: spokes to cloud, accumulation, clustering, land filter."""

    max_range_m: _Positive = 2000.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 180.0
    bearing_sigma_rad: _Positive = 0.02
    intensity_threshold: _NonNegative = 40.0
    beamwidth_deg: _Positive = 5.2
    range_resolution_m: _Positive = 2.93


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
    """``processing.lidar``: the lidar chain of every lidar of the platform.

    Its defaults differ from the paper's stage defaults where the simulated harbor showed the
    paper's values fail (docs/pointcloud.md, "Lidar blind zone"; chosen on harbor seeds 7-12):
    the sea plane follows the sensor's mount height and the boat's attitude, a 2 cm margin
    (hulls reach below the waterline: a buoy at 20 m is often hit by one ring only, a few cm
    above the sea), clustering in x, y at 2 m with masts joined to their hulls, and spray
    removed out to 9 m (the simulator's spray reaches 5 m beyond the simulated boat's stern).
    """

    max_range_m: _Positive | None = Field(None, description="crop (m); unset: the sensor's max_range_m")
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] | None = Field(
        None, description="pass-through half-angle about x (deg); unset: the sensor's azimuth_limit_deg")
    bearing_sigma_rad: _Positive = 0.003
    water_level_m: float | None = Field(
        None, description="sea surface height in the sensor frame of a level boat (m); unset: "
        "minus the sensor's mount height z_m (base_link is at the waterline)")
    water_margin_m: _NonNegative = Field(0.02, description="points below level + margin are sea")
    spray_radius_m: _NonNegative = Field(9.0, description="spray only this close to the sensor")
    cluster_planar: bool = Field(True, description="cluster (and count outlier neighbours) on x, y only")
    cluster_distance_m: _Positive = 2.0
    mast_max_width_m: _NonNegative = Field(
        0.6, description="masts (thin, tall clusters) join the hull in front of them (0 disables)")
    chart_margin_m: _NonNegative = Field(
        2.0, description="charted land (a simulated scenario's) grown by this much before masking")


class MarineRadarChainConfig(_MarineRadarFields):
    """``processing.marine_radar``: spokes -> background, CFAR -> blobs -> chart and land
    memory -> obstacles. Fields left unset take the sensor's value (its range, threshold,
    beamwidth and range cell), so a chain never runs with another radar's geometry."""

    max_range_m: _Positive | None = Field(None, description="range gate (m); unset: the sensor's max_range_m")
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 180.0
    bearing_sigma_rad: _Positive = 0.02
    intensity_threshold: _NonNegative | None = Field(
        None, description="absolute cell threshold (0-255); unset: the sensor's intensity_threshold")
    beamwidth_deg: _Positive | None = Field(
        None, description="horizontal beamwidth (deg); unset: the sensor's horizontal_beamwidth_deg")
    range_resolution_m: _Positive | None = Field(
        None, description="range cell (m); unset: the sensor's max_range_m / range_cells")
    chart_margin_m: _NonNegative = Field(
        2.0, description="charted land grown by this much (m; GNSS and chart error: the beam's smear "
        "is chart_beam_arc)")


class _MmWaveFields(_RadarFields):
    """The fields of :class:`MmWaveProcessingConfig` and :class:`MmWaveChainConfig`: the point
    tests of :mod:`seawatch.pointcloud.mmwave` before clustering (both off by default)."""

    min_rcs_m2: _NonNegative = Field(
        0.0, description="points whose radar cross-section (from power and range, the radar "
        "equation) is below this are water clutter (m2; a bottle is 0.01, the clutter of the lower "
        "beam edge 1e-6..1e-4; 0 disables)")
    rcs_reference_power_db: float = Field(
        20.0, description="the radar's calibration: the power (dB over the noise floor) a 0.01 m2 "
        "reflector gives at 10 m")
    max_radial_ground_speed_mps: _Positive | None = Field(
        None, description="points whose Doppler, own motion removed, says they move radially over "
        "ground faster than this are dropped (m/s; a floating object drifts; unset: off, since a "
        "moving boat is an obstacle too)")
    max_velocity_mps: _Positive | None = Field(
        None, description="the radar's unambiguous Doppler (m/s; unset: the sensor's "
        "max_velocity_mps)")


class MmWaveProcessingConfig(_MmWaveFields):
    """mmWave chain: range and azimuth crop, RCS floor, Doppler test, clustering, land filter
    (:class:`seawatch.pointcloud.mmwave.MmWaveObstacleDetector`)."""

    min_range_m: _NonNegative = 3.0
    max_range_m: _Positive = 30.0
    azimuth_limit_deg: Annotated[float, Field(gt=0, le=180)] = 60.0
    cluster_distance_m: _Positive = 1.5
    cluster_min_points: int = Field(2, ge=1)
    land_max_area_m2: _Positive = 200.0
    range_sigma_m: _Positive = 0.3
    bearing_sigma_rad: _Positive = 0.13
    cfar_method: str = Field("none", pattern="^(none|ca|go|so)$")
    chart_beam_margin: bool = False


class MmWaveChainConfig(_MmWaveFields):
    """``processing.mmwave_radar``: the point list of a 77 GHz radar through
    :mod:`seawatch.pointcloud.mmwave`.

    Range crop (the water clutter of the lower beam edge lies within a few metres), the
    optional RCS floor and Doppler test, planar clustering, land filter; no CFAR (the radar's
    own firmware ran it). The defaults need two points per cluster beyond 3 m; the floatwaste
    preset takes single returns from 1 m with the RCS floor (docs/tracking.md, "Floating waste").
    """

    min_range_m: _NonNegative = Field(3.0, description="blind zone and near clutter (m)")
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
    horizon_method: Literal["gradient", "ettinger", "hough", "segment"] = Field(
        "gradient", description="segment: the water edge of the learned segmenter (docs/segmentation.md)")
    min_horizon_confidence: _Fraction = Field(
        0.2, description="a horizon estimate below this confidence degrades the frame")
    reflection_removal: bool = Field(False, description="WAM-V III.B reflection removal (0.27 s per 1280x720 frame)")
    eq32_margin_px: _NonNegative = Field(2.0, description="WAM-V eq. 32 margin above the horizon, px")
    detector: Literal["classical", "learned"] = Field(
        "classical", description="classical colour/contrast detector, or the learned ONNX model "
        "(seawatch.camera.detect.learned; figures: docs/detection.md)")
    learned_model: str | None = Field(
        None, description="ONNX file of the learned detector (unset: the packaged models/detector.onnx)")
    learned_input_size: tuple[int, int] = Field(
        (640, 512), description="input (width, height) px the learned model must have")
    learned_classes: list[str] = Field(
        ["vessel", "buoy", "person", "other"], description="classes the learned model must predict, in order")
    learned_score_threshold: _Fraction = Field(0.25, description="learned detector: lowest box score kept")
    segment_model: str | None = Field(
        None, description="ONNX file of the segmenter (unset: the packaged models/segmenter.onnx)")
    segment_refine_boxes: bool = Field(
        False, description="tighten detector boxes to the segmenter's obstacle pixels, reject boxes on water or sky")
    segment_min_obstacle_fraction: _Fraction = Field(
        0.1, description="box refinement: a box with a smaller fraction of obstacle pixels is rejected")
    segment_unclassified: bool = Field(
        False, description="obstacle blobs inside the water that no box explains become detections (asv_perception "
        "III.B unclassified obstacles)")
    segment_min_blob_px: _NonNegative = Field(30.0, description="unclassified obstacles: smallest blob area, px")
    quality: QualityConfig = QualityConfig()


class AisProcessingConfig(_Model):
    """``processing.ais``: the AIS target table of a run (:mod:`seawatch.pipeline.ais`)."""

    max_age_s: _Positive = Field(
        360.0, description="a target whose latest position report is older than this is aged out (s; "
        "a moored class A ship reports every 3 min, a class B every 3 min when slow)")


class ProcessingConfig(_Model):
    """The ``processing:`` section of a platform config: per sensor kind, the chain settings.

    ``chains`` holds the parameters of chains added by name in ``pipeline.chains`` (each
    chain's own model validates them when the pipeline is built).
    """

    lidar: LidarChainConfig = LidarChainConfig()
    marine_radar: MarineRadarChainConfig = MarineRadarChainConfig()
    mmwave_radar: MmWaveChainConfig = MmWaveChainConfig()
    camera: CameraChainConfig = CameraChainConfig()
    ais: AisProcessingConfig = AisProcessingConfig()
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
        if data["water_level_m"] is None:
            data["water_level_m"] = -float(sensor.mount.z_m)
        return LidarProcessingConfig(**data)

    def marine_radar_for(self, sensor) -> RadarProcessingConfig:
        """The marine radar chain's parameters for a :class:`~seawatch.config.MarineRadarConfig`
        (unset fields from the sensor: range, threshold, beamwidth, range cell)."""
        data = _stage_fields(self.marine_radar, RadarProcessingConfig)
        own = {"max_range_m": sensor.max_range_m, "intensity_threshold": sensor.intensity_threshold,
               "beamwidth_deg": sensor.horizontal_beamwidth_deg,
               "range_resolution_m": sensor.range_resolution_m}
        for key, value in own.items():
            if data[key] is None:
                data[key] = float(value)
        return RadarProcessingConfig(**data)

    def mmwave_for(self, sensor) -> MmWaveProcessingConfig:
        """The mmWave chain's parameters for a :class:`~seawatch.config.MmWaveRadarConfig`."""
        data = _stage_fields(self.mmwave_radar, MmWaveProcessingConfig)
        if data["max_velocity_mps"] is None:
            data["max_velocity_mps"] = sensor.max_velocity_mps
        if data["max_range_m"] is None:
            data["max_range_m"] = sensor.max_range_m
        if data["azimuth_limit_deg"] is None:
            data["azimuth_limit_deg"] = min(180.0, sensor.azimuth_fov_deg / 2)
        if data["bearing_sigma_rad"] is None:
            data["bearing_sigma_rad"] = math.radians(sensor.azimuth_resolution_deg) / 2
        return MmWaveProcessingConfig(**data)

    def chart_margin_m(self, kind: str) -> float:
        """How far charted land is grown before masking the chain of sensor type ``kind``."""
        section: dict[str, LidarChainConfig | MarineRadarChainConfig | MmWaveChainConfig] = {
            "lidar": self.lidar, "marine_radar": self.marine_radar, "mmwave_radar": self.mmwave_radar,
        }
        return float(section[kind].chart_margin_m)


def _stage_fields(section: _Model, stage_model: type[_Model]) -> dict[str, Any]:
    """The fields of a config section that the stage model takes (``chart_margin_m`` is not one)."""
    data = section.model_dump()
    return {k: data[k] for k in stage_model.model_fields if k in data}
