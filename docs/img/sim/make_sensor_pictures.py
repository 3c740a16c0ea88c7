"""Pictures of one simulated lidar scan and one marine-radar sweep for docs/simulator.md.

Run from the repository root: ``python docs/img/sim/make_sensor_pictures.py``.
Writes ``lidar_harbor.png`` (bird's-eye view of a VLP-16 scan, coloured by ground-truth label)
and ``radar_harbor.png`` (plan-position indicator of one sweep, and its derived point cloud).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from seawatch.sim.lidar import LidarSimulator  # noqa: E402
from seawatch.sim.presets import build_preset  # noqa: E402
from seawatch.sim.radar import MarineRadarSimulator  # noqa: E402
from seawatch.sim.world import World  # noqa: E402

OUT = Path(__file__).resolve().parent


def scatter_by_truth(ax, xyz, ids, size, object_colour=None):
    """Points coloured by their ground-truth label: objects, clutter (id 0), land (id < 0)."""
    for mask, colour, label in ((ids > 0, object_colour, "objects"), (ids == 0, "0.6", "spray / sea clutter"),
                                (ids < 0, "saddlebrown", "land / pier")):
        if not mask.any():
            continue
        if colour is None:
            ax.scatter(xyz[mask, 0], xyz[mask, 1], s=size, c=ids[mask] % 10, cmap="tab10", label=label)
        else:
            ax.scatter(xyz[mask, 0], xyz[mask, 1], s=size, c=colour, label=label)


def lidar_picture(world: World, t: float) -> None:
    cfg = world.config.sensor("lidar")
    cloud = LidarSimulator(world, cfg).measure(t)[0].message
    xyz, ids = np.asarray(cloud.xyz), np.asarray(cloud.fields["object_id"])
    fig, ax = plt.subplots(figsize=(7, 7))
    scatter_by_truth(ax, xyz, ids, 1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x forward (m)")
    ax.set_ylabel("y left (m)")
    ax.set_title(f"Simulated VLP-16 scan, harbor seed 1, t = {t:.1f} s ({len(xyz)} points)")
    ax.legend(loc="upper right", markerscale=6)
    ax.set_xlim(-40, 110)
    ax.set_ylim(-100, 50)
    fig.tight_layout()
    fig.savefig(OUT / "lidar_harbor.png", dpi=110)
    plt.close(fig)


def radar_picture(world: World, t: float) -> None:
    cfg = world.config.sensor("radar")
    sweep, cloud = (s.message for s in MarineRadarSimulator(world, cfg).measure(t))
    inten = np.asarray(sweep.intensities, float)
    az = np.asarray(sweep.azimuths)
    ranges = sweep.ranges_m
    fig = plt.figure(figsize=(13, 6.5))
    ax = fig.add_subplot(1, 2, 1, projection="polar")
    ax.set_theta_zero_location("N")  # bow up; azimuths are counter-clockwise from x forward
    order = np.argsort(az)
    ax.pcolormesh(az[order], ranges, inten[order].T, cmap="inferno", shading="auto", vmin=0, vmax=255)
    ax.set_ylim(0, ranges[-1])
    ax.set_title(f"Radar sweep: {inten.shape[0]} spokes x {inten.shape[1]} cells (bow up)")
    ax2 = fig.add_subplot(1, 2, 2)
    xyz, ids = np.asarray(cloud.xyz), np.asarray(cloud.fields["object_id"])
    scatter_by_truth(ax2, xyz, ids, 2, object_colour="tab:red")
    ax2.set_aspect("equal")
    ax2.set_xlabel("x forward (m)")
    ax2.set_ylabel("y left (m)")
    ax2.set_title(f"Derived point cloud ({len(xyz)} cells above threshold)")
    ax2.legend(loc="upper right", markerscale=4)
    fig.tight_layout()
    fig.savefig(OUT / "radar_harbor.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    world = World(build_preset("harbor", 1))
    lidar_picture(world, 5.0)
    radar_picture(world, 5.0)
