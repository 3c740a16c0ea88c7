"""Marine radar target detection on the polar image: background, CFAR, blobs, land memory.

The asv_perception radar node (asv-perception-camera-lidar-radar III.A) thresholds the Navico
spokes and clusters the points; on the simulated harbor that gave precision 0.06 (sea clutter
spikes, land, and beam-smeared extended echoes). This module works on the ``S x R`` polar
image of one revolution before anything becomes a point:

1. **Background per range** (:func:`range_background`): sea clutter falls with range and the
   radar's sensitivity time control (STC) shapes it further, so one fixed threshold is either
   blind near the boat or flooded by clutter. The background of every range cell is a
   percentile of its intensity over the spokes (land and targets fill a small share of the
   azimuths, so the median is the clutter-plus-noise level); a cell must exceed it by
   ``min_excess_db`` (the STC-like normalisation) as well as the absolute threshold.
2. **CFAR over range and azimuth** (:func:`cross_cfar_mask`): cell-averaging on the power of
   training cells along the spoke (beyond ``guard`` cells either side) and along the ring
   (beyond ``guard`` spokes either side, wrapping through north): a cross-shaped window,
   because a target's echo is one pulse long in range but one beamwidth wide in azimuth
   (the azimuth guard covers the beam). ``threshold_db`` is the factor over the estimate;
   ``so`` takes the smaller arm mean (keeps targets beside land or a strong neighbour).
3. **Blobs** (:func:`polar_blobs`): 8-connected components of the detected cells on the polar
   image, joined across the 0/360 degree seam. Size limits depend on range: every echo is
   smeared over the beam, so a blob narrower than ``min_beam_fraction`` beamwidths is a
   clutter spike or noise (sea speckle decorrelates from spoke to spoke), and one whose
   extent beyond the beam smear (``r (dtheta - theta_B)`` across, cells along) exceeds the
   largest vessel is land.
4. **Land memory** (:class:`LandMemory`): a world-fixed grid of how often each cell held a
   detection over the last revolutions; persistent cells joined into regions larger than
   ``min_area_m2`` are land that no chart shows (moored boats and buoys are persistent too,
   but small) when their return does not move over a few revolutions (a slow ship smeared
   across the beam is persistent and large, but moves).

Inputs: ``uint8`` (or float) intensities ``S x R`` with ``db_per_count`` dB per count; outputs
are boolean masks, labels and grids. Nothing here imports the chain; :mod:`.chain` wires it.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["range_background", "cross_cfar_mask", "polar_blobs", "BlobLimits", "LandMemory"]


def range_background(intensities, percentile: float = 50.0, spoke_stride: int = 8) -> np.ndarray:
    """Per range cell, the ``percentile`` of the intensity over the spokes (every
    ``spoke_stride``-th spoke: the clutter level changes over tens of spokes, not one)."""
    inten = np.asarray(intensities)
    if inten.ndim != 2:
        raise ValueError(f"intensities: expected an S x R array, got shape {inten.shape}")
    sample = inten[:: max(1, int(spoke_stride))]
    if len(sample) == 0:
        return np.zeros(inten.shape[1], np.float32)
    k = int(round((len(sample) - 1) * float(percentile) / 100.0))
    return np.partition(sample, k, axis=0)[k].astype(np.float32)


def cross_cfar_mask(intensities, s_idx, j_idx, *, range_guard: int = 3, range_training: int = 16,
                    azimuth_guard: int = 16, azimuth_training: int = 16, threshold_db: float = 14.0,
                    method: str = "so", db_per_count: float = 64.0 / 255.0) -> np.ndarray:
    """CFAR decision (module docstring, step 2) for the cells ``(s_idx, j_idx)``: True where
    the cell exceeds the training estimate by ``threshold_db``.

    Log-CFAR: the intensities are already log-compressed (``db_per_count`` dB per count), so
    the estimate is the mean intensity of the training cells -- sums of integers, exact and
    cheap, and a strong cell in the training (a neighbour, the edge of land) raises it by its
    dB over the count, not by its power. The two range arms are clipped at the spoke's ends;
    the azimuth arms wrap through north and are summed over blocks of a few spokes (at most
    an eighth of the guard: the arms' edges move by less than a block). ``ca`` averages all
    training cells, ``so`` takes the smaller of the range and the azimuth estimate."""
    inten = np.asarray(intensities)
    s_idx = np.asarray(s_idx, np.int64)
    j_idx = np.asarray(j_idx, np.int64)
    if len(s_idx) == 0:
        return np.zeros(0, bool)
    if method not in ("ca", "so"):
        raise ValueError(f"cfar method: expected 'ca' or 'so', got {method!r}")
    if min(range_guard, azimuth_guard) < 0 or min(range_training, azimuth_training) < 1:
        raise ValueError("cfar: guard cells must be >= 0 and training cells >= 1")
    n_s, n_r = inten.shape
    acc = np.int32 if inten.dtype == np.uint8 else np.float64  # 255 x 65536 cells fit an int32
    # range arms
    csum_r = np.zeros((n_s, n_r + 1), acc)
    np.cumsum(inten, axis=1, dtype=acc, out=csum_r[:, 1:])
    g, t = int(range_guard), int(range_training)
    a1, b1 = np.clip(j_idx - g - t, 0, n_r), np.clip(j_idx - g, 0, n_r)
    a2, b2 = np.clip(j_idx + g + 1, 0, n_r), np.clip(j_idx + g + t + 1, 0, n_r)
    row = s_idx * (n_r + 1)  # flat gathers: a 1-D take is several times cheaper than a 2-D one
    flat_r = csum_r.reshape(-1)
    sum_r = (flat_r.take(row + b1) - flat_r.take(row + a1)) + (flat_r.take(row + b2) - flat_r.take(row + a2))
    n_rng = (b1 - a1) + (b2 - a2)
    # azimuth arms, in blocks of ``block`` spokes (a divisor of the spoke count)
    block = max(1, int(azimuth_guard) // 8)
    while n_s % block:
        block -= 1
    n_b = n_s // block
    ga = min(int(round(azimuth_guard / block)), max(0, n_b // 2 - 2))
    ta = max(1, min(int(round(azimuth_training / block)), n_b // 2 - ga - 1))
    blocks = inten.reshape(n_b, block, n_r).sum(axis=1, dtype=acc).T  # (R, n_b)
    ext = np.concatenate([blocks[:, n_b - ga - ta:], blocks, blocks[:, : ga + ta + 1]], axis=1)
    csum_a = np.zeros((n_r, ext.shape[1] + 1), acc)
    np.cumsum(ext, axis=1, out=csum_a[:, 1:])
    base = j_idx * csum_a.shape[1] + s_idx // block + ga + ta  # the cell's block in ``ext``
    flat_a = csum_a.reshape(-1)
    sum_a = (flat_a.take(base - ga) - flat_a.take(base - ga - ta)) + \
        (flat_a.take(base + ga + 1 + ta) - flat_a.take(base + ga + 1))
    n_az = 2 * ta * block
    mean_r = np.where(n_rng > 0, sum_r / np.maximum(n_rng, 1), np.inf)
    mean_a = sum_a / n_az
    level = np.minimum(mean_r, mean_a) if method == "so" else (sum_r + sum_a) / (n_rng + n_az)
    return inten.reshape(-1).take(s_idx * n_r + j_idx) > level + threshold_db / db_per_count


class BlobLimits:
    """Range-dependent size limits of a radar blob (module docstring, step 3).

    ``beamwidth_rad`` and ``spoke_step_rad`` come from the sensor; ``min_beam_fraction``:
    narrowest blob in beamwidths; ``min_cells``: fewest cells; ``max_length_m`` /
    ``max_width_m``: largest target extent along / across the beam after removing the
    smear of one beamwidth and one cell.
    """

    def __init__(self, beamwidth_rad: float, spoke_step_rad: float, range_resolution_m: float,
                 min_beam_fraction: float = 0.6, min_cells: int = 4, max_length_m: float = 120.0,
                 max_width_m: float = 100.0, merge_cells: float = 2.0, merge_beams: float = 1.0,
                 peak_beams: float = 0.5, peak_cells: int = 2, core_beams: float = 1.0,
                 core_cells: int = 2) -> None:
        self.beamwidth_rad = float(beamwidth_rad)
        self.spoke_step_rad = float(spoke_step_rad)
        self.range_resolution_m = float(range_resolution_m)
        self.min_spokes = max(1, int(math.floor(min_beam_fraction * beamwidth_rad / spoke_step_rad)))
        self.min_cells = int(min_cells)
        self.max_length_m = float(max_length_m)
        self.max_width_m = float(max_width_m)
        self.merge_cells = float(merge_cells)
        self.merge_spokes = float(merge_beams) * beamwidth_rad / spoke_step_rad
        self.peak_spokes = int(math.ceil(float(peak_beams) * beamwidth_rad / spoke_step_rad))
        self.peak_cells = int(peak_cells)
        self.core_spokes = max(1, int(math.ceil(float(core_beams) * beamwidth_rad / spoke_step_rad)))
        self.core_cells = int(core_cells)


def _label_cells(flat: np.ndarray, n_s: int, n_r: int) -> np.ndarray:
    """8-connected components of the cells ``flat`` (sorted flat indices into ``S x R``),
    joined across the 0/360 degree seam: blob numbers ``0..K-1``. Works on the list of set
    cells (a few percent of a sweep), not on the image."""
    n = len(flat)
    if n == 0:
        return np.zeros(0, np.int64)
    s_idx, j_idx = np.divmod(flat, n_r)
    src, dst = [], []
    for ds, dj in ((0, 1), (1, -1), (1, 0), (1, 1)):
        jj = j_idx + dj
        ok = np.flatnonzero((jj >= 0) & (jj < n_r))
        target = ((s_idx[ok] + ds) % n_s) * n_r + jj[ok]
        pos = np.minimum(np.searchsorted(flat, target), n - 1)
        hit = flat[pos] == target
        src.append(ok[hit])
        dst.append(pos[hit])
    a, b = np.concatenate(src), np.concatenate(dst)
    graph = coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    _, blob = np.unique(labels, return_inverse=True)
    return blob.reshape(-1)


def _merge_unresolved(s_idx, j_idx, blob, parent, value, n_s: int, limits: BlobLimits) -> np.ndarray:
    """Join cores of one first-pass blob whose intensity-weighted centres are closer than the
    radar's resolution (``merge_cells`` in range and ``merge_spokes`` in azimuth): the two
    ends of one hull that fade between their scatterers, not two targets."""
    k = int(blob.max()) + 1
    if k < 2:
        return blob
    w = value + 1.0  # weights grow with the echo (log-compressed counts)
    ref = np.zeros(k, np.int64)
    ref[blob[::-1]] = s_idx[::-1]
    ds = (s_idx - ref[blob] + n_s // 2) % n_s - n_s // 2
    wsum = np.bincount(blob, w, minlength=k)
    s_c = (ref + np.bincount(blob, w * ds, minlength=k) / wsum) % n_s
    j_c = np.bincount(blob, w * j_idx, minlength=k) / wsum
    par = np.zeros(k, np.int64)
    par[blob] = parent
    order = np.argsort(par, kind="stable")
    root = np.arange(k)

    def find(i: int) -> int:
        while root[i] != i:
            root[i] = root[root[i]]
            i = int(root[i])
        return i

    starts = np.flatnonzero(np.r_[True, par[order][1:] != par[order][:-1]])
    for a, b in zip(starts, np.r_[starts[1:], k], strict=True):
        members = order[a:b]
        for x in range(len(members)):
            for y in range(x + 1, len(members)):
                i, jj = int(members[x]), int(members[y])
                d_s = abs((s_c[i] - s_c[jj] + n_s / 2) % n_s - n_s / 2)
                if abs(j_c[i] - j_c[jj]) < limits.merge_cells and d_s < limits.merge_spokes:
                    root[find(i)] = find(jj)
    roots = np.array([find(i) for i in range(k)])
    _, merged = np.unique(roots, return_inverse=True)
    return merged.reshape(-1)[blob]


def _local_peak(inten: np.ndarray, flat: np.ndarray, limits: BlobLimits) -> np.ndarray:
    """For each detected cell ``flat``, the strongest detected cell within ``core_spokes``
    along its ring and ``core_cells`` along its spoke: the peak the cell is a skirt of. Rings
    are taken in blocks of a few spokes (block maxima, then shifted maxima of the blocks), so
    the window is rounded up to whole blocks; cheap on a full sweep."""
    n_s, n_r = inten.shape
    image = np.zeros(n_s * n_r, inten.dtype)
    image[flat] = inten.reshape(-1)[flat]
    block = max(1, limits.core_spokes // 4)
    while n_s % block:
        block -= 1
    peaks = image.reshape(n_s // block, block, n_r).max(axis=1)
    ring = peaks.copy()
    for k in range(1, int(math.ceil(limits.core_spokes / block)) + 1):
        np.maximum(ring, np.roll(peaks, k, axis=0), out=ring)
        np.maximum(ring, np.roll(peaks, -k, axis=0), out=ring)
    out = ring.copy()
    for d in range(1, limits.core_cells + 1):
        np.maximum(out[:, d:], ring[:, :-d], out=out[:, d:])
        np.maximum(out[:, :-d], ring[:, d:], out=out[:, :-d])
    s_idx, j_idx = np.divmod(flat, n_r)
    return out[s_idx // block, j_idx].astype(np.float32)


def polar_blobs(mask: np.ndarray, ranges_m: np.ndarray, limits: BlobLimits,
                intensities: np.ndarray | None = None, peak_drop: float | None = None,
                land: np.ndarray | None = None):
    """Blobs of a boolean ``S x R`` detection mask (module docstring, step 3).

    With ``intensities`` and ``peak_drop`` (counts), only the cells within ``peak_drop`` of
    the strongest cell near them (:func:`_local_peak`: one beamwidth along the ring, two cells
    along the spoke) are kept and the components are found again: the beam's skirts (a strong
    echo stays above the noise 1.5 beamwidths off its bearing) join neighbouring targets into
    one blob; their cores are apart, and a weak target keeps its own core.

    With ``land`` (the ``S x R`` cells masked as land), a blob weaker than land beside it is
    that land's spill and is dropped (:func:`_above_land`).

    Returns ``(s_idx, j_idx, blob, n_small, n_large)``: the cells of the kept blobs (spoke,
    range cell), each cell's blob number ``0..K-1``, and how many blobs were dropped as too
    small (clutter, noise) or too large (land)."""
    n_s, n_r = mask.shape
    flat = np.flatnonzero(mask)
    blob = _label_cells(flat, n_s, n_r)
    if len(blob) == 0:
        empty = np.zeros(0, np.int64)
        return empty, empty, empty, 0, 0
    if intensities is not None and peak_drop is not None:
        value = np.asarray(intensities).reshape(-1)[flat].astype(np.float32)
        core = value >= _local_peak(np.asarray(intensities), flat, limits) - np.float32(peak_drop)
        if not np.all(core):
            parent = blob[core]
            flat = flat[core]
            blob = _label_cells(flat, n_s, n_r)
            s_c, j_c = np.divmod(flat, n_r)
            blob = _merge_unresolved(s_c, j_c, blob, parent, value[core].astype(np.float64), n_s, limits)
    s_idx, j_idx = np.divmod(flat, n_r)
    k = int(blob.max()) + 1
    count = np.bincount(blob, minlength=k)
    j_lo = np.full(k, np.iinfo(np.int64).max)
    j_hi = np.full(k, -1)
    np.minimum.at(j_lo, blob, j_idx)
    np.maximum.at(j_hi, blob, j_idx)
    # azimuth extent: spokes are unwrapped about each blob's first cell (blobs across north)
    ref = np.zeros(k, np.int64)
    ref[blob[::-1]] = s_idx[::-1]
    ds = (s_idx - ref[blob] + n_s // 2) % n_s - n_s // 2
    s_lo = np.full(k, n_s)
    s_hi = np.full(k, -n_s)
    np.minimum.at(s_lo, blob, ds)
    np.maximum.at(s_hi, blob, ds)
    n_spokes = s_hi - s_lo + 1
    r_mid = ranges_m[(j_lo + j_hi) // 2]
    length = (j_hi - j_lo) * limits.range_resolution_m  # one cell of smear removed
    width = r_mid * np.maximum(n_spokes * limits.spoke_step_rad - limits.beamwidth_rad, 0.0)
    small = (n_spokes < limits.min_spokes) | (count < limits.min_cells)
    large = ~small & ((length > limits.max_length_m) | (width > limits.max_width_m))
    keep = ~(small | large)
    if intensities is not None and land is not None and limits.peak_spokes > 0 and np.any(keep):
        keep &= _above_land(np.asarray(intensities), land, s_idx, j_idx, blob, k, limits)
    renum = np.full(k, -1)
    renum[keep] = np.arange(int(keep.sum()))
    cell_keep = keep[blob]
    return (s_idx[cell_keep], j_idx[cell_keep], renum[blob[cell_keep]],
            int(np.count_nonzero(small)), int(np.count_nonzero(large)))


def _above_land(inten: np.ndarray, land: np.ndarray, s_idx, j_idx, blob, k: int,
                limits: BlobLimits) -> np.ndarray:
    """Per blob: is its strongest cell stronger than every land cell (``land``: the cells
    masked as land) within ``peak_spokes`` along its ring and ``peak_cells`` along its spoke?
    A target's echo peaks at its own bearing and range; the spill of masked land (the beam's
    skirt beside it, the pulse's tail in front of a wall) is weaker than the land it comes
    from."""
    n_s, n_r = inten.shape
    inten = np.where(land, inten, 0)
    value = inten[s_idx, j_idx].astype(np.int64)
    order = np.lexsort((-value, blob))
    first = order[np.r_[True, blob[order][1:] != blob[order][:-1]]]
    ps, pj = s_idx[first], j_idx[first]
    peak = value[first]
    da = np.arange(-limits.peak_spokes, limits.peak_spokes + 1)
    dr = np.arange(-limits.peak_cells, limits.peak_cells + 1)
    ring = inten[(ps[:, None] + da[None, :]) % n_s, pj[:, None]].max(axis=1)
    spoke = inten[ps[:, None], np.clip(pj[:, None] + dr[None, :], 0, n_r - 1)].max(axis=1)
    out = np.zeros(k, bool)
    out[blob[first]] = (peak >= ring) & (peak >= spoke)
    return out


class LandMemory:
    """Land from persistence (module docstring, step 4): a world-fixed grid of ``cell_m``
    cells; ``update(world_xy)`` takes the world positions of one revolution's detected cells
    and returns which of them lie on persistent land.

    A grid cell's persistence is an exponential average (``decay`` per revolution) of whether
    it held a detection; it is land when that exceeds ``min_persistence`` after at least
    ``min_revolutions`` and its 8-connected region of such cells covers ``min_area_m2``.

    A slow ship is persistent too: the beam smears it across 50-150 m of bearing, so it keeps
    hitting the same cells for many revolutions while it moves. So a cell is land only when,
    besides, the return it belongs to stays put: the centroid of its 8-connected component of
    this revolution's hit cells lies within ``max_drift_m`` of a component's centroid
    ``drift_revolutions`` revolutions before. A target at ``v`` m/s moves ``v T
    drift_revolutions`` (7.5 m at 1 m/s, 3 revolutions of 2.5 s); land's component changes
    only by the speckle at its edge -- and by what the moving own ship newly sees or loses
    behind it, so a cell once found fixed stays land while it is persistent. (The persistent
    region's own centroid lags a moving target and moves by whole cells: 4.6 m where the
    target moved 7.5 m, too close to land's jitter.) ``drift_revolutions=0``: no drift test
    (the memory before issue 16).
    """

    def __init__(self, cell_m: float = 5.0, decay: float = 0.8, min_persistence: float = 0.6,
                 min_revolutions: int = 4, min_area_m2: float = 400.0, max_drift_m: float = 5.0,
                 drift_revolutions: int = 3) -> None:
        if cell_m <= 0 or not 0 < decay < 1:
            raise ValueError("LandMemory: needs cell_m > 0 and 0 < decay < 1")
        if max_drift_m < 0 or drift_revolutions < 0:
            raise ValueError("LandMemory: needs max_drift_m >= 0 and drift_revolutions >= 0")
        self.cell_m = float(cell_m)
        self.decay = float(decay)
        self.min_persistence = float(min_persistence)
        self.min_revolutions = int(min_revolutions)
        self.min_area_m2 = float(min_area_m2)
        self.max_drift_m = float(max_drift_m)
        self.drift_revolutions = int(drift_revolutions)
        self.revolutions = 0
        self._score: dict[tuple[int, int], float] = {}
        # centroids (m) of the large hit components of the last revolutions, oldest first
        self._centroids: list[np.ndarray] = []
        # cells once found fixed (``_code``d, sorted): land while they are persistent
        self._learnt = np.zeros(0, np.int64)

    def update(self, world_xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(world_xy, np.float64).reshape(-1, 2)
        keys = np.floor(xy / self.cell_m).astype(np.int64)
        uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        hit = {tuple(k) for k in uniq.tolist()}
        d = self.decay
        score = {k: v * d for k, v in self._score.items() if v * d > 1e-3}
        for k in hit:
            score[k] = score.get(k, 0.0) + (1.0 - d)
        self._score = score
        self.revolutions += 1
        fixed = self._fixed_hits(uniq)
        if self.revolutions < self.min_revolutions or not len(uniq):
            return np.zeros(len(xy), bool)
        land_keys = [k for k, v in score.items() if v >= self.min_persistence * (1 - d ** self.revolutions)]
        if not land_keys:
            return np.zeros(len(xy), bool)
        pk = np.array(land_keys, np.int64)
        origin = pk.min(axis=0)
        grid = np.zeros(tuple(pk.max(axis=0) - origin + 1), bool)
        grid[tuple((pk - origin).T)] = True
        regions, _ = ndimage.label(grid, structure=np.ones((3, 3), bool))
        area = np.bincount(regions.reshape(-1)) * self.cell_m ** 2
        big = area >= self.min_area_m2
        big[0] = False
        rel = uniq - origin
        inside = np.all((rel >= 0) & (rel < grid.shape), axis=1)
        land_cell = np.zeros(len(uniq), bool)
        land_cell[inside] = big[regions[tuple(rel[inside].T)]]
        code = _code(uniq)
        land_cell &= fixed | np.isin(code, self._learnt)
        kept = self._learnt[np.isin(self._learnt, _code(pk))]
        self._learnt = np.union1d(kept, code[land_cell])
        return land_cell[inverse]

    def _fixed_hits(self, uniq: np.ndarray) -> np.ndarray:
        """Per hit cell (``uniq``, grid keys): does its 8-connected component of this
        revolution's hit cells have its centroid within ``max_drift_m`` of a component's
        ``drift_revolutions`` revolutions before? Components smaller than a quarter of
        ``min_area_m2`` (clutter, speckle) are not remembered. Remembers this revolution's."""
        if not len(uniq):
            self._remember(np.zeros((0, 2)))
            return np.zeros(0, bool)
        origin = uniq.min(axis=0)
        rel = uniq - origin
        grid = np.zeros(tuple(rel.max(axis=0) + 1), bool)
        grid[tuple(rel.T)] = True
        comps, n_comps = ndimage.label(grid, structure=np.ones((3, 3), bool))
        comp = comps[tuple(rel.T)]
        count = np.bincount(comp, minlength=n_comps + 1)
        sums = np.stack([np.bincount(comp, uniq[:, a] + 0.5, minlength=n_comps + 1) for a in (0, 1)], axis=1)
        centre = sums / np.maximum(count, 1)[:, None] * self.cell_m
        large = count * self.cell_m ** 2 >= 0.25 * self.min_area_m2
        large[0] = False
        self._remember(centre[large])
        if self.drift_revolutions == 0:
            return np.ones(len(uniq), bool)
        if len(self._centroids) <= self.drift_revolutions or not len(self._centroids[0]):
            return np.zeros(len(uniq), bool)
        before = self._centroids[0]
        nearest = np.min(np.linalg.norm(centre[:, None, :] - before[None, :, :], axis=2), axis=1)
        return (nearest <= self.max_drift_m)[comp]

    def _remember(self, centroids: np.ndarray) -> None:
        self._centroids.append(centroids)
        del self._centroids[: -self.drift_revolutions - 1]


def _code(keys: np.ndarray) -> np.ndarray:
    """One int64 per grid key ``(i, j)`` (|i|, |j| < 2^31 cells: 10^7 km at 5 m)."""
    keys = np.asarray(keys, np.int64).reshape(-1, 2)
    return (keys[:, 0] << 32) + (keys[:, 1] & 0xFFFFFFFF)
