"""From hand-clicked contours to landmarks (dissertation §3.4.2, appendix B.2).

- :mod:`.sources` — where a training image's clicks come from (the session's own
  ``annotations/``, or the simulated annotator) and the annotations artefact;
- :mod:`.contours` — clicked contours → smoothed landmarks of a point set (75/50/25/15/6/sides);
- :mod:`.snap` — beyond the dissertation: each landmark snapped onto the clicked image edge;
- :mod:`.table` — the landmarks artefact (one row per annotated image).
"""
