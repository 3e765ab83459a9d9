"""What a person watches during live prediction: the fitted contours and a force gauge on each
frame."""

from __future__ import annotations

import cv2
import numpy as np

from fingernail.live.tracker import FrameForce, GOOD

GAUGE_SPAN_N = 6.0
"""Full scale of each bar: the force pixel's span (±6 N)."""
COLOURS = {"Fx": (230, 80, 60), "Fy": (60, 190, 80), "Fz": (70, 120, 235)}   # RGB


def draw_overlay(image: np.ndarray, frame: FrameForce, n_finger: int) -> np.ndarray:
    """An RGB uint8 copy of ``image`` with the finger contour (open) and nail contour (closed)
    of the fit, three force bars (±6 N, centred) with their values, and the quality flag."""
    img = np.asarray(image)
    if img.dtype != np.uint8:
        img = (img.astype(np.float32) * (255.0 / float(np.iinfo(img.dtype).max))).round().astype(np.uint8)
    out = np.ascontiguousarray(img.copy())
    good = frame.quality in GOOD
    line = (255, 255, 0) if good else (255, 60, 60)
    pts = np.round(frame.landmarks * 16).astype(np.int32)
    cv2.polylines(out, [pts[:n_finger]], False, line, 1, cv2.LINE_AA, shift=4)
    cv2.polylines(out, [pts[n_finger:]], True, line, 1, cv2.LINE_AA, shift=4)
    h, w = out.shape[:2]
    bar_w, bar_h, x0 = max(60, w // 5), 8, 6
    for k, (name, colour) in enumerate(COLOURS.items()):
        y = 6 + k * (bar_h + 6)
        cv2.rectangle(out, (x0, y), (x0 + bar_w, y + bar_h), (90, 90, 90), 1)
        mid = x0 + bar_w // 2
        cv2.line(out, (mid, y), (mid, y + bar_h), (160, 160, 160), 1)
        f = float(frame.force_N[k])
        if np.isfinite(f):
            end = mid + int(round(np.clip(f / GAUGE_SPAN_N, -1, 1) * bar_w / 2))
            cv2.rectangle(out, (min(mid, end), y + 1), (max(mid, end), y + bar_h - 1), colour, -1)
        label = f"{name} {f:+.2f} N" if np.isfinite(f) else f"{name}   --"
        cv2.putText(out, label, (x0 + bar_w + 4, y + bar_h), cv2.FONT_HERSHEY_PLAIN, 0.8, (240, 240, 240), 1,
                    cv2.LINE_AA)
    cv2.putText(out, f"{frame.t_s:7.2f} s  {frame.quality}", (x0, h - 6), cv2.FONT_HERSHEY_PLAIN, 0.8,
                (240, 240, 240) if good else (255, 80, 80), 1, cv2.LINE_AA)
    return out


class OverlayWriter:
    """A video of overlaid frames (``.mp4``: MPEG-4; ``.avi``: lossless FFV1)."""

    def __init__(self, path: str, fps: float) -> None:
        self.path, self.fps, self._writer = path, fps, None

    def write(self, rgb: np.ndarray) -> None:
        if self._writer is None:
            fourcc = cv2.VideoWriter_fourcc(*("FFV1" if self.path.lower().endswith(".avi") else "mp4v"))
            self._writer = cv2.VideoWriter(self.path, fourcc, self.fps, (rgb.shape[1], rgb.shape[0]))
            if not self._writer.isOpened():
                raise OSError(f"{self.path}: OpenCV cannot write this video format (use .mp4 or .avi)")
        self._writer.write(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
