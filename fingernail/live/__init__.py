"""Live force prediction: register frames one after another with a calibrated data set's AAM
and predict each one's force (``fingernail-predict``, :mod:`fingernail.live.cli`)."""

from fingernail.live.tracker import (GOOD, LOST, OUT_OF_FRAME, QUALITIES, REINITIALISED, TRACKED, ForceFeatures,
                                     FrameForce, LiveParams, LivePredictor)

__all__ = ["GOOD", "LOST", "OUT_OF_FRAME", "QUALITIES", "REINITIALISED", "TRACKED", "ForceFeatures", "FrameForce",
           "LiveParams", "LivePredictor"]
