"""Stereo calibration from chessboard views (seed 4.3.2 "camera positions", 4.3.4 SVS).

The seed let SVS compute the lens distortion and the rotation and translation that line
the two images up. Here OpenCV does the same in three steps, all pure array work:

1. ``find_corners``: the inner corners of a chessboard in a grey image, refined to
   sub-pixel accuracy (``findChessboardCorners`` + ``cornerSubPix``);
2. ``calibrate_stereo``: each camera alone (``calibrateCamera``: K, distortion), then the
   pair with the intrinsics fixed (``stereoCalibrate``: R, T), then the rectification
   (``stereoRectify``: R1, R2, P1, P2, Q) with the flags ``StereoRig`` uses;
3. ``StereoCalibration.stereo_rig``: the project's ``StereoRig`` with the measured cameras,
   pose and rectification, which ``StereoBallLocator`` takes instead of the nominal model.

Units: pixels for image points and K; lengths (T, baseline, P2[0, 3]) in the unit of the
chessboard square given to ``board_points`` (metres when the square is given in metres).
Pixel (0, 0) is the centre of the top-left pixel, as everywhere in the project.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from kerberos.world import geometry as g
from kerberos.world.cameras import PinholeModel, StereoRig

SUBPIX_WINDOW = (11, 11)  # half-size of cornerSubPix's search window (px), OpenCV's sample value
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
VIEW_OUTLIER_FACTOR = 4.0  # a view whose reprojection RMS is this many times the views' median ...
VIEW_OUTLIER_MIN_PX = 0.3  # ... and above this has corners found wrong (findChessboardCorners misplaces some)
_MATRICES = {"K1": (3, 3), "D1": (5,), "K2": (3, 3), "D2": (5,), "R": (3, 3), "T": (3,),
             "R1": (3, 3), "R2": (3, 3), "P1": (3, 4), "P2": (3, 4), "Q": (4, 4)}


def board_points(board: tuple[int, int], square: float) -> np.ndarray:
    """Chessboard inner corners in the board's plane, (cols * rows, 3) float32, row by row.

    ``board`` is (cols, rows) of inner corners, e.g. (9, 6); ``square`` the side of one
    square (its unit is the unit of every calibrated length).
    """
    cols, rows = board
    pts = np.zeros((cols * rows, 3), np.float32)
    pts[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square
    return pts


def find_corners(gray: np.ndarray, board: tuple[int, int]) -> np.ndarray | None:
    """Sub-pixel inner corners of a chessboard in a grey image (H, W) uint8 -> (N, 1, 2) float32, or None.

    cornerSubPix's window must stay inside the squares around a corner: OpenCV's 11 x 11
    half-window, smaller where the squares are small (a 320 x 240 camera sees a board's
    squares 10-20 px wide; a window larger than a square pulls the corner off).
    """
    found, corners = cv2.findChessboardCorners(gray, board)
    if not found:
        return None
    cols = board[0]
    grid = corners.reshape(-1, cols, 2)
    square_px = float(np.median(np.linalg.norm(np.diff(grid, axis=1), axis=-1)))
    half = int(max(2, min(SUBPIX_WINDOW[0], square_px * 0.6)))
    return cv2.cornerSubPix(gray, corners, (half, half), (-1, -1), SUBPIX_CRITERIA)


@dataclass(frozen=True, slots=True, eq=False)
class StereoCalibration:
    """A calibrated stereo pair. Matrices are float64 numpy arrays, OpenCV's conventions.

    ``R``, ``T``: the left camera's frame in the right one's, x_right = R x_left + T.
    ``rms_px``: RMS reprojection error of the stereo step; ``rms_left_px``/``rms_right_px``
    of each camera alone.
    """

    image_size_px: tuple[int, int]  # (width, height)
    K1: np.ndarray
    D1: np.ndarray  # (k1, k2, p1, p2, k3)
    K2: np.ndarray
    D2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    Q: np.ndarray
    rms_px: float
    rms_left_px: float
    rms_right_px: float
    square: float  # side of a chessboard square, in the unit of T
    # the left camera's pose on the pan head (4x4, head frame of ``RobotConfig.T_robot_head``),
    # from views of boards at known places (``head_pose``); None: not measured, nominal mount
    T_head_left: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.T_head_left is not None:
            h = np.array(self.T_head_left, dtype=np.float64)
            if h.shape != (4, 4) or not np.isfinite(h).all():
                raise ValueError(f"stereo calibration: T_head_left must be 4x4 finite numbers, got {h.shape}")
            h.setflags(write=False)
            object.__setattr__(self, "T_head_left", h)
        for name, shape in _MATRICES.items():
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.size != int(np.prod(shape)) or not np.isfinite(a).all():
                raise ValueError(f"stereo calibration: {name} must be {shape} finite numbers, got {a.shape}")
            a = a.reshape(shape)
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        w, h = (int(v) for v in self.image_size_px)
        if w <= 0 or h <= 0:
            raise ValueError(f"stereo calibration: bad image size {self.image_size_px}")
        object.__setattr__(self, "image_size_px", (w, h))

    @property
    def baseline(self) -> float:
        """Distance between the two optical centres, in the unit of ``square``."""
        return float(np.linalg.norm(self.T))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (lists and floats) for JSON."""
        out: dict[str, Any] = {"image_size_px": list(self.image_size_px)}
        out.update({name: getattr(self, name).tolist() for name in _MATRICES})
        out.update(rms_px=self.rms_px, rms_left_px=self.rms_left_px, rms_right_px=self.rms_right_px,
                   square=self.square, baseline=self.baseline)
        if self.T_head_left is not None:
            out["T_head_left"] = self.T_head_left.tolist()
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "StereoCalibration":
        """Inverse of ``to_dict``; a missing or malformed entry raises ValueError naming it."""
        names = ("image_size_px", *_MATRICES, "rms_px", "rms_left_px", "rms_right_px", "square")
        missing = [n for n in names if n not in data]
        if missing:
            raise ValueError(f"stereo calibration: missing {', '.join(missing)}")
        try:
            return cls(**{n: data[n] for n in names}, T_head_left=data.get("T_head_left"))
        except TypeError as exc:
            raise ValueError(f"stereo calibration: {exc}") from None

    def camera(self, which: str) -> PinholeModel:
        """The measured ``PinholeModel`` of the ``"left"`` or ``"right"`` camera."""
        K, D = (self.K1, self.D1) if which == "left" else (self.K2, self.D2)
        w, h = self.image_size_px
        return PinholeModel(w, h, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                            tuple(float(d) for d in D))

    def stereo_rig(self) -> StereoRig:
        """The project's ``StereoRig`` with these cameras, this pose and this rectification."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R, self.T
        rect = {"R1": self.R1, "R2": self.R2, "P1": self.P1, "P2": self.P2, "Q": self.Q}
        return StereoRig.calibrated(self.camera("left"), self.camera("right"), T, rect, self.T_head_left)


def calibrate_stereo(object_points: list[np.ndarray], left: list[np.ndarray], right: list[np.ndarray],
                     image_size_px: tuple[int, int], square: float) -> StereoCalibration:
    """Calibrate both cameras and the pair from corresponding chessboard views.

    ``object_points``: per view (N, 3) float32 board points (``board_points``); ``left``,
    ``right``: per view (N, 1, 2) float32 corners (``find_corners``); ``image_size_px``:
    (width, height). Each camera is calibrated alone first, then ``stereoCalibrate`` keeps
    those intrinsics fixed and finds R, T; rectification as ``StereoRig.rectification``.
    """
    if not object_points or not (len(object_points) == len(left) == len(right)):
        raise ValueError("calibrate_stereo needs the same number (> 0) of board, left and right views")
    rms_l, K1, D1, _, _ = cv2.calibrateCamera(object_points, left, image_size_px, None, None)
    rms_r, K2, D2, _, _ = cv2.calibrateCamera(object_points, right, image_size_px, None, None)
    rms, K1, D1, K2, D2, R, T, _, _ = cv2.stereoCalibrate(object_points, left, right, K1, D1, K2, D2,
                                                          image_size_px, flags=cv2.CALIB_FIX_INTRINSIC)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(K1, D1, K2, D2, image_size_px, R, T,
                                                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    return StereoCalibration(tuple(image_size_px), K1, D1.ravel()[:5], K2, D2.ravel()[:5], R, T.ravel(),
                             R1, R2, P1, P2, Q, float(rms), float(rms_l), float(rms_r), float(square))


def outlier_views(object_points: list[np.ndarray], left: list[np.ndarray], right: list[np.ndarray],
                  image_size_px: tuple[int, int]) -> list[tuple[int, float, float]]:
    """Views whose corners were found wrong: (index, its RMS in px, the median), worse camera first.

    Each camera is calibrated from all views (``calibrateCameraExtended``); a view whose own RMS
    reprojection error is over ``VIEW_OUTLIER_FACTOR`` times the median of the views and over
    ``VIEW_OUTLIER_MIN_PX`` in either camera is an outlier (on a 320 x 240 camera a slanted
    board's far squares are 10 px wide and findChessboardCorners can put a corner a few pixels
    off, which pulls the focal length by 1 %).
    """
    worst: dict[int, tuple[float, float]] = {}
    for corners in (left, right):
        *_, per_view = cv2.calibrateCameraExtended(object_points, corners, image_size_px, None, None)
        errors = per_view.ravel()
        median = float(np.median(errors))
        for i in np.flatnonzero((errors > VIEW_OUTLIER_FACTOR * median) & (errors > VIEW_OUTLIER_MIN_PX)):
            if float(errors[i]) > worst.get(int(i), (0.0, 0.0))[0]:
                worst[int(i)] = (float(errors[i]), median)
    return sorted((i, e, m) for i, (e, m) in worst.items())


def board_pose(corners: np.ndarray, board: tuple[int, int], square: float, K: np.ndarray,
               D: np.ndarray) -> np.ndarray:
    """T_cam_board (4, 4) of a chessboard from its corners (N, 1, 2) in a calibrated camera (solvePnP)."""
    ok, rvec, tvec = cv2.solvePnP(board_points(board, square), corners, K, D, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise ValueError("solvePnP found no board pose")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = cv2.Rodrigues(rvec)[0], tvec.ravel()
    return T


def mean_transform(transforms: list[np.ndarray]) -> np.ndarray:
    """The rigid transform nearest to the mean of several (4, 4): rotations by SVD, translations averaged."""
    Ts = np.asarray(transforms, dtype=np.float64)
    u, _, vt = np.linalg.svd(Ts[:, :3, :3].sum(axis=0))
    R = u @ vt
    if np.linalg.det(R) < 0:
        u[:, -1] *= -1
        R = u @ vt
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, Ts[:, :3, 3].mean(axis=0)
    return out


def head_pose(T_robot_boards: list[np.ndarray], T_left_boards: list[np.ndarray],
              T_robot_heads: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The left camera's pose on the head from boards at known places (seed 4.3.2, "camera positions").

    Per view: the board's pose in the robot frame (where it was put), its pose seen by the left
    camera (``board_pose``) and the head frame the robot's drawing gives for the pan angle the
    board reported. Each view gives T_head_left = T_head_robot T_robot_board T_board_left; the
    views are averaged. Returns (T_head_left (4, 4), per-view residuals (N, 2): metres and radians
    of each view against the mean), which take in the head's true tilt and the pan's true zero.
    """
    views = [g.invert(h) @ b @ g.invert(c) for b, c, h in zip(T_robot_boards, T_left_boards, T_robot_heads)]
    mean = mean_transform(views)
    res = []
    for v in views:
        d = g.invert(mean) @ v
        res.append((float(np.linalg.norm(d[:3, 3])), float(np.arccos(np.clip((np.trace(d[:3, :3]) - 1) / 2, -1, 1)))))
    return mean, np.asarray(res)
