"""Simulated acquisition: the synthetic finger camera and annotator.

Public API of the camera side (the rig physics modules live beside it)::

    SubjectParams, Subject, make_subject      subject model from a seed
    CameraParams, render, RenderTruth         the camera
    FingerPose, PoseProcess, PoseParams       finger pose over a session
    Perfusion, Physiology                     lagged hemodynamic state; cardiac pulse and vasomotion
    simulate_annotation, AnnotationError      sparse clicked contours from truth (curvature-aware)
"""

from fingernail.acquisition.sim.annotator import AnnotationError, simulate_annotation
from fingernail.acquisition.sim.camera import CameraParams, RenderTruth, render
from fingernail.acquisition.sim.perfusion import Perfusion, Physiology
from fingernail.acquisition.sim.pose import FingerPose, PoseParams, PoseProcess
from fingernail.acquisition.sim.subject import Subject, SubjectParams, make_subject

__all__ = [
    "SubjectParams", "Subject", "make_subject", "CameraParams", "FingerPose", "PoseParams", "PoseProcess",
    "Perfusion", "Physiology", "render", "RenderTruth", "simulate_annotation", "AnnotationError",
]
