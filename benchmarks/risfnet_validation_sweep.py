"""The RISFNet checkpoints on the *validation* split (seeds 900-909, never the test seeds): AP50 /
AP35 (and AP50 per range band) of the fusion model and its image-only peer when the image band is
darkened by a gain, and of the fusion model with its radar input zeroed. Needs the train extra.

    .venv/bin/python benchmarks/risfnet_validation_sweep.py --fusion /tmp/risfnet_fusion/last.pt \
        --image /tmp/risfnet_image/last.pt --cache /tmp/risfnet_cache
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np


def main(argv=None) -> None:
    import torch

    from seawatch.train.risfnet import load_checkpoint, validate
    from seawatch.train.risfnet_data import VAL_SEEDS, load_samples

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fusion", required=True, help="fusion checkpoint (last.pt)")
    ap.add_argument("--image", required=True, help="image-only checkpoint (last.pt)")
    ap.add_argument("--cache", default="/tmp/risfnet_cache", help="sample cache (rendered when missing)")
    ap.add_argument("--gains", type=float, nargs="+", default=[1.0, 0.5, 0.25])
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    val = load_samples(VAL_SEEDS, 8, args.cache)
    nets = {"fusion": load_checkpoint(args.fusion), "image": load_checkpoint(args.image)}
    for gain in args.gains:
        darker = [dataclasses.replace(s, image=np.clip(s.image * gain, 0, 255).astype(np.uint8)) for s in val]
        row = {k: validate(net, darker, state["stats"]) for k, (net, state) in nets.items()}
        print(json.dumps({"gain": gain, **{k: {m: v[m] for m in ("AP50", "AP35", "AP50_by_range")}
                                           for k, v in row.items()}}))
    net, state = nets["fusion"]
    zeroed = [dataclasses.replace(s, rpdm=np.zeros_like(s.rpdm)) for s in val]
    print(json.dumps({"fusion_radar_zeroed": validate(net, zeroed, state["stats"])}))


if __name__ == "__main__":
    main()
