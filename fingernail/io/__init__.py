"""The data contract (docs/architecture.md) as code: paths, atomic readers/writers, the
force-pixel codec, the log format and its ingest, annotations and truth.

Every error about input data is a :class:`DataError` naming the file (and line or image).
"""

from fingernail.io.annotations import Annotation, annotation_path, read_annotation, read_annotations, write_annotation
from fingernail.io.codec import FORCE_SPAN_N, codec_step, decode_force, encode_force
from fingernail.io.errors import CodecError, DataError
from fingernail.io.images import image_name, image_number, read_image, read_images, write_image
from fingernail.io.logs import EVENT_CODES, EVENTS, LOG_COLUMNS, trajectory_log_name, write_trajectory_log
from fingernail.io.paths import SessionId, discover_sessions, raw_dir, truth_dir
from fingernail.io.session import Session, read_session, validate_region_order, write_session
from fingernail.io.truth import TRUTH_COLUMNS, read_truth, write_truth

__all__ = [
    "Annotation", "annotation_path", "read_annotation", "read_annotations", "write_annotation",
    "FORCE_SPAN_N", "codec_step", "decode_force", "encode_force",
    "CodecError", "DataError",
    "image_name", "image_number", "read_image", "read_images", "write_image",
    "EVENT_CODES", "EVENTS", "LOG_COLUMNS", "trajectory_log_name", "write_trajectory_log",
    "SessionId", "discover_sessions", "raw_dir", "truth_dir",
    "Session", "read_session", "validate_region_order", "write_session",
    "TRUTH_COLUMNS", "read_truth", "write_truth",
]
