"""``fingernail-annotate``: a local web page for clicking the training contours of recorded
images, with the workflow's own smoothing, snapping and checks drawn as you click."""

from fingernail.annotate.server import AnnotationServer
from fingernail.annotate.work import AnnotationWork, PreviewSettings, workflow_needs

__all__ = ["AnnotationServer", "AnnotationWork", "PreviewSettings", "workflow_needs"]
