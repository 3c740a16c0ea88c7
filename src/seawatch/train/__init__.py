"""Training of the package's learned camera models (the ``train`` extra; inference never imports this).

* :mod:`seawatch.train.detector_data`: samples (COCO folders, simulator frames), domain
  randomisation and YOLO-style augmentation, NumPy/OpenCV only (no torch).
* :mod:`seawatch.train.detector`: the learned obstacle detector's network, loss, training loop,
  checkpoints and ONNX export (torch, imported only here).
* :mod:`seawatch.train.detector_eval`: the non-leaking evaluation (leave-one-video-out on the
  vessel frames, unseen simulator seeds per weather) with the classical and blob baselines.
* :mod:`seawatch.train.segmenter` / :mod:`seawatch.train.segmenter_data`: the water / sky /
  obstacle segmenter (:mod:`seawatch.camera.segment`).
"""
