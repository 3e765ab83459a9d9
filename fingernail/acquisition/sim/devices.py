"""The simulated camera and LED box behind the device interfaces
(:class:`~fingernail.acquisition.devices.Camera`, :class:`~fingernail.acquisition.devices.LedBox`)."""

from __future__ import annotations

import numpy as np

from fingernail.acquisition.sim.camera import CameraParams, patch_to_aoi, render
from fingernail.acquisition.sim.ink import ink_factor, mark_centres, stereo_calibration, stereo_view
from fingernail.acquisition.sim.pose import FingerPose


class SimLedBox:
    """The simulated LED box (implements :class:`~fingernail.acquisition.devices.LedBox`)."""

    def __init__(self, colour: str) -> None:
        self._colour = colour
        self.on = True

    @property
    def colour(self) -> str:
        return self._colour

    def set_on(self, on: bool) -> None:
        self.on = bool(on)


class SimCamera:
    """The synthetic camera (implements :class:`~fingernail.acquisition.devices.Camera`).

    The scene (the finger's exact force, hemodynamic state and pose) is set by the
    simulation with :meth:`set_scene`; :meth:`capture` renders it under the LED box.
    """

    def __init__(self, subject, params: CameraParams, led: SimLedBox, rng: np.random.Generator,
                 ink=None) -> None:
        self.subject, self.params, self.led, self.rng = subject, params, led, rng
        self._scene = None
        self.last_truth = None
        # fiducial ink marks drawn on the finger (:mod:`.ink`), if the session asks for them
        self.ink = ink if ink is not None and ink.enabled else None
        self._ink_factor = ink_factor(subject, self.ink) if self.ink is not None else None
        self._marks = mark_centres(subject, self.ink) if self.ink is not None else None

    def set_scene(self, force_N: np.ndarray, perfusion, pose, placement=None) -> None:
        self._scene = (np.asarray(force_N, float), perfusion, pose, placement)

    def capture(self, t_s: float, view=None) -> np.ndarray:
        """Render the scene at ``t_s``; ``view`` (:class:`.ink.StereoView`) renders the stereo
        camera's image instead of this camera's."""
        if self._scene is None:
            raise RuntimeError("SimCamera.capture before set_scene")
        if not self.led.on:
            raise RuntimeError("the LED box is off")
        force, perfusion, pose, placement = self._scene
        image, self.last_truth = render(self.subject, force, perfusion, pose, self.led.colour, self.rng,
                                        self.params, t_s=t_s, placement=placement, ink=self._ink_factor,
                                        mark_points=self._marks, view=view)
        return image

    def stereo_pair(self, perfusion) -> tuple[np.ndarray, np.ndarray, dict, np.ndarray]:
        """The stereo pair of the resting finger at its reference placement (no force, t = 0):
        this camera's image, the stereo camera's, the rig's calibration for ``session.json``
        and the true mark centres ``(2, n, 2)`` in both images (AOI px)."""
        if self.ink is None:
            raise RuntimeError("the session has no fiducial marks: there is no stereo pair to capture")
        self.set_scene(np.zeros(3), perfusion, FingerPose())
        first = self.capture(0.0)
        marks = [self.last_truth.marks]
        second = self.capture(0.0, view=stereo_view(self.subject, self.ink))
        marks.append(self.last_truth.marks)
        calibration = stereo_calibration(self.subject, patch_to_aoi(self.subject, FingerPose(), self.params), self.ink)
        return first, second, calibration, np.stack(marks)

    def settings(self) -> dict:
        x0, y0, w, h = self.params.window
        out = {"frame_width": int(self.params.frame_width), "frame_height": int(self.params.frame_height),
               "aoi": [int(x0), int(y0), int(w), int(h)], "finger_scale": float(self.params.finger_scale),
               "bits": int(self.params.bits), "model": "simulated FLEA (fingernail.acquisition.sim)"}
        if self.params.framing is not None:
            f = self.params.framing
            out["aoi_framing"] = {"reach_mm": float(f.reach_mm), "margin_mm": float(f.margin_mm), "step_px": int(f.step_px)}
        if self.ink is not None:
            out["stereo"] = stereo_calibration(self.subject, patch_to_aoi(self.subject, FingerPose(), self.params),
                                               self.ink)
        return out
