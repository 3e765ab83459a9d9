"""AAM dataclasses and model I/O (one NPZ with a format version)."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from fingernail.aam.warp import Frame
from fingernail.io.atomic import write_npz
from fingernail.io.errors import DataError
from fingernail.pca import PCAModel

FORMAT_VERSION = 1


@dataclass(frozen=True)
class AAMParams:
    """How a model is built.

    Attributes
    ----------
    levels
        Gaussian pyramid levels (§3.4.6: four).
    variance_kept
        Fraction of variance kept by every PCA (99 %).
    appearance_weight
        ``"dissertation"`` (r = λ_g/λ_s, default) or ``"cootes"`` (r² = λ_g/λ_s).
    c_displacements
        Perturbations of each appearance parameter, in its standard deviations, for
        learning the search regression (Cootes et al. 2001 §4; both signs used).
    scale_displacements, rotation_displacements
        Perturbations of ``s cosθ − 1`` and ``s sinθ``.
    translation_displacements
        Perturbations of tx, ty in pixels *of the level* (multiplied by 2^level).
    margin
        Pixels around the mean shape in the reference frame.
    refine_rounds, refine_weight, refine_folds
        Groupwise refinement of the training landmarks before the model is built
        (:mod:`fingernail.aam.refinement`; beyond the dissertation, which builds on the clicks
        as they are: ``refine_rounds = 0``): the rounds; how far each round moves an image's
        landmarks from where they are towards its fit by the model of the other images (0–1);
        None = a model per image (leave one out), else that many folds.
    """

    levels: int = 4
    variance_kept: float = 0.99
    appearance_weight: str = "dissertation"
    c_displacements: tuple[float, ...] = (0.25, 0.5)
    scale_displacements: tuple[float, ...] = (0.03, 0.08)
    rotation_displacements: tuple[float, ...] = (0.03, 0.08)
    translation_displacements: tuple[float, ...] = (1.0, 2.5)
    margin: float = 1.0
    refine_rounds: int = 0
    refine_weight: float = 0.5
    refine_folds: int | None = None

    def __post_init__(self) -> None:
        if self.refine_rounds < 0 or not 0.0 <= self.refine_weight <= 1.0:
            raise ValueError(f"refine_rounds must be >= 0 and refine_weight in [0, 1], got "
                             f"{self.refine_rounds} and {self.refine_weight}")
        if self.refine_folds is not None and self.refine_folds < 2:
            raise ValueError(f"refine_folds must be >= 2 or None (leave one out), got {self.refine_folds}")

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "AAMParams":
        raw = json.loads(text)
        names = {f.name for f in fields(cls)}
        return cls(**{k: tuple(v) if isinstance(v, list) else v
                      for k, v in raw.items() if k in names})


def _pca_arrays(prefix: str, p: PCAModel) -> dict[str, np.ndarray]:
    return {f"{prefix}_mean": p.mean, f"{prefix}_components": p.components,
            f"{prefix}_variances": p.variances,
            f"{prefix}_total": np.array(p.total_variance)}


def _pca_from(prefix: str, a: dict[str, np.ndarray]) -> PCAModel:
    return PCAModel(mean=a[f"{prefix}_mean"], components=a[f"{prefix}_components"],
                    variances=a[f"{prefix}_variances"], total_variance=float(a[f"{prefix}_total"]))


STORED_FLOAT32 = ("/regression", "/gbar", "/texture_mean", "/texture_components")
"""Per-level arrays a model file keeps in float32 (half the file): the search reads them only
through its float32 copies (``Level.reg32`` …), so a fit from a loaded model is unchanged;
they are float64 again once loaded."""


@dataclass
class Level:
    """Texture, appearance and search models of one pyramid level (0 = full resolution)."""

    frame: Frame
    gbar: np.ndarray          # standardised mean texture (B.30), channel-major
    texture: PCAModel         # PCA of normalised textures
    r: float                  # appearance weight W_s = r I
    appearance: PCAModel      # PCA of c = [r b_s; b_g]
    regression: np.ndarray    # (k_c + 4, m·C): correction = regression @ residual
    residual_ref: float       # median leave-one-out relative residual of training images
    # search-time data derived from the fields above, made when first needed and never saved
    # (the level on a pixel lattice by step: fingernail.aam.lattice.lattice_level)
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # float32 copies for the search's inner loop in its "internal" layout: pixel-major
        # (the order cv2.remap returns, no transpose per sample).
        # ``int_index[j]`` is the internal position of channel-major entry ``j``.
        m = self.frame.n_pixels
        nch = len(self.gbar) // m
        cint = nch
        self.n_channels_internal = cint
        self.n_internal = m * cint
        self.n_real = m * nch
        self.int_index = (np.arange(m)[None, :] * cint + np.arange(nch)[:, None]).ravel()
        self.tex_mean32 = self.to_internal(self.texture.mean)
        self.tex_comp32 = self.to_internal(self.texture.components)
        self.reg32 = self.to_internal(self.regression)
        self.gbar32 = self.to_internal(self.gbar)

    def to_internal(self, a: np.ndarray) -> np.ndarray:
        """Channel-major array(s) ``(..., C·m)`` -> the search's float32 layout."""
        a = np.asarray(a)
        out = np.zeros(a.shape[:-1] + (self.n_internal,), np.float32)
        out[..., self.int_index] = a
        return out

    def arrays(self, l: int) -> dict[str, np.ndarray]:
        f = self.frame
        out = {"shape": f.shape, "size": np.array(f.size), "pixels": f.pixels,
               "tri_of_pixel": f.tri_of_pixel, "weights": f.weights, "gbar": self.gbar,
               "r": np.array(self.r), "regression": self.regression,
               "residual_ref": np.array(self.residual_ref)}
        out |= _pca_arrays("texture", self.texture) | _pca_arrays("appearance", self.appearance)
        return {f"level{l}/{k}": v for k, v in out.items()}


@dataclass
class AAM:
    """A built active appearance model (shape, texture, appearance and search models).

    The model frame: ``x_model(b_s) = size · (shape.mean + b_s P_s)`` as ``(n, 2)``, centred
    at the origin with the training shapes' mean Frobenius size; image landmarks are a
    similarity of it (see :class:`fingernail.aam.search.Pose`).
    """

    channel: str
    params: "AAMParams"
    n_finger: int
    finger_segments: tuple[tuple[int, int], ...]
    triangles: np.ndarray
    shape: PCAModel
    size: float
    levels: list[Level] = field(default_factory=list)
    # search-time data derived from the model, made when first needed and never saved
    # (the coarse search's templates: fingernail.aam.initialisation._placements)
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @property
    def n_landmarks(self) -> int:
        return len(self.shape.mean) // 2

    @property
    def n_channels(self) -> int:
        return 3 if self.channel == "rgb" else 1

    @property
    def n_pixels(self) -> int:
        """Reference pixels per channel at full resolution."""
        return self.levels[0].frame.n_pixels

    @property
    def mean_shape(self) -> np.ndarray:
        """``(n, 2)`` mean shape in the model frame (centred, image-pixel scale)."""
        return self.size * self.shape.mean.reshape(-1, 2)

    @property
    def reference_mask(self) -> np.ndarray:
        return self.levels[0].frame.mask()

    def texture_shape(self, level: int = 0) -> tuple[int, int, int]:
        h, w = self.levels[level].frame.size
        return h, w, self.n_channels

    def texture_image(self, vector: np.ndarray, level: int = 0, fill: float = 0.0) -> np.ndarray:
        """Unravel a ``sample_texture`` vector into an ``(H, W, C)`` image of the frame."""
        f = self.levels[level].frame
        img = np.full(self.texture_shape(level), fill, np.float64)
        v = np.asarray(vector).reshape(self.n_channels, -1)
        img[f.pixels[:, 1], f.pixels[:, 0], :] = v.T
        return img

    # ------------------------------------------------------------------ I/O
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model to one ``.npz`` (atomically)."""
        a: dict[str, np.ndarray] = {
            "format_version": np.array(FORMAT_VERSION),
            "channel": np.array(self.channel),
            "params": np.array(self.params.to_json()),
            "n_finger": np.array(self.n_finger),
            "finger_segments": np.array(self.finger_segments, dtype=np.int64).reshape(-1, 2),
            "triangles": self.triangles,
            "size": np.array(self.size),
            "n_levels": np.array(len(self.levels)),
        }
        a |= _pca_arrays("shape", self.shape)
        for l, lv in enumerate(self.levels):
            a |= {k: (v.astype(np.float32) if k.endswith(STORED_FLOAT32) else v) for k, v in lv.arrays(l).items()}
        write_npz(path, compressed=False, **a)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "AAM":
        """Read a model written by :meth:`save`.

        Raises
        ------
        DataError
            Missing file, another format version, or missing arrays.
        """
        p = Path(path)
        if not p.is_file():
            raise DataError(p, "AAM model file is missing")
        try:
            with np.load(p, allow_pickle=False) as z:
                a = {k: (z[k].astype(np.float64) if k.endswith(STORED_FLOAT32) else z[k]) for k in z.files}
        except (OSError, ValueError) as exc:
            raise DataError(p, f"not a readable NPZ file ({exc})") from None
        if "format_version" not in a:
            raise DataError(p, "not an AAM model file (no format_version)")
        ver = int(a["format_version"])
        if ver != FORMAT_VERSION:
            raise DataError(p, f"AAM format version {ver}; this software reads version "
                               f"{FORMAT_VERSION}")
        try:
            n_levels = int(a["n_levels"])
            levels = []
            for l in range(n_levels):
                g = {k.split("/", 1)[1]: v for k, v in a.items() if k.startswith(f"level{l}/")}
                frame = Frame(shape=g["shape"], size=tuple(int(x) for x in g["size"]),
                              pixels=g["pixels"], tri_of_pixel=g["tri_of_pixel"],
                              weights=g["weights"], triangles=a["triangles"])
                levels.append(Level(frame=frame, gbar=g["gbar"], texture=_pca_from("texture", g),
                                    r=float(g["r"]), appearance=_pca_from("appearance", g),
                                    regression=g["regression"],
                                    residual_ref=float(g["residual_ref"])))
            return cls(channel=str(a["channel"]), params=AAMParams.from_json(str(a["params"])),
                       n_finger=int(a["n_finger"]),
                       finger_segments=tuple(tuple(int(v) for v in s)
                                             for s in a["finger_segments"]),
                       triangles=a["triangles"], shape=_pca_from("shape", a),
                       size=float(a["size"]), levels=levels)
        except KeyError as exc:
            raise DataError(p, f"AAM model file lacks the array {exc.args[0]!r}") from None


def read_params(path: str | os.PathLike[str]) -> AAMParams:
    """How the model of an AAM file was built, without reading its arrays.

    Parameters
    ----------
    path
        A model file written by :meth:`AAM.save`.

    Returns
    -------
    AAMParams
        Its build settings (missing keys of older files: the defaults).

    Raises
    ------
    DataError
        Missing or unreadable file, or no ``params`` in it.
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "AAM model file is missing")
    try:
        with np.load(p, allow_pickle=False) as z:
            return AAMParams.from_json(str(z["params"]))
    except KeyError:
        raise DataError(p, "AAM model file lacks the array 'params'") from None
    except (OSError, ValueError) as exc:
        raise DataError(p, f"not a readable NPZ file ({exc})") from None
