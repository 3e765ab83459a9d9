"""The simulated camera and LED box behind the device interfaces
(:class:`~fingernail.acquisition.devices.Camera`, :class:`~fingernail.acquisition.devices.LedBox`)."""

from __future__ import annotations

import numpy as np

from fingernail.acquisition.sim.camera import CameraParams, render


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

    def __init__(self, subject, params: CameraParams, led: SimLedBox, rng: np.random.Generator) -> None:
        self.subject, self.params, self.led, self.rng = subject, params, led, rng
        self._scene = None
        self.last_truth = None

    def set_scene(self, force_N: np.ndarray, perfusion, pose, placement=None) -> None:
        self._scene = (np.asarray(force_N, float), perfusion, pose, placement)

    def capture(self, t_s: float) -> np.ndarray:
        if self._scene is None:
            raise RuntimeError("SimCamera.capture before set_scene")
        if not self.led.on:
            raise RuntimeError("the LED box is off")
        force, perfusion, pose, placement = self._scene
        image, self.last_truth = render(self.subject, force, perfusion, pose, self.led.colour, self.rng,
                                        self.params, t_s=t_s, placement=placement)
        return image

    def settings(self) -> dict:
        x0, y0, w, h = self.params.window
        out = {"frame_width": int(self.params.frame_width), "frame_height": int(self.params.frame_height),
               "aoi": [int(x0), int(y0), int(w), int(h)], "finger_scale": float(self.params.finger_scale),
               "bits": int(self.params.bits), "model": "simulated FLEA (fingernail.acquisition.sim)"}
        if self.params.framing is not None:
            f = self.params.framing
            out["aoi_framing"] = {"reach_mm": float(f.reach_mm), "margin_mm": float(f.margin_mm), "step_px": int(f.step_px)}
        return out
