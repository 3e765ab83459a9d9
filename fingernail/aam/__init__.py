"""Active appearance models of the finger (dissertation §3.4.3–3.4.6, appendix B;
Cootes, Edwards & Taylor 2001).

The library knows nothing of Snakemake or the file layout. Images are ``(H, W, 3)`` RGB
``uint8`` (or ``uint16``) arrays, or ``(H, W)`` gray; points are ``(n, 2)`` float arrays of
``(x, y)`` image pixels (pixel centres at integers, x right, y down).

Public API
----------
Landmarks (``fingernail.contours``)::

    smooth_landmarks(finger_clicks: (m, 2), nail_clicks: (k, 2), points: str = "75")
        -> Landmarks
    Landmarks(points: (n, 2), n_finger: int, n_nail: int, variant: str,
              finger_segments: tuple[tuple[int, int], ...])
        # points = finger landmarks first (points[:n_finger]), then nail landmarks;
        # variants "75" (30+45), "50" (20+30), "25" (10+15), "15" (6+9), "6" (3+3),
        # "sides" (5 right-side + 5 left-side finger points, then the 45 nail points;
        # finger_segments = ((0, 5), (5, 10)); for the others ((0, n_finger),))
    ContourError(ValueError)   # bad clicks, with a message saying what is wrong
    POINT_VARIANTS = ("75", "50", "25", "15", "6", "sides")

Model building and fitting (``fingernail.aam``)::

    AAMParams(levels=4, variance_kept=0.99, appearance_weight="dissertation" | "cootes",
              normalise=True, ...)                      # frozen dataclass, see model.py
    build_aam(images: list[np.ndarray], landmarks: list[np.ndarray | Landmarks],
              channel: str = "rgb", params: AAMParams = AAMParams(),
              n_finger: int | None = None, finger_segments=None) -> AAM
        # channel in CHANNELS = ("rgb", "gray", "red", "green", "blue");
        # landmarks given as Landmarks carry n_finger/finger_segments themselves.
    FitParams(max_iter=7, steps=(1.0, 0.5, 0.25), levels=None, ...)
    fit(model: AAM, image: np.ndarray, init: np.ndarray | Pose, params: FitParams = FitParams())
        -> FitResult
        # init = initial landmarks (n, 2) (e.g. the previous image's result), or a Pose
        # applied to the mean shape.
    FitResult(landmarks: (n, 2), pose: Pose, b_s, b_g, c, residual: float,
              iterations: tuple[int, ...]  # per level, coarsest first
              converged: bool)
    Pose(tx: float, ty: float, theta: float, scale: float)  # of the model-frame mean shape:
        # landmarks = scale * R(theta) @ x_model + (tx, ty); theta positive clockwise in
        # image coordinates (x right, y down).
    initialise(model: AAM, image: np.ndarray, rng: np.random.Generator | None = None,
               params: InitParams = InitParams()) -> FitResult
        # automatic initialisation, no manual pose: coarse grid over translation × a few
        # rotations × scales at the coarsest level, scored by the normalised texture
        # residual of the mean appearance; the best few candidates are refined by ``fit``
        # and the lowest residual wins. Its ``.landmarks`` / ``.pose`` start ``fit``.
    sample_texture(model: AAM, image: np.ndarray, landmarks: (n, 2), normalise: bool = False,
                   level: int = 0) -> np.ndarray
        # warp to the mean shape; pixels raster-scanned (row-major over the reference
        # mask) per channel, channels concatenated: [ch0 pixels, ch1 pixels, ch2 pixels].
        # normalise=True applies the photometric normalisation of B.31–B.33.
    AAM.save(path) / AAM.load(path) -> AAM   # one NPZ, with a format version
    AAM attributes: channel, n_landmarks, n_finger, n_pixels (per channel, level 0),
        mean_shape (n, 2) in the model frame, reference_mask (H, W) bool at level 0,
        texture_shape(level) -> (H, W, n_channels) for unravelling sample_texture vectors.
"""

from fingernail.aam.build import build_aam
from fingernail.aam.init import InitParams, initialise
from fingernail.aam.model import AAM, AAMParams, FORMAT_VERSION
from fingernail.aam.search import FitParams, FitResult, Pose, fit, sample_texture
from fingernail.aam.texture import CHANNELS
from fingernail.contours import (POINT_VARIANTS, ContourError, Landmarks,
                                 smooth_landmarks)

__all__ = ["AAM", "AAMParams", "CHANNELS", "FORMAT_VERSION", "FitParams", "FitResult", "InitParams", "initialise",
           "Landmarks", "ContourError", "POINT_VARIANTS", "Pose", "build_aam", "fit",
           "sample_texture", "smooth_landmarks"]
