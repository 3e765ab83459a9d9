"""Active appearance models of the finger (dissertation §3.4.3–3.4.6, appendix B;
Cootes, Edwards & Taylor 2001).

The library knows nothing of Snakemake or the file layout. Images are ``(H, W, 3)`` RGB
``uint8`` (or ``uint16``) arrays, or ``(H, W)`` gray; points are ``(n, 2)`` float arrays of
``(x, y)`` image pixels (pixel centres at integers, x right, y down).

Public API
----------
Landmarks come from :mod:`fingernail.landmarks.contours` (not re-exported here)::

    smooth_landmarks(finger_clicks: (m, 2), nail_clicks: (k, 2), points: str = "75",
                     interpolation: str = "linear", click_sigma_px: float = 1.5)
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
              c_displacements=(0.25, 0.5), scale_displacements=(0.03, 0.08),
              rotation_displacements=(0.03, 0.08), translation_displacements=(1.0, 2.5),
              margin=1.0, refine_rounds=0, refine_weight=0.5, refine_folds=None)
        # frozen dataclass (model.py); refine_*: groupwise refinement of the training
        # landmarks before the build (refinement.py: each image fitted by the model of the
        # others, moved refine_weight of the way; 0 rounds = the clicks as they are)
    read_params(path) -> AAMParams                       # a model file's build settings
    refine_training_landmarks(images, landmarks, build, rounds, weight=0.5, folds=None)
        -> RefinedLandmarks(landmarks, moved_px, converged)   # refinement.py
    build_aam(images: Sequence[np.ndarray], landmarks: Sequence[np.ndarray | Landmarks],
              channel: str = "rgb", params: AAMParams = AAMParams(),
              n_finger: int | None = None, finger_segments=None) -> AAM
        # channel in CHANNELS = ("rgb", "gray", "red", "green", "blue");
        # Landmarks carry n_finger/finger_segments themselves (plain arrays need n_finger).
    FitParams(max_iter=7, steps=(1.0, 0.5, 0.25), levels=None, min_level_pixels=50,
              residual_tol=0.0, residual_tol_ref=0.0, min_improvement=0.05,
              min_step_px=0.3, converged_factor=3.0, max_pixels=6000, crop_margin=0.2)
        # max_pixels: search each level on a lattice of about that many reference pixels
        # (lattice.py; None = every pixel, the dissertation); crop_margin: build the pyramid
        # of the image around the initial shape only (None = the whole image)
    fit(model: AAM, image: np.ndarray, init: np.ndarray | Pose,
        params: FitParams = FitParams()) -> FitResult
        # init = initial landmarks (n, 2) (e.g. the previous image's result), or a Pose
        # applied to the mean shape; image may be a SearchImage(image), whose pyramid is
        # built once and reused by every later search on it.
    FitResult(landmarks: (n, 2), pose: Pose, b_s, b_g, c, residual: float,
              iterations: tuple[int, ...],   # accepted iterations per searched level,
                                             # coarsest first
              converged: bool)
        # residual = |g_image − g_model| / |g_model| of the normalised textures at full
        # resolution; converged = residual <= converged_factor × the model's median
        # leave-one-out training residual (model.levels[0].residual_ref).
    Pose(tx: float, ty: float, theta: float = 0.0, scale: float = 1.0)
        # of the model-frame mean shape: landmarks = scale·R(theta)·x_model + (tx, ty);
        # theta positive clockwise in image coordinates (x right, y down). x_model is
        # centred at the origin with the training shapes' mean size, so (tx, ty) is the
        # shape centroid and scale ≈ 1.
    InitParams(level=None, min_pixels=150, rotations=(-0.2, -0.1, 0, 0.1, 0.2),
               scales=(0.9, 1.0, 1.1), candidates=3, fit_params=FitParams(), rank_level=2)
    initialise(model: AAM, image: np.ndarray, rng: np.random.Generator | None = None,
               params: InitParams = InitParams()) -> FitResult
        # automatic initialisation, no manual pose: exhaustive search over translations ×
        # rotations × scales at a coarse level, scored by the masked zero-mean normalised
        # correlation with the mean texture (cv2.matchTemplate); the best few separated
        # placements are refined by ``fit`` down to rank_level, and the one of lowest
        # residual there on to full resolution (rank_level=0: each to full resolution).
    sample_texture(model: AAM, image: np.ndarray, landmarks: (n, 2), normalise: bool = False,
                   level: int = 0) -> np.ndarray (float64, C · model.n_pixels)
        # warp to the mean shape; pixels raster-scanned (row-major over the reference
        # mask) per channel, channels concatenated: [ch0 pixels, ch1 pixels, ch2 pixels].
        # normalise=True applies the photometric normalisation of B.31–B.33 (zero mean,
        # α = g·ḡ; values of order 1/m).
    AAM.save(path) / AAM.load(path) -> AAM   # one NPZ, FORMAT_VERSION; DataError on a
        # missing file, another version or a missing array
    AAM attributes: channel, params, n_landmarks, n_finger, finger_segments, n_channels,
        n_pixels (per channel, level 0), mean_shape (n, 2) in the model frame,
        reference_mask (H, W) bool at level 0, triangles (T, 3), shape (PCAModel),
        levels[l].texture / .appearance (PCAModel), .gbar, .r, .residual_ref;
        texture_shape(level) -> (H, W, C); texture_image(vector, level) -> (H, W, C).
"""

from fingernail.aam.build import build_aam
from fingernail.aam.initialisation import InitParams, initialise
from fingernail.aam.model import AAM, AAMParams, FORMAT_VERSION
from fingernail.aam.search import FitParams, FitResult, Pose, SearchImage, fit, sample_texture
from fingernail.aam.texture import CHANNELS
__all__ = ["AAM", "AAMParams", "CHANNELS", "FORMAT_VERSION", "FitParams", "FitResult", "InitParams", "SearchImage", "initialise",
           "Pose", "build_aam", "fit", "sample_texture"]
