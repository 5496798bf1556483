"""Ball vision of seed chapter 4: 8 colour image, blobs, stereo and fisheye localisation."""

from kerberos.world.vision.blobs import Blob, best_ball_blob, find_blobs, red_improvement
from kerberos.world.vision.colors import DEFAULT_HSV, ColorTable, HsvThresholds
from kerberos.world.vision.locate import FisheyeBallLocator, StereoBallLocator

__all__ = ["Blob", "ColorTable", "DEFAULT_HSV", "FisheyeBallLocator", "HsvThresholds", "StereoBallLocator",
           "best_ball_blob", "find_blobs", "red_improvement"]
