"""Camera stages: image quality and denoising, water-reflection removal, sea-sky line detection.

Implements the camera modules of the WAM-V vision/lidar fusion paper (usv-vision-lidar-fusion-wamv,
sections III.B-D: quality index E and BM3D denoising, morphological reflection removal, SVM sea-sky
line), the Ettinger colour-covariance horizon of the visual reactive collision-avoidance slides,
and the attitude (IMU) horizon of the ASV perception paper. Images are ``H x W x 3`` uint8 RGB
(grayscale and RGBA are accepted and converted; see :func:`seawatch.camera.image.as_rgb`).
"""

from seawatch.camera.horizon import HorizonEstimate, HorizonFilter, detect_horizon
from seawatch.camera.image import ImageError

__all__ = ["HorizonEstimate", "HorizonFilter", "ImageError", "detect_horizon"]
